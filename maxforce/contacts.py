"""The ``Contacts`` snapshot: one packing's contacts as columnar arrays plus metadata.

Every analysis in maxforce consumes ``Contacts``; every source produces them. The normalized
forces ``x_n = F^(n)/<F^(n)>``, ``x_t = F^(t)/<F^(t)>`` are those of V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force Distributions in Frictional Granular Media".

Conventions (all sources follow them)
-------------------------------------
* ``fn`` is the normal force *magnitude with sign*: positive = compressive (repulsive).
  Negative values (attractive damping forces, bad photoelastic fits) are kept, never
  dropped silently; ``negative`` flags them and ``select(negative=False)`` drops them.
* ``ft`` is the tangential force magnitude (``>= 0``).
* ``branch[c]`` is the vector from the centre of particle ``i[c]`` to the centre of
  particle ``j[c]`` (minimum-imaged in periodic boxes); for a wall contact it runs from
  the centre of ``i`` to the contact point.
* ``force[c]`` is the force that particle ``i`` exerts on ``j`` (so a repulsive contact
  has ``force . branch > 0``). With these two, the Love-Weber stress tensor is
  ``sigma_ab = (1/V) sum_c branch_a force_b`` (compressive positive), and the pressure is
  ``P = tr(sigma)/d``.
* Wall contacts are marked in ``wall`` (``True``); for them ``j`` is the wall's index
  (``-1`` when the source does not number its walls). They are never mixed in unmarked.

Where facts live
----------------
* Per-contact numbers: the columns above and ``extra``.
* The packing's scalars every source may know: ``step``, ``time``, ``pressure``, ``volume``,
  ``mu``, ``units``.
* ``meta``: everything else *measured* about the snapshot, as ``name -> JSON scalar`` (a
  driver's stage record: ``target_pressure``, ``pressure_walls``, ``pressure_stress``,
  ``residual``, ``ke``, ``phi``, ``static``, ``stage``, ``phase``). A report or a pooled
  analysis reads it without knowing the source.
* ``provenance``: where the snapshot came from and what was done to it; its ``options`` are
  the *reader's or generator's* settings (keywords, column mapping, seed), not measurements.

Saved files (``Contacts.save`` / ``Contacts.read``) are numpy ``.npz`` archives: one array
per column under its name (``extra`` columns as ``extra.<name>``) and a JSON document of the
metadata under ``__meta__`` (format ``"maxforce.contacts"``, ``version 1``; ``meta`` under the
key ``"meta"`` and the list of stored columns under ``"columns"``, absent in older files). They open with plain ``numpy.load`` in any language
that reads npz, and are read with ``allow_pickle=False``.
"""
from __future__ import annotations

import json
import zipfile
import zlib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from ._plain import plain
from .errors import ArgumentError, DataError, MaxforceError, SourceError

__all__ = ["Contacts", "Provenance", "concatenate", "COULOMB_RTOL", "COULOMB_FIT_TOL",
           "beyond_coulomb"]

#: Relative overrun of the Coulomb limit beyond which a contact is *counted* as over it
#: (``ft > mu fn (1 + COULOMB_RTOL)``): above the rounding of forces printed with 7
#: significant digits. The readers' notes, :meth:`Contacts.over_coulomb` and the report's
#: counts use it; the fits have their own ``tol`` (how they treat such contacts).
COULOMB_RTOL = 1e-6
#: The fits' default ``tol`` (:func:`~maxforce.fit_joint`, the joint families,
#: :meth:`~maxforce.mapreduce.JointSums.of`): a contact above the Coulomb limit by less than
#: this (relative) is rounding, put on the edge; by more, bad input (or clipped on request).
COULOMB_FIT_TOL = 1e-9


def beyond_coulomb(fn, ft, mu, rtol: float = COULOMB_RTOL) -> np.ndarray:
    """Mask of ``ft > mu fn (1 + rtol)`` (``mu`` a scalar or one value per contact)."""
    return np.asarray(ft) > np.asarray(mu) * np.asarray(fn) * (1 + rtol) + 0.0

_FORMAT = "maxforce.contacts"
_VERSION = 1

# per-contact columns: name -> (dtype, trailing shape rank)
_COLUMNS = {
    "fn": (np.float64, 0),
    "ft": (np.float64, 0),
    "i": (np.int64, 0),
    "j": (np.int64, 0),
    "wall": (np.bool_, 0),
    "branch": (np.float64, 1),
    "point": (np.float64, 1),
    "force": (np.float64, 1),
    "mu_contact": (np.float64, 0),
    "sliding": (np.bool_, 0),
}
_OPTIONAL = tuple(k for k in _COLUMNS if k not in ("fn", "ft"))


