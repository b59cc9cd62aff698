"""The ``Contacts`` snapshot: one packing's contacts as columnar arrays plus metadata.

Every analysis in maxforce consumes ``Contacts``; every source produces them.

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

Saved files (``Contacts.save`` / ``Contacts.read``) are numpy ``.npz`` archives: one array
per column under its name (``extra`` columns as ``extra.<name>``) and a JSON document of the
metadata under ``__meta__`` (format ``"maxforce.contacts"``, ``version 1``). They open with
plain ``numpy.load`` in any language that reads npz.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from .errors import MaxforceError

__all__ = ["Contacts", "Provenance", "concatenate"]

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
        Registry name of the source (``"liggghts"``, ``"pegs"``, ``"pymunk"``, ...).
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
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, (str, int, float, bool)) or x is None:
        return x
    return str(x)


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

    # ------------------------------------------------------------------ validation
    def __post_init__(self):
        set_ = object.__setattr__
        if self.fn is None or self.ft is None:
            raise MaxforceError("Contacts needs both fn and ft (use zeros for ft when the source has none)")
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
            raise MaxforceError(f"branch, point and force must share one dimension; got dimensions {sorted(dims)}")
        extra = {}
        for k, v in dict(self.extra).items():
            a = np.asarray(v)
            if a.ndim == 0 or a.shape[0] != n:
                raise MaxforceError(f"extra column {k!r} has shape {a.shape}; its first dimension must be the {n} contacts")
            extra[str(k)] = _readonly(a)
        set_(self, "extra", extra)
        if self.step is not None:
            set_(self, "step", int(self.step))
        for k in ("time", "pressure", "volume", "mu"):
            v = getattr(self, k)
            if v is not None:
                set_(self, k, float(v))
        if self.volume is not None and not self.volume > 0:
            raise MaxforceError(f"volume must be positive; got {self.volume}")
        if self.mu is not None and not self.mu >= 0:
            raise MaxforceError(f"mu must be >= 0; got {self.mu}")
        if n and np.any(self.ft < 0):
            k = int(np.flatnonzero(self.ft < 0)[0])
            raise MaxforceError(f"ft is a magnitude and must be >= 0; ft[{k}] = {self.ft[k]!r}")
        set_(self, "units", dict(self.units))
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

    def over_coulomb(self, rtol: float = 1e-6) -> np.ndarray:
        """Mask of contacts with ``ft > mu fn (1 + rtol)`` (beyond the Coulomb limit)."""
        mu = self._mu_array()
        return self.ft > mu * self.fn * (1 + rtol) + 0.0

    # ------------------------------------------------------------------ physics
    def normalized(self) -> tuple[np.ndarray, np.ndarray]:
        """``(xn, xt) = (fn/<fn>, ft/<ft>)``, the paper's normalized forces.

        Means are over this snapshot as it is (including any negative ``fn``; use
        ``select(negative=False)`` first to exclude them).
        """
        if len(self) == 0:
            raise MaxforceError("cannot normalize an empty snapshot (0 contacts)")
        mn, mt = self.fn.mean(), self.ft.mean()
        if not mn > 0:
            raise MaxforceError(f"mean normal force is {mn!r}; normalizing needs a positive mean")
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
            raise MaxforceError("friction coefficient unknown: pass mu= when loading (or build with mu=...)")
        return self.mu

    def stress(self) -> np.ndarray:
        """Love-Weber stress tensor ``sigma_ab = (1/V) sum_c branch_a force_b`` (compressive positive).

        Needs ``branch`` and ``volume``. Without ``force`` vectors only the normal part is
        known: ``force ~ fn branch/|branch|``, which gives the trace (hence the pressure)
        exactly for spheres and disks, whose tangential forces are perpendicular to the branch.
        """
        if self.branch is None or self.volume is None:
            missing = [k for k in ("branch", "volume") if getattr(self, k) is None]
            raise MaxforceError(f"stress tensor needs branch vectors and the volume (area in 2D); missing: {', '.join(missing)}")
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
                        raise MaxforceError(f"boolean mask has shape {m.shape}; expected ({n},)")
                elif np.issubdtype(m.dtype, np.integer):
                    return self._take(m, {"indexed": n - np.unique(m).size})
                else:
                    raise MaxforceError(f"select() takes a boolean mask, an integer index array or a slice; got dtype {m.dtype}")
            keep &= m
        for name, flag in (("walls", walls), ("negative", negative), ("sliding", sliding)):
            if flag is None:
                continue
            col = {"walls": self.wall, "negative": self.negative, "sliding": self.sliding}[name]
            if col is None:
                raise MaxforceError(f"select({name}=...) needs the {'wall' if name == 'walls' else name} column, which this snapshot lacks")
            keep &= col if flag else ~col
        idx = np.flatnonzero(keep)
        return self._take(idx, {"selected": n - idx.size})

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
        """Read a snapshot written by ``save``."""
        path = Path(path)
        try:
            z = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as e:
            raise MaxforceError(f"{path}: not a readable npz archive ({e})") from e
        with z:
            if "__meta__" not in z.files:
                raise MaxforceError(f"{path}: no __meta__ entry; not a maxforce contacts file")
            meta = json.loads(str(z["__meta__"]))
            if meta.get("format") != _FORMAT or meta.get("version", 0) > _VERSION:
                raise MaxforceError(f"{path}: format {meta.get('format')!r} version {meta.get('version')!r}; "
                                    f"this maxforce reads {_FORMAT!r} up to version {_VERSION}")
            kw = {k: z[k] for k in ("fn", "ft") + _OPTIONAL if k in z.files}
            kw["extra"] = {k[6:]: z[k] for k in z.files if k.startswith("extra.")}
        return cls(**kw, step=meta["step"], time=meta["time"], pressure=meta["pressure"],
                   volume=meta["volume"], mu=meta["mu"], units=meta["units"],
                   provenance=Provenance.from_dict(meta["provenance"]))


def _readonly(a: np.ndarray) -> np.ndarray:
    # copy whatever the caller could still write to, then freeze it
    if a.flags.writeable:
        a = a.copy()
        a.flags.writeable = False
    return a


def _as_col(name, v, dtype, rank, n=None):
    a = np.asarray(v)
    if dtype is np.int64:
        if a.size and not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.bool_)):
            af = np.asarray(a, dtype=float)
            if not np.all(np.isfinite(af)) or np.any(af != np.round(af)):
                raise MaxforceError(f"column {name!r} holds ids and must be integers")
        a = a.astype(np.int64, copy=False)
    elif dtype is np.bool_:
        a = a.astype(bool, copy=False)
    else:
        a = np.asarray(a, dtype=dtype)
    if a.ndim != 1 + rank:
        want = "(n,)" if rank == 0 else "(n, d)"
        raise MaxforceError(f"column {name!r} has shape {a.shape}; expected {want}")
    if n is not None and a.shape[0] != n:
        raise MaxforceError(f"column {name!r} has {a.shape[0]} entries but fn has {n}")
    return _readonly(a)


def concatenate(snapshots: Sequence[Contacts] | Iterable[Contacts]) -> Contacts:
    """Pool several snapshots into one (columns present in all are kept).

    Scalar metadata (``step``, ``time``, ``pressure``, ``volume``, ``mu``) survive only when
    all snapshots agree; the provenance lists the parts. ``extra`` columns present in all
    parts are kept.
    """
    snaps = list(snapshots)
    if not snaps:
        raise MaxforceError("concatenate() needs at least one snapshot")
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
    kw["extra"] = {k: np.concatenate([s.extra[k] for s in snaps]) for k in sorted(common)}
    for k in ("step", "time", "pressure", "volume", "mu"):
        vals = {getattr(s, k) for s in snaps}
        kw[k] = vals.pop() if len(vals) == 1 else None
    units = [dict(s.units) for s in snaps]
    if any(u != units[0] for u in units):
        raise MaxforceError(f"cannot pool snapshots with different units: {units[0]} vs "
                            f"{next(u for u in units if u != units[0])}")
    kw["units"] = units[0]
    srcs = {s.provenance.source for s in snaps}
    kw["provenance"] = Provenance(source=srcs.pop() if len(srcs) == 1 else "mixed",
                                  parts=tuple(s.provenance for s in snaps))
    return Contacts(**kw)


Contacts.concatenate = staticmethod(concatenate)  # type: ignore[attr-defined]


class NpzSource:
    """The registry source ``"npz"``: snapshots saved with ``Contacts.save`` (one per file).

    ``maxforce.load("npz", "run/*.npz")`` reads them back in natural file order.
    """

    description = "maxforce's own .npz snapshots (written by Contacts.save)"

    def iter_load(self, spec, **options):
        if options:
            raise MaxforceError(f"the npz source takes no options; got {sorted(options)}")
        from .registry import expand_spec

        for p in expand_spec(spec, pattern="*.npz"):
            yield Contacts.read(p)