@dataclass(frozen=True)
class Provenance:
    """Where a snapshot came from, and what was done to it on the way.

    Attributes
    ----------
    source : str
        Registry name of the source (``"liggghts"``, ``"pegs"``, ``"driver"``, ...).
    file : str or None
        The file read (``None`` for simulations run in memory).
    lines : tuple of int or None
        First and last line (1-based, inclusive) of the file that this snapshot came from.
    rows_in : int or None
        Data rows the source read for this snapshot (before any filtering).
    dropped : dict
        ``reason -> count`` of rows left out (only when the user asked for it).
    notes : tuple of str
        Human-readable remarks: symmetrization done, rows flagged, decomposition used.
    options : dict
        The source options that shaped this snapshot (JSON-able values).
    parts : tuple of Provenance
        For a concatenation, the provenances of the pieces.
    """

    source: str
    file: str | None = None
    lines: tuple[int, int] | None = None
    rows_in: int | None = None
    dropped: Mapping[str, int] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    options: Mapping[str, Any] = field(default_factory=dict)
    parts: tuple["Provenance", ...] = ()

    def with_note(self, note: str) -> "Provenance":
        return replace(self, notes=self.notes + (note,))

    def with_dropped(self, counts: Mapping[str, int]) -> "Provenance":
        d = dict(self.dropped)
        for k, v in counts.items():
            if v:
                d[k] = d.get(k, 0) + int(v)
        return replace(self, dropped=d)

    def to_dict(self) -> dict:
        return {
            "source": self.source,
            "file": self.file,
            "lines": list(self.lines) if self.lines is not None else None,
            "rows_in": self.rows_in,
            "dropped": dict(self.dropped),
            "notes": list(self.notes),
            "options": _jsonable(self.options),
            "parts": [p.to_dict() for p in self.parts],
        }

    @classmethod
    def from_dict(cls, d: Mapping) -> "Provenance":
        return cls(
            source=d["source"],
            file=d.get("file"),
            lines=tuple(d["lines"]) if d.get("lines") is not None else None,
            rows_in=d.get("rows_in"),
            dropped=dict(d.get("dropped", {})),
            notes=tuple(d.get("notes", ())),
            options=dict(d.get("options", {})),
            parts=tuple(cls.from_dict(p) for p in d.get("parts", ())),
        )

    def __str__(self) -> str:
        s = self.source
        if self.file:
            s += f": {self.file}"
            if self.lines:
                s += f" lines {self.lines[0]}-{self.lines[1]}"
        if self.parts:
            s += f" ({len(self.parts)} parts)"
        return s


def _jsonable(x):
    """The provenance's options as JSON (the one plain conversion, :func:`maxforce._plain.plain`:
    floats kept as they are, any other object by its text)."""
    return plain(x, nonfinite="keep", other=str)


@dataclass(frozen=True, eq=False)
class Contacts:
    """One snapshot of a packing's contacts (columnar, immutable).

    Parameters
    ----------
    fn : array_like, shape (n,)
        Normal force, positive = compressive. Negative entries are kept (see ``negative``).
    ft : array_like, shape (n,)
        Tangential force magnitude, ``>= 0``.
    i, j : array_like of int, shape (n,), optional
        Particle ids of the two sides. For wall contacts ``j`` is the wall index (or -1).
    wall : array_like of bool, shape (n,), optional
        ``True`` for particle-wall contacts. Defaults to all ``False`` when ``i``/``j`` are
        given and to ``None`` (unknown) otherwise.
    branch : array_like, shape (n, d), optional
        Centre of ``i`` to centre of ``j`` (walls: centre of ``i`` to the contact point).
    point : array_like, shape (n, d), optional
        Contact points.
    force : array_like, shape (n, d), optional
        Force exerted by ``i`` on ``j``.
    mu_contact : array_like, shape (n,), optional
        Per-contact friction coefficient (overrides ``mu`` in ``coulomb_ratio``).
    sliding : array_like of bool, shape (n,), optional
        ``True`` where the source marks the contact as sliding (fully mobilised).
    extra : mapping of str to array_like with leading dimension n, optional
        Source-specific per-contact columns (overlap ``delta``, ``periodic`` flag, ...);
        they follow every selection.
    step : int, optional
        Time-step number of the snapshot.
    time : float, optional
        Simulation or experiment time.
    pressure : float, optional
        The pressure if the source gives it. When ``None`` and ``branch`` and ``volume`` are
        known, it is computed at construction as ``tr(stress())/d`` and then kept by
        ``select`` and ``drop_walls`` (it describes the packing, not the subset).
    volume : float, optional
        Volume (3D) or area (2D) the stress is averaged over.
    mu : float, optional
        The packing's friction coefficient.
    units : mapping, optional
        E.g. ``{"force": "N", "length": "m", "time": "s"}``; ``{}`` means unstated.
    provenance : Provenance, optional
        Where the snapshot came from; defaults to ``Provenance("memory")``.
    meta : mapping of str to scalar, optional
        Measured facts about the snapshot beyond the fields above (see "Where facts live" in
        the module docstring); values must be ``None``, ``bool``, ``int``, ``float`` or ``str``.
        Kept by ``select``; pooled by ``concatenate`` where the parts agree.

    Notes
    -----
    Arrays are converted to the canonical dtypes (float64 / int64 / bool) and made
    read-only; derived snapshots are new objects (``select``, ``drop_walls``, ...).
    ``len(c)`` is the number of contacts.
    """

    fn: np.ndarray
    ft: np.ndarray
    i: np.ndarray | None = None
    j: np.ndarray | None = None
    wall: np.ndarray | None = None
    branch: np.ndarray | None = None
    point: np.ndarray | None = None
    force: np.ndarray | None = None
    mu_contact: np.ndarray | None = None
    sliding: np.ndarray | None = None
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)
    step: int | None = None
    time: float | None = None
    pressure: float | None = None
    volume: float | None = None
    mu: float | None = None
    units: Mapping[str, str] = field(default_factory=dict)
    provenance: Provenance = field(default_factory=lambda: Provenance("memory"))
    meta: Mapping[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------------ validation
    def __post_init__(self):
        set_ = object.__setattr__
        if self.fn is None or self.ft is None:
            raise ArgumentError("Contacts", "ft", None, "an array (zeros when the source has none)",
                                message="Contacts needs both fn and ft (use zeros for ft when the source has none)")
        fn = _as_col("fn", self.fn, np.float64, 0)
        n = fn.shape[0]
        set_(self, "fn", fn)
        for name in ("ft",) + _OPTIONAL:
            v = getattr(self, name)
            if v is None:
                continue
            dtype, rank = _COLUMNS[name]
            set_(self, name, _as_col(name, v, dtype, rank, n))
        if self.wall is None and self.i is not None and self.j is not None:
            set_(self, "wall", _readonly(np.zeros(n, dtype=bool)))
        dims = {getattr(self, k).shape[1] for k in ("branch", "point", "force") if getattr(self, k) is not None}
        if len(dims) > 1:
            raise ArgumentError("Contacts", "branch", sorted(dims), "vectors of one dimension shared with point and force",
                                message=f"branch, point and force must share one dimension; got dimensions {sorted(dims)}")
        extra = {}
        for k, v in dict(self.extra).items():
            if np.ma.isMaskedArray(v) and np.ma.is_masked(v):
                raise ArgumentError("Contacts", "extra", k, "unmasked arrays",
                                    message=f"extra column {k!r} is a masked array; Contacts keeps no masks (use NaN, or "
                                            "a bool column of its own)")
            a = np.asarray(v)
            if a.dtype == object:
                raise ArgumentError("Contacts", "extra", k, "numeric, bool or string arrays",
                                    message=f"extra column {k!r} holds Python objects; extra columns are numeric, bool or "
                                            "string arrays (save() writes them without pickling)")
            if a.ndim == 0 or a.shape[0] != n:
                raise ArgumentError("Contacts", "extra", a.shape, "arrays whose first dimension is the number of contacts",
                                    message=f"extra column {k!r} has shape {a.shape}; its first dimension must be the {n} contacts")
            extra[str(k)] = _readonly(a)
        set_(self, "extra", extra)
        if self.step is not None:
            st = self.step
            if isinstance(st, bool) or not isinstance(st, (int, np.integer)) and not (
                    isinstance(st, (float, np.floating)) and float(st).is_integer()):
                raise ArgumentError("Contacts", "step", st, "an integer time-step number",
                                    message=f"step must be an integer time-step number; got {st!r}")
            set_(self, "step", int(st))
        for k in ("time", "pressure", "volume", "mu"):
            v = getattr(self, k)
            if v is not None:
                try:
                    set_(self, k, float(v))
                except (TypeError, ValueError) as e:
                    raise ArgumentError("Contacts", k, v, "a number", message=f"{k} must be a number; got {v!r}") from e
        if self.volume is not None and not self.volume > 0:
            raise ArgumentError("Contacts", "volume", self.volume, "a positive number",
                                message=f"volume must be positive; got {self.volume}")
        if self.mu is not None and not self.mu >= 0:
            raise ArgumentError("Contacts", "mu", self.mu, "a number >= 0", message=f"mu must be >= 0; got {self.mu}")
        if n and np.any(self.ft < 0):
            k = int(np.flatnonzero(self.ft < 0)[0])
            raise ArgumentError("Contacts", "ft", float(self.ft[k]), "magnitudes >= 0",
                                message=f"ft is a magnitude and must be >= 0; ft[{k}] = {self.ft[k]!r}")
        set_(self, "units", dict(self.units))
        set_(self, "meta", _meta_dict(self.meta))
        if self.pressure is None and self.branch is not None and self.volume is not None:
            s = self.stress()
            set_(self, "pressure", float(np.trace(s) / s.shape[0]) if n else 0.0)

    # ------------------------------------------------------------------ basics
    def __len__(self) -> int:
        return int(self.fn.shape[0])

    @property
    def dim(self) -> int | None:
        """Spatial dimension of the vector columns (``None`` when there are none)."""
        for k in ("branch", "point", "force"):
            v = getattr(self, k)
            if v is not None:
                return int(v.shape[1])
        return None

    def columns(self) -> list[str]:
        """Names of the per-contact columns present (``extra`` ones as ``extra.<name>``)."""
        out = ["fn", "ft"] + [k for k in _OPTIONAL if getattr(self, k) is not None]
        return out + [f"extra.{k}" for k in self.extra]

    def __repr__(self) -> str:
        meta = [f"n={len(self)}"]
        for k in ("step", "time", "mu", "pressure"):
            v = getattr(self, k)
            if v is not None:
                meta.append(f"{k}={v:g}")
        nw = int(self.wall.sum()) if self.wall is not None else None
        if nw:
            meta.append(f"walls={nw}")
        nneg = int(self.negative.sum())
        if nneg:
            meta.append(f"negative_fn={nneg}")
        cols = ",".join(c for c in self.columns() if c not in ("fn", "ft"))
        return f"Contacts({', '.join(meta)}; columns fn,ft{',' + cols if cols else ''}; {self.provenance})"

    # ------------------------------------------------------------------ flags
    @property
    def negative(self) -> np.ndarray:
        """Mask of contacts with ``fn < 0`` (attractive, or a bad fit): kept, flagged."""
        return self.fn < 0

    def over_coulomb(self, rtol: float = COULOMB_RTOL) -> np.ndarray:
        """Mask of contacts with ``ft > mu fn (1 + rtol)`` (beyond the Coulomb limit)."""
        return beyond_coulomb(self.fn, self.ft, self._mu_array(), rtol)

    # ------------------------------------------------------------------ physics
    def normalized(self) -> tuple[np.ndarray, np.ndarray]:
        """``(xn, xt) = (fn/<fn>, ft/<ft>)``, the normalized forces of the paper (module docstring).

        Means are over this snapshot as it is (including any negative ``fn``; use
        ``select(negative=False)`` first to exclude them).
        """
        if len(self) == 0:
            raise DataError("cannot normalize an empty snapshot (0 contacts)", reason='empty', n=0)
        mn, mt = self.fn.mean(), self.ft.mean()
        if not mn > 0:
            raise DataError(f"mean normal force is {mn!r}; normalizing needs a positive mean", reason='nonpositive_mean', mean_fn=float(mn))
        xt = self.ft / mt if mt > 0 else np.zeros_like(self.ft)
        return self.fn / mn, xt

    def coulomb_ratio(self) -> np.ndarray:
        """``ft / (mu fn)``: 1 on the Coulomb cone, > 1 beyond it (per-contact ``mu_contact`` wins)."""
        mu = self._mu_array()
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.ft / (mu * self.fn)

    def _mu_array(self):
        if self.mu_contact is not None:
            return self.mu_contact
        if self.mu is None:
            raise DataError("friction coefficient unknown: pass mu= when loading (or build with mu=...)", reason='missing', missing=('mu',))
        return self.mu

    def stress(self) -> np.ndarray:
        """Love-Weber stress tensor ``sigma_ab = (1/V) sum_c branch_a force_b`` (compressive positive).

        Needs ``branch`` and ``volume``. Without ``force`` vectors only the normal part is
        known: ``force ~ fn branch/|branch|``, which gives the trace (hence the pressure)
        exactly for spheres and disks, whose tangential forces are perpendicular to the branch.
        """
        if self.branch is None or self.volume is None:
            missing = [k for k in ("branch", "volume") if getattr(self, k) is None]
            raise DataError(f"stress tensor needs branch vectors and the volume (area in 2D); missing: {', '.join(missing)}", reason='missing', missing=tuple(missing))
        if self.force is not None:
            f = self.force
        else:
            norm = np.linalg.norm(self.branch, axis=1, keepdims=True)
            f = np.divide(self.fn[:, None] * self.branch, norm, out=np.zeros_like(self.branch), where=norm > 0)
        return np.einsum("ca,cb->ab", self.branch, f) / self.volume

    # ------------------------------------------------------------------ selection
    def __getitem__(self, key) -> "Contacts":
        return self.select(key)

    def select(self, mask=None, *, walls: bool | None = None, negative: bool | None = None,
               sliding: bool | None = None) -> "Contacts":
        """A snapshot with a subset of the contacts.

        Parameters
        ----------
        mask : bool array of shape (n,), int index array, or slice, optional
        walls, negative, sliding : bool, optional
            ``True`` keeps only those contacts, ``False`` drops them, ``None`` ignores the flag.

        The provenance records how many contacts the selection dropped.
        """
        n = len(self)
        keep = np.ones(n, dtype=bool)
        if mask is not None:
            if isinstance(mask, slice):
                m = np.zeros(n, bool)
                m[mask] = True
            else:
                m = np.asarray(mask)
                if m.dtype == bool:
                    if m.shape != (n,):
                        raise ArgumentError("Contacts.select", "mask", m.shape, "a boolean mask of shape (n,)",
                                            message=f"boolean mask has shape {m.shape}; expected ({n},)")
                elif np.issubdtype(m.dtype, np.integer):
                    return self._take(m, {"indexed": n - np.unique(m).size})
                else:
                    raise ArgumentError("Contacts.select", "mask", m.dtype, "a boolean mask, an integer index array or a slice",
                                        message=f"select() takes a boolean mask, an integer index array or a slice; got dtype {m.dtype}")
            keep &= m
        for name, flag in (("walls", walls), ("negative", negative), ("sliding", sliding)):
            if flag is None:
                continue
            col = {"walls": self.wall, "negative": self.negative, "sliding": self.sliding}[name]
            if col is None:
                raise DataError(f"select({name}=...) needs the {'wall' if name == 'walls' else name} column, which this snapshot lacks", reason='missing', missing=('wall' if name == 'walls' else name,))
            keep &= col if flag else ~col
        idx = np.flatnonzero(keep)
        return self._take(idx, {"selected": n - idx.size})

    def statistics_mask(self, strict: bool = False) -> np.ndarray:
        """Mask of the contacts the force statistics use: particle-particle (walls out) without
        ``fn < 0`` (``strict``: without ``fn <= 0``, as the joint's wedge ``0 <= xt <= s xn``
        needs). A NaN force is *kept*, so that the fit it reaches says so instead of the
        contact vanishing uncounted. The CLI's fits, the map-reduce sums and the paper's
        claims all select with it."""
        keep = ~(self.fn <= 0) if strict else ~(self.fn < 0)
        return keep if self.wall is None else keep & ~self.wall

    def drop_walls(self) -> "Contacts":
        """The particle-particle contacts only."""
        if self.wall is None:
            return self
        idx = np.flatnonzero(~self.wall)
        return self._take(idx, {"walls": len(self) - idx.size})

    def _take(self, idx, dropped: Mapping[str, int]) -> "Contacts":
        kw = {k: (None if getattr(self, k) is None else getattr(self, k)[idx]) for k in ("fn", "ft") + _OPTIONAL}
        kw["extra"] = {k: v[idx] for k, v in self.extra.items()}
        return replace(self, **kw, provenance=self.provenance.with_dropped(dropped))

    # ------------------------------------------------------------------ conversion
    def to_dataframe(self):
        """A ``pandas.DataFrame``, one row per contact (vector columns split as ``branch_x`` ...)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("to_dataframe() needs pandas: pip install 'maxforce[pandas]'") from e
        data = {}
        for name in self.columns():
            col = self.extra[name[6:]] if name.startswith("extra.") else getattr(self, name)
            if col.ndim == 2:
                for a in range(col.shape[1]):
                    data[f"{name}_{'xyzw'[a] if a < 4 else a}"] = col[:, a]
            else:
                data[name] = col
        df = pd.DataFrame(data)
        df.attrs.update(self.metadata())
        return df

    def metadata(self) -> dict:
        """The snapshot's metadata as a JSON-able dict (what ``save`` stores under ``__meta__``)."""
        return {
            "format": _FORMAT,
            "version": _VERSION,
            "step": self.step,
            "time": self.time,
            "pressure": self.pressure,
            "volume": self.volume,
            "mu": self.mu,
            "units": dict(self.units),
            "meta": dict(self.meta),
            "columns": self.columns(),
            "provenance": self.provenance.to_dict(),
        }

    def save(self, path) -> Path:
        """Write the snapshot to ``path`` (``.npz``; see the module docstring for the format)."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        arrays = {k: getattr(self, k) for k in ("fn", "ft") + _OPTIONAL if getattr(self, k) is not None}
        arrays.update({f"extra.{k}": v for k, v in self.extra.items()})
        arrays["__meta__"] = np.array(json.dumps(self.metadata()))
        np.savez(path, **arrays)
        return path

    @classmethod
    def read(cls, path) -> "Contacts":
        """Read a snapshot written by ``save``.

        Raises ``SourceError`` naming the file and a ``reason`` for anything that is not an
        intact maxforce contacts file: ``"not_found"``, ``"not_npz"`` (not a zip/npz
        archive), ``"damaged"`` (a truncated or corrupt member, or one whose ``.npy`` header
        declares more data than it holds: checked before anything is allocated),
        ``"too_large"`` (members past the reading limits, :func:`maxforce.sources.limits`), ``"no_meta"``,
        ``"bad_meta"`` (metadata not the JSON ``save`` writes, or a missing key),
        ``"version"`` (a newer format), ``"columns"`` (columns that do not fit together).
        """
        path = Path(path)
        name = str(path)
        from ._archive import ArchiveError, npz_members
        try:
            if zipfile.is_zipfile(path):
                npz_members(path)        # declared shapes against the archive, before any allocation
            elif path.is_file():
                with open(path, "rb") as f:
                    if f.read(6) == b"\x93NUMPY":   # numpy.load would read (allocate) it whole
                        raise SourceError("a single .npy array, not an npz archive written by Contacts.save",
                                          file=name, reason="not_npz")
        except FileNotFoundError as e:
            raise SourceError("no such file", file=name, reason="not_found") from e
        except ArchiveError as e:
            raise SourceError(f"not a readable npz archive ({e})", file=name,
                              reason="too_large" if e.reason == "too_large" else "damaged") from e
        try:
            z = np.load(path, allow_pickle=False)
        except FileNotFoundError as e:
            raise SourceError("no such file", file=name, reason="not_found") from e
        except _DAMAGE as e:
            raise SourceError(f"not a readable npz archive ({type(e).__name__}: {e})", file=name,
                              reason="not_npz") from e
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise SourceError("a single .npy array, not an npz archive written by Contacts.save", file=name,
                              reason="not_npz")
        try:
            with z:
                if "__meta__" not in z.files:
                    raise SourceError("no __meta__ entry; not a maxforce contacts file", file=name, reason="no_meta")
                try:
                    meta = json.loads(str(z["__meta__"][()]))
                except json.JSONDecodeError as e:
                    raise SourceError(f"the __meta__ entry is not JSON ({e.msg} at character {e.pos})", file=name,
                                      reason="bad_meta") from e
                if not isinstance(meta, dict):
                    raise SourceError(f"the __meta__ entry is a JSON {type(meta).__name__}, not an object",
                                      file=name, reason="bad_meta")
                if meta.get("format") != _FORMAT or not isinstance(meta.get("version"), int) \
                        or meta["version"] > _VERSION:
                    raise SourceError(f"format {meta.get('format')!r} version {meta.get('version')!r}; "
                                      f"this maxforce reads {_FORMAT!r} up to version {_VERSION}", file=name,
                                      reason="version")
                listed = meta.get("columns")
                if isinstance(listed, list):
                    # the zip directory can lose or rename a member without a CRC error
                    stored = set(z.files) - {"__meta__"}
                    if stored != set(listed):
                        gone = sorted(set(listed) - stored)
                        odd = sorted(stored - set(listed))
                        raise SourceError(f"the archive's members do not match the columns save() wrote "
                                          f"(missing {gone or 'none'}, unexpected {odd or 'none'})", file=name,
                                          reason="damaged", missing=gone, unexpected=odd)
                kw = {k: z[k] for k in ("fn", "ft") + _OPTIONAL if k in z.files}
                kw["extra"] = {k[6:]: z[k] for k in z.files if k.startswith("extra.")}
        except SourceError:
            raise
        except (*_DAMAGE, KeyError) as e:
            raise SourceError(f"damaged npz member ({type(e).__name__}: {e})", file=name, reason="damaged") from e
        try:
            scalars = {k: meta[k] for k in ("step", "time", "pressure", "volume", "mu", "units")}
            prov = Provenance.from_dict(meta["provenance"])
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            raise SourceError(f"metadata lacks or garbles {e} (a file save() did not write)", file=name,
                              reason="bad_meta") from e
        try:
            return cls(**kw, **scalars, meta=meta.get("meta") or {}, provenance=prov)
        except (MaxforceError, TypeError) as e:
            raise SourceError(f"the stored columns do not make a snapshot: {e}", file=name, reason="columns") from e


# what zipfile/numpy raise on a damaged archive (an encrypted or "newer version" entry:
# RuntimeError, NotImplementedError; a corrupt deflate stream: zlib.error)
_DAMAGE = (OSError, ValueError, EOFError, zipfile.BadZipFile, RuntimeError, NotImplementedError, zlib.error)


def _meta_dict(m) -> dict:
    if m is None:
        return {}
    if not isinstance(m, Mapping):
        raise ArgumentError("Contacts", "meta", type(m).__name__, "a mapping of name -> scalar",
                            message=f"meta must be a mapping of name -> scalar; got {type(m).__name__}")
    out = {}
    for k, v in m.items():
        if isinstance(v, np.generic):
            v = v.item()
        if not (v is None or isinstance(v, (bool, int, float, str))):
            raise ArgumentError("Contacts", "meta", v, "None, bool, int, float or str values",
                                message=f"meta[{k!r}] = {v!r} ({type(v).__name__}): meta values are None, bool, int, "
                                        "float or str; put arrays in extra or columns")
        out[str(k)] = v
    return out


def _readonly(a: np.ndarray) -> np.ndarray:
    # copy whatever the caller could still write to, then freeze it
    if a.flags.writeable:
        a = a.copy()
        a.flags.writeable = False
    return a


def _as_col(name, v, dtype, rank, n=None):
    if np.ma.isMaskedArray(v) and np.ma.is_masked(v):
        raise ArgumentError("Contacts", name, int(np.ma.count_masked(v)), "an unmasked array",
                            message=f"column {name!r} is a masked array with {int(np.ma.count_masked(v))} masked entries; "
                                    "Contacts keeps no masks: build it from the rows you mean (or select() afterwards)")
    a = np.asarray(v)
    if np.iscomplexobj(a):
        raise ArgumentError("Contacts", name, a.dtype, "a real array",
                            message=f"column {name!r} has complex dtype {a.dtype}; forces, ids and vectors are real")
    if dtype is np.int64:
        if a.size and not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.bool_)):
            try:
                af = np.asarray(a, dtype=float)
            except (TypeError, ValueError) as e:
                raise ArgumentError("Contacts", name, a.dtype, "integer ids",
                                    message=f"column {name!r} holds ids and must be integers; got dtype {a.dtype}") from e
            if not np.all(np.isfinite(af)) or np.any(af != np.round(af)):
                raise ArgumentError("Contacts", name, a.dtype, "integer ids",
                                    message=f"column {name!r} holds ids and must be integers")
        a = a.astype(np.int64, copy=False)
    elif dtype is np.bool_:
        a = a.astype(bool, copy=False)
    else:
        try:
            a = np.asarray(a, dtype=dtype)
        except (TypeError, ValueError) as e:
            raise ArgumentError("Contacts", name, a.dtype, "an array of numbers",
                                message=f"column {name!r} must hold numbers; got dtype {a.dtype}") from e
    if a.ndim != 1 + rank:
        want = "(n,)" if rank == 0 else "(n, d)"
        raise ArgumentError("Contacts", name, a.shape, "an array of shape (n,) or (n, d)",
                            message=f"column {name!r} has shape {a.shape}; expected {want}")
    if n is not None and a.shape[0] != n:
        raise ArgumentError("Contacts", name, a.shape[0], "as many entries as fn",
                            message=f"column {name!r} has {a.shape[0]} entries but fn has {n}")
    return _readonly(a)


def concatenate(snapshots: Sequence[Contacts] | Iterable[Contacts], *, same_packing: bool = False) -> Contacts:
    """Pool several snapshots into one (columns present in all are kept).

    Parameters
    ----------
    snapshots : sequence of Contacts
    same_packing : bool
        ``False`` (default): the parts are different packings (stages, runs, files). The pool's
        ``volume`` is the sum of the parts' volumes (when all are known) and its ``pressure``
        is the Love-Weber pressure of the union over that volume,
        ``sum_k P_k V_k / sum_k V_k`` (when every part has both); otherwise a pressure
        survives only if all parts agree, else it is ``None``. ``True``: the parts are
        pieces of one packing (e.g. its pair and its wall contacts): ``volume`` must agree and
        ``pressure`` is recomputed from the union's contacts (``None`` without branch vectors);
        parts without a volume (wall dumps) take the others'.

    Returns
    -------
    Contacts
        ``step``, ``time``, ``mu`` and each ``meta`` entry survive only when all snapshots
        agree; the provenance lists the parts. ``extra`` columns present in all parts are kept.
    """
    snaps = list(snapshots)
    if not snaps:
        raise ArgumentError("concatenate", "snapshots", 0, "at least one snapshot",
                            message="concatenate() needs at least one snapshot")
    bad = [type(s).__name__ for s in snaps if not isinstance(s, Contacts)]
    if bad:
        raise ArgumentError("concatenate", "snapshots", bad[0], "Contacts",
                            message=f"concatenate() pools Contacts; got {bad[0]}")
    kw = {}
    for k in ("fn", "ft") + _OPTIONAL:
        cols = [getattr(s, k) for s in snaps]
        if all(c is not None for c in cols):
            if cols[0].ndim == 2 and len({c.shape[1] for c in cols}) > 1:
                continue
            kw[k] = np.concatenate(cols)
    common = set(snaps[0].extra)
    for s in snaps[1:]:
        common &= set(s.extra)
    kw["extra"] = {k: np.concatenate([s.extra[k] for s in snaps]) for k in sorted(common)
                   if len({s.extra[k].shape[1:] for s in snaps}) == 1}
    for k in ("step", "time", "mu"):
        kw[k] = _agreed([getattr(s, k) for s in snaps])
    vols = [s.volume for s in snaps]
    pres = [s.pressure for s in snaps]
    if same_packing:
        known = [x for x in vols if x is not None]
        v = _agreed(known) if known else None
        if v is None and known:
            raise DataError(f"same_packing=True needs one volume; the parts have {sorted(set(known))}", reason='mismatch', volumes=sorted(set(known)))
        kw["volume"] = v
        kw["pressure"] = None  # recomputed from the union's contacts when branch vectors are known
    elif len(snaps) == 1:
        kw["volume"], kw["pressure"] = vols[0], pres[0]
    else:
        if all(x is not None for x in vols):
            kw["volume"] = float(sum(vols))
            kw["pressure"] = (float(sum(p * v for p, v in zip(pres, vols)) / kw["volume"])
                              if all(p is not None for p in pres) else None)
        else:
            kw["volume"] = None
            kw["pressure"] = _agreed(pres)
    units = [dict(s.units) for s in snaps]
    if any(u != units[0] for u in units):
        raise DataError(f"cannot pool snapshots with different units: {units[0]} vs "
                            f"{next(u for u in units if u != units[0])}", reason='mismatch', units=units)
    kw["units"] = units[0]
    keys = set(snaps[0].meta).intersection(*(s.meta for s in snaps[1:]))
    kw["meta"] = {k: v for k in sorted(keys) if (v := _agreed([s.meta[k] for s in snaps])) is not None}
    srcs = {s.provenance.source for s in snaps}
    kw["provenance"] = Provenance(source=srcs.pop() if len(srcs) == 1 else "mixed",
                                  parts=tuple(s.provenance for s in snaps))
    return Contacts(**kw)


def _agreed(vals):
    """The common value of ``vals`` (``None`` if they differ, or if any is ``None``)."""
    first = vals[0]
    if first is None:
        return None
    for v in vals[1:]:
        if v is None or type(v) is not type(first) or v != first:
            return None
    return first


Contacts.concatenate = staticmethod(concatenate)  # type: ignore[attr-defined]

