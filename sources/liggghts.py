"""LIGGGHTS / LAMMPS ``dump local`` files of ``compute pair/gran/local`` and ``wall/gran/local``.

Facts about LIGGGHTS 3.8's output (checked against the Debian ``liggghts`` program with the
scripts in ``tests/data_liggghts``):

* The ``ITEM: ENTRIES c_ID[1] ... c_ID[k]`` header carries no quantity names.
* Columns come in the compute's fixed internal order, whatever order the keywords were typed
  in: ``pos`` (6) ``vel`` (6) ``id`` (3) ``force`` (3) ``force_normal`` (3)
  ``force_tangential`` (3) ``torque`` (3) ``history`` (3 for ``tangential history``)
  ``contactArea`` (1) ``delta`` (1) ``contactPoint`` (3) ``heatFlux`` (1); only the requested
  blocks are present. With no keywords the set is ``pos vel id force torque history contactArea``.
* Pair rows: ``pos`` = x1 (remapped into the box), x2 (remapped); ``id`` = id1, id2, periodic
  flag; ``force`` = force on id1 from id2 (repulsive: ``F . (x1 - x2) > 0``);
  ``force_normal`` = ``(F . n) n`` with ``n`` the unit vector from 1 to 2.
* Wall rows (``wall/gran/local``): ``pos`` = contact point, particle centre; ``id`` = wall-mesh
  index, triangle id, particle id; ``force`` = force on the particle from the wall;
  ``contactPoint`` is printed as zeros (the contact point is in ``pos``).
* Every value, ids included, is printed with 6 significant digits (ids above 999999 lose
  digits), and lines end with a trailing space. Only one ``pair/gran/local`` compute may exist
  per run.

Mapping to :class:`maxforce.Contacts`: ``i`` = id1 (walls: the particle), ``j`` = id2 (walls:
the mesh index); ``branch`` = x2 - x1 minimum-imaged along periodic box directions (walls:
contact point - particle centre); ``force`` = the force exerted by i on j (``-F``).
``fn`` = ``-(F . n)`` (compressive positive) and ``ft = |F x n|``, with ``n`` the unit branch
vector; when ``force_normal`` and ``force_tangential`` are present they are used instead. The
6-digit positions limit the accuracy of a decomposition from the total force: the Coulomb
ratio ``ft/(mu fn)`` is then good to ~1e-3.
"""
from __future__ import annotations

import re
import warnings
from dataclasses import replace
from itertools import islice
from pathlib import Path

import numpy as np

from maxforce.contacts import Contacts, Provenance, concatenate
from maxforce.errors import MaxforceError, SourceError, SourceWarning
from maxforce.registry import expand_spec, open_binary

__all__ = ["description", "iter_load", "iter_atoms", "columns", "keywords_from_script", "BLOCKS", "DEFAULT_KEYWORDS"]

description = "LIGGGHTS/LAMMPS dump local of compute pair/gran/local or wall/gran/local (.gz ok, many steps per file)"

#: (keyword, width) in LIGGGHTS 3.8's fixed output order; history width is set by the model
BLOCKS = (
    ("pos", 6), ("vel", 6), ("id", 3), ("force", 3), ("force_normal", 3), ("force_tangential", 3),
    ("torque", 3), ("history", None), ("contactArea", 1), ("delta", 1), ("contactPoint", 3), ("heatFlux", 1),
)
DEFAULT_KEYWORDS = ("pos", "vel", "id", "force", "torque", "history", "contactArea")
_KNOWN = tuple(k for k, _ in BLOCKS)

UNIT_STYLES = {
    "si": {"force": "N", "length": "m", "time": "s"},
    "cgs": {"force": "dyne", "length": "cm", "time": "s"},
}

CHUNK_ROWS = 65536


def columns(keywords=None, *, history_size: int = 3) -> tuple[dict[str, slice], int]:
    """Column slices of each requested block, and the total column count.

    ``keywords`` is the keyword list as typed in the ``compute`` command (a string or a
    sequence; ``None`` or empty = LIGGGHTS' default set). Order and repetition do not matter.
    """
    if keywords is None:
        kws = set(DEFAULT_KEYWORDS)
    else:
        toks = keywords.split() if isinstance(keywords, str) else [str(k) for k in keywords]
        bad = [t for t in toks if t not in _KNOWN]
        if bad:
            raise MaxforceError(f"unknown pair/gran/local keyword(s) {bad}; LIGGGHTS 3.8 knows {' '.join(_KNOWN)}")
        kws = set(toks) if toks else set(DEFAULT_KEYWORDS)
    out, n = {}, 0
    for name, width in BLOCKS:
        if name in kws:
            w = history_size if width is None else width
            out[name] = slice(n, n + w)
            n += w
    return out, n


_COMPUTE = re.compile(r"^\s*compute\s+(\S+)\s+\S+\s+(pair/gran/local|wall/gran/local)\b(.*)$")


def keywords_from_script(path) -> dict:
    """Read a LIGGGHTS input script for what the reader needs.

    Returns ``{"computes": {id: (style, keywords)}, "timestep": float|None,
    "units": str|None, "mu": float|None}``. ``mu`` is read from
    ``coefficientFriction peratomtypepair 1 <mu>`` (one atom type only). ``include``d files are
    followed relative to the script's directory.
    """
    path = Path(path)
    info = {"computes": {}, "timestep": None, "units": None, "mu": None}
    _scan_script(path, info, depth=0)
    return info


def _scan_script(path: Path, info: dict, depth: int):
    try:
        text = path.read_text(errors="replace")
    except OSError as e:
        raise SourceError(f"cannot read input script: {e.strerror or e}", file=str(path), reason="not_found") from e
    text = re.sub(r"&[ \t]*\r?\n", " ", text)  # LAMMPS line continuation
    for ln in text.splitlines():
        ln = ln.split("#", 1)[0].strip()
        if not ln:
            continue
        m = _COMPUTE.match(ln)
        if m:
            kws = m.group(3).split()
            if any("$" in k for k in kws):
                raise SourceError(f"compute {m.group(1)} uses variables ({' '.join(kws)}); pass keywords= explicitly",
                                  file=str(path), reason="format")
            info["computes"][m.group(1)] = (m.group(2), tuple(kws))
            continue
        toks = ln.split()
        if toks[0] == "timestep" and len(toks) > 1:
            try:
                info["timestep"] = float(toks[1])
            except ValueError:
                pass
        elif toks[0] == "units" and len(toks) > 1:
            info["units"] = toks[1]
        elif toks[0] == "include" and len(toks) > 1 and depth < 8:
            inc = Path(toks[1])
            _scan_script(inc if inc.is_absolute() else path.parent / inc, info, depth + 1)
        elif "coefficientFriction" in toks:
            k = toks.index("coefficientFriction")
            rest = toks[k + 1:]
            if len(rest) == 3 and rest[0] == "peratomtypepair" and rest[1] == "1":
                try:
                    info["mu"] = float(rest[2])
                except ValueError:
                    pass


# ---------------------------------------------------------------------- reading
def iter_load(spec, *, keywords=None, input_script=None, wall=None, walls=None, atoms=None, mu=None,
              volume=None, units=None, timestep=None, history_size=3, errors="raise", duplicates="raise",
              empty="keep", chunk_rows=CHUNK_ROWS):
    """Stream the snapshots of LIGGGHTS ``dump local`` file(s).

    Parameters
    ----------
    spec : path, glob pattern, directory, or list of them
        Dump files, read in natural order (``pair500`` before ``pair1000``); ``.gz`` is fine.
    keywords : str or sequence, optional
        The ``compute pair/gran/local`` keywords as typed (``"pos id force"``). Default: read
        from ``input_script``, else LIGGGHTS' default set.
    input_script : path, optional
        The LIGGGHTS input script; supplies keywords (matched by the compute id in the
        ``ENTRIES`` header), ``timestep``, ``units`` and ``mu`` when not given.
    wall : bool, optional
        The files are ``wall/gran/local`` dumps (default: from the script's compute style).
    walls : path, glob or list, optional
        ``wall/gran/local`` dumps to merge into the pair snapshots, matched by time step
        (same ``keywords`` unless the script says otherwise). Wall rows are marked in ``wall``.
    atoms : path, glob or list, optional
        Per-atom ``dump custom`` files (columns ``id`` and ``x y z``, ``xu yu zu`` or
        ``xs ys zs``; ``radius`` if present), matched by time step. They supply the branch
        vectors when the local dump lacks ``pos`` (it then needs ``id``), and the radii
        (``extra["radius_i"]``, ``extra["radius_j"]``).
    mu : float, optional
        Friction coefficient for the metadata.
    volume : float or "box", optional
        Volume for the stress and pressure. Default: the box volume when the box is periodic
        in all directions, else none (pressure unknown). ``"box"`` forces the box volume.
    units : str or dict, optional
        LAMMPS unit style (``"si"``, ``"cgs"``) or a mapping; default from the script, else ``"si"``.
    timestep : float, optional
        Time-step length; ``time = step * timestep``.
    history_size : int
        Width of the ``history`` block (3 for ``tangential history``).
    errors : {"raise", "warn"}
        ``"warn"``: skip malformed rows, yield truncated snapshots, and emit one counted
        ``SourceWarning`` per file; the provenance records what was dropped.
    duplicates : {"raise", "keep", "first"}
        What to do when a time step appears twice.
    empty : {"keep", "skip", "raise"}
        Snapshots with zero entries (e.g. step 0 of a compression).
    """
    if errors not in ("raise", "warn"):
        raise MaxforceError(f"errors must be 'raise' or 'warn'; got {errors!r}")
    if duplicates not in ("raise", "keep", "first"):
        raise MaxforceError(f"duplicates must be 'raise', 'keep' or 'first'; got {duplicates!r}")
    if empty not in ("keep", "skip", "raise"):
        raise MaxforceError(f"empty must be 'keep', 'skip' or 'raise'; got {empty!r}")
    script = keywords_from_script(input_script) if input_script is not None else None
    if script is not None:
        mu = script["mu"] if mu is None else mu
        timestep = script["timestep"] if timestep is None else timestep
        units = script["units"] if units is None else units
    units = "si" if units is None else units
    if isinstance(units, str):
        if units not in UNIT_STYLES:
            raise MaxforceError(f"unit style {units!r} not known to the reader ({', '.join(UNIT_STYLES)}); pass units= as a dict")
        units = UNIT_STYLES[units]
    opts = dict(keywords=keywords, script=script, wall=wall, mu=mu, volume=volume, units=units,
                timestep=timestep, history_size=int(history_size), errors=errors, empty=empty,
                chunk_rows=int(chunk_rows), atoms=None if atoms is None else _AtomsIndex(iter_atoms(atoms)))
    seen: set[int] = set()
    wall_iter = None
    if walls is not None:
        wopts = dict(opts, wall=True, empty="keep")
        wall_iter = _Lookahead(_iter_files(expand_spec(walls), wopts))
    for snap in _iter_files(expand_spec(spec), opts):
        if snap.step is not None and snap.step in seen:
            if duplicates == "raise":
                p = snap.provenance
                raise SourceError(f"time step {snap.step} appears twice; pass duplicates='keep' or 'first'",
                                  file=p.file, line=p.lines[0] if p.lines else None, reason="duplicate_frame",
                                  step=snap.step)
            if duplicates == "first":
                continue
        seen.add(snap.step)
        if wall_iter is not None:
            snap = _merge_walls(snap, wall_iter)
        if len(snap) == 0 and empty != "keep":
            if empty == "skip":
                continue
            p = snap.provenance
            raise SourceError(f"snapshot at step {snap.step} has no contacts (pass empty='keep' or 'skip')",
                              file=p.file, line=p.lines[0] if p.lines else None, reason="empty", step=snap.step)
        yield snap


class _Lookahead:
    def __init__(self, it):
        self.it, self.buf = iter(it), None

    def peek(self):
        if self.buf is None:
            self.buf = next(self.it, None)
        return self.buf

    def pop(self):
        x = self.peek()
        self.buf = None
        return x


def _merge_walls(snap: Contacts, walls: _Lookahead) -> Contacts:
    w = walls.peek()
    while w is not None and w.step is not None and snap.step is not None and w.step < snap.step:
        walls.pop()
        w = walls.peek()
    if w is None or w.step != snap.step:
        raise SourceError(f"no wall/gran/local snapshot for time step {snap.step} (walls= files must share the pair dumps' steps)",
                          file=snap.provenance.file, reason="walls_mismatch", step=snap.step)
    walls.pop()
    both = concatenate([snap, w])
    note = f"merged {len(w)} wall contacts from {w.provenance.file}"
    prov = Provenance("liggghts", file=snap.provenance.file, lines=snap.provenance.lines,
                      rows_in=(snap.provenance.rows_in or 0) + (w.provenance.rows_in or 0),
                      dropped={**w.provenance.dropped, **snap.provenance.dropped},
                      notes=snap.provenance.notes + (note,), options=snap.provenance.options,
                      parts=(snap.provenance, w.provenance))
    # the pressure is recomputed from both kinds of contact when the volume is known
    return replace(both, volume=snap.volume, pressure=None, provenance=prov)


def _iter_files(paths, opts):
    for p in paths:
        yield from _read_file(p, opts)


class _Reader:
    """Line reader over a binary file that counts lines (1-based)."""

    def __init__(self, f, name):
        self.f, self.name, self.lineno = f, name, 0

    def readline(self) -> bytes:
        ln = self.f.readline()
        if ln:
            self.lineno += 1
        return ln

    def rows(self, n) -> list[bytes]:
        out = list(islice(self.f, n))
        self.lineno += len(out)
        return out

    def error(self, msg, reason, line=None, **values):
        return SourceError(msg, file=self.name, line=self.lineno if line is None else line, reason=reason, **values)


def _read_file(path: Path, opts):
    name = str(path)
    try:
        f = open_binary(path)
    except SourceError:
        raise
    try:
        with f:
            r = _Reader(f, name)
            warned = {"rows": 0, "truncated": 0}
            while True:
                try:
                    snap = _read_snapshot(r, opts, warned)
                except (OSError, EOFError) as e:  # corrupt .gz and the like
                    raise r.error(f"cannot read: {e}", "io") from e
                if snap is None:
                    break
                yield snap
            if opts["errors"] == "warn" and (warned["rows"] or warned["truncated"]):
                warnings.warn(f"{name}: skipped {warned['rows']} malformed row(s); "
                              f"{warned['truncated']} truncated snapshot(s) kept partial", SourceWarning, stacklevel=4)
    except UnicodeDecodeError as e:
        raise SourceError(f"not a text dump ({e})", file=name, reason="format") from e


_ITEM = b"ITEM:"


def _read_snapshot(r: _Reader, opts, warned):
    # header: ITEM: UNITS / TIME (optional, LAMMPS) / TIMESTEP / NUMBER OF ENTRIES / BOX BOUNDS / ENTRIES
    step = time = nrows = None
    box = None
    names = None
    first = None
    while True:
        ln = r.readline()
        if not ln:
            if first is None:
                return None
            raise r.error("file ends inside a snapshot header", "truncated")
        s = ln.strip()
        if not s:
            continue
        if first is None:
            first = r.lineno
        if not s.startswith(_ITEM):
            if first == r.lineno and step is None:
                raise r.error(f"expected an 'ITEM:' header line, found {s[:60]!r} (more rows than NUMBER OF ENTRIES said, "
                              "or not a dump local file)", "count_mismatch")
            raise r.error(f"expected an 'ITEM:' header line, found {s[:60]!r}", "format")
        item = s[5:].strip().upper()
        if item == b"TIMESTEP":
            step = _int_line(r, "time step")
        elif item == b"TIME":
            time = _float_line(r, "time")
        elif item == b"UNITS":
            r.readline()
        elif item == b"NUMBER OF ENTRIES":
            nrows = _int_line(r, "number of entries")
            if nrows < 0:
                raise r.error(f"negative number of entries {nrows}", "format")
        elif item.startswith(b"BOX BOUNDS"):
            box = _box(r, s[5:].strip().split()[2:])
        elif item.startswith(b"ENTRIES"):
            names = [t.decode("ascii", "replace") for t in s[5:].split()[1:]]
            break
        elif item.startswith(b"NUMBER OF ATOMS") or item.startswith(b"ATOMS"):
            raise r.error("this is a per-atom dump (dump custom/atom), not a dump local of pair/gran/local", "format")
        else:
            raise r.error(f"unknown header item {s.decode('ascii', 'replace')!r}", "format")
    if step is None or nrows is None:
        raise r.error("snapshot header lacks ITEM: TIMESTEP or ITEM: NUMBER OF ENTRIES", "format", line=first)
    header_line = r.lineno

    # which compute? keywords?
    cid = None
    m = re.match(r"c_([^\[\s]+)\[\d+\]$", names[0]) if names else None
    if m:
        cid = m.group(1)
    keywords, is_wall = opts["keywords"], opts["wall"]
    script = opts["script"]
    if script is not None and cid is not None and cid in script["computes"]:
        style, kws = script["computes"][cid]
        if keywords is None:
            keywords = kws
        if is_wall is None:
            is_wall = style == "wall/gran/local"
    elif script is not None and keywords is None:
        raise r.error(f"the input script defines no pair/gran/local or wall/gran/local compute with id {cid!r} "
                      f"(it has {sorted(script['computes']) or 'none'}); pass keywords=", "columns")
    is_wall = bool(is_wall)
    cols, ncols = columns(keywords, history_size=opts["history_size"])
    if len(names) != ncols:
        blocks = " ".join(f"{k}({c.stop - c.start})" for k, c in cols.items())
        hint = ""
        if "history" in cols and len(names) - ncols + opts["history_size"] > 0:
            k = len(names) - ncols + opts["history_size"]
            hint = (f" If the contact model keeps {k} history values (not {opts['history_size']}), "
                    f"pass history_size={k}.")
        raise r.error(f"ENTRIES header has {len(names)} columns but the keywords give {ncols}: {blocks}. "
                      "Pass keywords= exactly as in the compute command (or input_script=)." + hint,
                      "columns", expected=ncols, found=len(names))

    # rows, chunked: memory is O(chunk) beyond the output columns
    atoms = None
    if opts.get("atoms") is not None:
        if "id" not in cols:
            raise r.error("atoms= needs the id keyword in the local dump to match contacts to atoms", "columns")
        atoms = opts["atoms"].get(step, r)
    acc = _Accumulator(nrows, cols, is_wall, box, atoms)
    acc.add(np.empty((0, ncols)))  # allocate the columns (and check the keywords suffice)
    got = 0
    dropped_rows = 0
    truncated = False
    while got < nrows:
        want = min(opts["chunk_rows"], nrows - got)
        start_line = r.lineno + 1
        lines = r.rows(want)
        if len(lines) < want:
            truncated = True
        data, bad = _parse(lines, ncols, r.name, start_line, opts["errors"])
        dropped_rows += bad
        # a next-snapshot header inside the block means the count was too large
        if data is None:
            truncated = True
            data = np.empty((0, ncols))
        acc.add(data)
        got += len(lines)
        if truncated:
            break
    if truncated:
        if opts["errors"] == "raise":
            raise r.error(f"snapshot at step {step} is truncated: NUMBER OF ENTRIES says {nrows}, "
                          f"{acc.n} rows found", "truncated", line=header_line, expected=nrows, found=acc.n, step=step)
        warned["truncated"] += 1
    warned["rows"] += dropped_rows
    c = acc.contacts()
    nonfinite = ~(np.isfinite(c["fn"]) & np.isfinite(c["ft"]))
    n_nonfinite = int(nonfinite.sum())
    if n_nonfinite:
        k = int(np.flatnonzero(nonfinite)[0])
        if opts["errors"] == "raise":
            raise r.error(f"non-finite force in data row {k + 1} of step {step} (a value is inf/nan, "
                          "or the contact's two centres coincide)", "non_finite", line=header_line + 1 + k, step=step)
        keep = ~nonfinite
        c = {k2: (v[keep] if k2 != "extra" else {e: x[keep] for e, x in v.items()}) for k2, v in c.items()}
        warned["rows"] += n_nonfinite

    vol = opts["volume"]
    notes = []
    if isinstance(vol, str):
        if vol != "box":
            raise MaxforceError(f"volume must be a number or 'box'; got {vol!r}")
        vol = box.volume if box is not None else None
    elif vol is None and box is not None and box.all_periodic and not is_wall:
        vol = box.volume
        notes.append("volume = periodic box volume")
    notes.extend(acc.notes)
    nneg = int((c["fn"] < 0).sum())
    if nneg:
        notes.append(f"{nneg} contact(s) with fn < 0 kept (flagged: Contacts.negative)")
    if acc.id_max is not None and acc.id_max >= 1e6:
        notes.append("ids >= 1e6 printed with 6 significant digits: i/j may be inexact")
        warnings.warn(f"{r.name}: particle ids up to {acc.id_max:.6g} are printed with 6 significant digits, "
                      "so i/j may be inexact; use dump_modify format with %d/%.15g to keep them", SourceWarning, stacklevel=5)
    dropped = {}
    if dropped_rows:
        dropped["malformed"] = dropped_rows
    if n_nonfinite:
        dropped["non_finite"] = n_nonfinite
    if truncated:
        dropped["truncated"] = nrows - acc.n - dropped_rows
        notes.append(f"truncated: {acc.n} of {nrows} rows")
    t = time if time is not None else (step * opts["timestep"] if opts["timestep"] is not None else None)
    prov = Provenance("liggghts", file=r.name, lines=(first, r.lineno), rows_in=nrows, dropped=dropped,
                      notes=tuple(notes),
                      options={"keywords": " ".join(cols), "wall": is_wall, "compute": cid})
    return Contacts(**c, step=step, time=t, volume=vol, mu=opts["mu"], units=opts["units"], provenance=prov)


def iter_atoms(spec):
    """Stream per-atom ``dump custom`` snapshots: yields ``(step, box, {column: array})``."""
    for path in expand_spec(spec):
        with open_binary(path) as f:
            r = _Reader(f, str(path))
            while True:
                step = n = box = names = None
                while True:
                    ln = r.readline()
                    if not ln:
                        if step is None:
                            break
                        raise r.error("file ends inside a snapshot header", "truncated")
                    st = ln.strip()
                    if not st:
                        continue
                    if not st.startswith(_ITEM):
                        raise r.error(f"expected an 'ITEM:' header line, found {st[:60]!r}", "format")
                    item = st[5:].strip().upper()
                    if item == b"TIMESTEP":
                        step = _int_line(r, "time step")
                    elif item == b"NUMBER OF ATOMS":
                        n = _int_line(r, "number of atoms")
                    elif item.startswith(b"BOX BOUNDS"):
                        box = _box(r, st[5:].strip().split()[2:])
                    elif item.startswith(b"ATOMS"):
                        names = [t.decode("ascii", "replace") for t in st[5:].split()[1:]]
                        break
                    elif item in (b"TIME", b"UNITS"):
                        r.readline()
                    else:
                        raise r.error(f"not a per-atom dump header item: {st[:60]!r}", "format")
                if step is None:
                    break
                if n is None or names is None:
                    raise r.error("per-atom snapshot lacks NUMBER OF ATOMS or ATOMS", "format")
                start = r.lineno + 1
                lines = r.rows(n)
                if len(lines) < n:
                    raise r.error(f"per-atom snapshot at step {step} is truncated: {len(lines)} of {n} rows",
                                  "truncated", expected=n, found=len(lines))
                a, _ = _parse(lines, len(names), r.name, start, "raise")
                yield step, box, {nm: a[:, k] for k, nm in enumerate(names)}


class _AtomsIndex:
    """Per-atom positions and radii by id, for the local-dump step asked for (steps ascending)."""

    def __init__(self, it):
        self.it = _Lookahead(it)

    def get(self, step, r):
        x = self.it.peek()
        while x is not None and x[0] < step:
            self.it.pop()
            x = self.it.peek()
        if x is None or x[0] != step:
            raise r.error(f"no per-atom snapshot for time step {step} in atoms=", "atoms_mismatch", step=step)
        _, box, cols = x
        if "id" not in cols:
            raise r.error("the atoms= dump has no id column", "columns")
        for trip in (("x", "y", "z"), ("xu", "yu", "zu"), ("xs", "ys", "zs")):
            if all(t in cols for t in trip):
                xyz = np.column_stack([cols[t] for t in trip])
                if trip[0] == "xs":
                    xyz = box.lo + xyz * box.length
                break
        else:
            raise r.error("the atoms= dump has no x y z (or xu yu zu, xs ys zs) columns", "columns")
        ids = cols["id"]
        if ids.size and (ids.min() < 0 or ids.max() > 1e8 or np.any(ids != np.rint(ids))):
            raise r.error("the atoms= dump's ids are not small non-negative integers", "format")
        size = int(ids.max()) + 1 if ids.size else 0
        pos = np.full((size, 3), np.nan)
        pos[ids.astype(np.int64)] = xyz
        rad = None
        if "radius" in cols:
            rad = np.full(size, np.nan)
            rad[ids.astype(np.int64)] = cols["radius"]
        return pos, rad


def _int_line(r, what):
    ln = r.readline()
    try:
        return int(ln.split()[0])
    except (ValueError, IndexError):
        try:
            v = float(ln.split()[0])
            if v == int(v):
                return int(v)
        except (ValueError, IndexError, OverflowError):
            pass
        raise r.error(f"expected the {what} (an integer), found {ln.strip()[:60]!r}", "format")


def _float_line(r, what):
    ln = r.readline()
    try:
        return float(ln.split()[0])
    except (ValueError, IndexError):
        raise r.error(f"expected the {what} (a number), found {ln.strip()[:60]!r}", "format")


class _Box:
    def __init__(self, lo, hi, periodic, triclinic):
        self.lo, self.hi, self.periodic, self.triclinic = lo, hi, periodic, triclinic
        self.length = hi - lo

    @property
    def volume(self):
        return float(np.prod(self.length))

    @property
    def all_periodic(self):
        return bool(np.all(self.periodic))


def _box(r, flags):
    rows = []
    for _ in range(3):
        ln = r.readline()
        try:
            rows.append([float(t) for t in ln.split()])
        except ValueError:
            raise r.error(f"bad BOX BOUNDS line {ln.strip()[:60]!r}", "format")
        if len(rows[-1]) not in (2, 3):
            raise r.error(f"BOX BOUNDS line needs 2 (or 3, triclinic) numbers, found {len(rows[-1])}", "format")
    tric = any(len(x) == 3 for x in rows)
    lo = np.array([x[0] for x in rows])
    hi = np.array([x[1] for x in rows])
    bflags = [f.decode("ascii", "replace") for f in flags if f not in (b"xy", b"xz", b"yz")]
    per = np.array([f.startswith("p") for f in bflags[:3]] + [False] * (3 - len(bflags[:3])))
    return _Box(lo, hi, per, tric)


def _parse(lines, ncols, name, start_line, errors):
    """Parse data rows; returns (array (m, ncols), number of malformed rows dropped)."""
    if not lines:
        return np.empty((0, ncols)), 0
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            a = np.loadtxt(lines, dtype=np.float64, comments=None, ndmin=2)
        if a.shape == (len(lines), ncols):
            return a, 0
    except ValueError:
        pass
    # slow path: find the exact bad line(s)
    good, bad = [], 0
    for k, ln in enumerate(lines):
        toks = ln.split()
        lineno = start_line + k
        if toks and toks[0] == b"ITEM:":
            raise SourceError(f"a header line {ln.strip()[:40]!r} appears where a data row was expected "
                              "(fewer rows than NUMBER OF ENTRIES said)", file=name, line=lineno, reason="count_mismatch")
        problem = None
        if len(toks) != ncols:
            problem = f"{len(toks)} fields where {ncols} were expected"
            reason = "columns"
        else:
            try:
                good.append([float(t) for t in toks])
                continue
            except ValueError:
                badtok = next(t for t in toks if not _isfloat(t))
                problem = f"non-numeric field {badtok[:30].decode('ascii', 'replace')!r}"
                reason = "non_numeric"
        if errors == "raise":
            raise SourceError(problem, file=name, line=lineno, reason=reason)
        bad += 1
    return (np.array(good, dtype=np.float64).reshape(-1, ncols), bad)


def _isfloat(t):
    try:
        float(t)
        return True
    except ValueError:
        return False


class _Accumulator:
    """Turns chunks of raw rows into Contacts columns, preallocated to the declared row count."""

    def __init__(self, nrows, cols, is_wall, box, atoms=None):
        self.cap, self.cols, self.is_wall, self.box = nrows, cols, is_wall, box
        self.atoms = atoms
        self.n = 0
        self.size = 0
        self.out: dict[str, np.ndarray] = {}
        self.notes: list[str] = []
        self.id_max = None
        self._noted = set()

    def _col(self, name, width, dtype=np.float64):
        a = self.out.get(name)
        if a is None:
            shape = (self.size,) if width == 0 else (self.size, width)
            a = self.out[name] = np.empty(shape, dtype=dtype)
        return a

    def _reserve(self, hi):
        # grow geometrically (never trust the header's count for allocation: it may be corrupt)
        if hi <= self.size:
            return
        new = min(max(hi, 2 * self.size), max(self.cap, hi))
        for k, v in self.out.items():
            b = np.empty((new,) + v.shape[1:], dtype=v.dtype)
            b[: self.n] = v[: self.n]
            self.out[k] = b
        self.size = new

    def _note(self, s):
        if s not in self._noted:
            self._noted.add(s)
            self.notes.append(s)

    def add(self, a):
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            self._add(a)

    def _add(self, a):
        m = a.shape[0]
        if m == 0 and self.out:
            return
        lo, hi = self.n, self.n + m
        self._reserve(hi)
        c = self.cols
        F = a[:, c["force"]] if "force" in c else None
        branch = None
        if "pos" in c:
            p0 = c["pos"].start
            branch = self._col("branch", 3)[lo:hi]
            if self.is_wall:  # pos = contact point, particle centre
                np.subtract(a[:, p0:p0 + 3], a[:, p0 + 3:p0 + 6], out=branch)
                self._col("point", 3)[lo:hi] = a[:, p0:p0 + 3]
            else:  # pos = x1, x2 (remapped into the box)
                np.subtract(a[:, p0 + 3:p0 + 6], a[:, p0:p0 + 3], out=branch)
            if self.box is not None and np.any(self.box.periodic):
                if self.box.triclinic:
                    self._note("triclinic box: branch vectors not minimum-imaged")
                else:
                    for d in np.flatnonzero(self.box.periodic):
                        L = self.box.length[d]
                        col = branch[:, d]
                        col -= L * np.round(col / L)
        if self.atoms is not None:
            ids = a[:, c["id"]]
            pos_by_id, rad_by_id = self.atoms
            ia = ids[:, 2] if self.is_wall else ids[:, 0]
            known = np.isfinite(ia) & (ia >= 0) & (ia < len(pos_by_id))
            if not self.is_wall:
                ja = ids[:, 1]
                known &= np.isfinite(ja) & (ja >= 0) & (ja < len(pos_by_id))
            iai = np.where(known, ia, 0).astype(np.int64)
            jai = np.where(known, ids[:, 1], 0).astype(np.int64) if not self.is_wall else None
            xi = np.where(known[:, None], pos_by_id[iai], np.nan)
            if not np.all(np.isfinite(xi)) or (jai is not None and not np.all(np.isfinite(pos_by_id[jai][known]))):
                raise MaxforceError("the atoms= dump lacks some particle ids of the local dump at this step")
            if rad_by_id is not None:
                self._col("extra.radius_i", 0)[lo:hi] = rad_by_id[iai]
                if jai is not None:
                    self._col("extra.radius_j", 0)[lo:hi] = rad_by_id[jai]
            if branch is None and not self.is_wall:
                branch = self._col("branch", 3)[lo:hi]
                np.subtract(pos_by_id[jai], xi, out=branch)
                if self.box is not None and np.any(self.box.periodic) and not self.box.triclinic:
                    for d in np.flatnonzero(self.box.periodic):
                        L = self.box.length[d]
                        col = branch[:, d]
                        col -= L * np.round(col / L)
                self._note("branch vectors from the atoms= per-atom dump")
        if "contactPoint" in c and not self.is_wall:
            self._col("point", 3)[lo:hi] = a[:, c["contactPoint"]]
        if "id" in c:
            ids = a[:, c["id"]]
            badm = ~np.isfinite(ids) | (np.abs(ids) > 2.0**53)
            if badm.any():
                raise MaxforceError(f"particle ids must be finite integers; found {ids[badm][0]!r} "
                                    f"in data row {self.n + int(np.flatnonzero(badm.any(axis=1))[0]) + 1} of the snapshot")
            if m:
                mx = float(np.max(ids[:, :2] if not self.is_wall else ids[:, 2]))
                self.id_max = mx if self.id_max is None else max(self.id_max, mx)
            if self.is_wall:
                self._col("i", 0, np.int64)[lo:hi] = ids[:, 2]
                self._col("j", 0, np.int64)[lo:hi] = ids[:, 0]
                self._col("extra.triangle", 0, np.int64)[lo:hi] = ids[:, 1]
            else:
                self._col("i", 0, np.int64)[lo:hi] = ids[:, 0]
                self._col("j", 0, np.int64)[lo:hi] = ids[:, 1]
                self._col("extra.periodic", 0, np.bool_)[lo:hi] = ids[:, 2] != 0
        # normal and tangential: fn = -(F . n), ft = |F x n|, n = branch/|branch|
        norm = None if branch is None else np.sqrt(np.einsum("ij,ij->i", branch, branch))
        fnv = a[:, c["force_normal"]] if "force_normal" in c else None
        ftv = a[:, c["force_tangential"]] if "force_tangential" in c else None
        fn = self._col("fn", 0)[lo:hi]
        ft = self._col("ft", 0)[lo:hi]
        if fnv is not None:
            if norm is not None:
                np.divide(np.einsum("ij,ij->i", fnv, branch), norm, out=fn)
                np.negative(fn, out=fn)
                self._note("fn from force_normal (sign from the branch vector)")
            else:
                np.sqrt(np.einsum("ij,ij->i", fnv, fnv), out=fn)
                self._note("fn = |force_normal| (no pos: sign unknown, attractive contacts read as positive)")
        elif F is not None and norm is not None:
            np.divide(np.einsum("ij,ij->i", F, branch), norm, out=fn)
            np.negative(fn, out=fn)
            self._note("fn from the total force on the centre line")
        else:
            raise MaxforceError("cannot get normal forces: the dump needs force_normal, or force together with pos "
                                "(add them to the compute pair/gran/local keywords)")
        if ftv is not None:
            np.sqrt(np.einsum("ij,ij->i", ftv, ftv), out=ft)
        elif F is not None and fnv is not None:
            dv = F - fnv
            np.sqrt(np.einsum("ij,ij->i", dv, dv), out=ft)
        elif F is not None and norm is not None:
            cr = np.cross(F, branch)
            np.divide(np.sqrt(np.einsum("ij,ij->i", cr, cr)), norm, out=ft)
            self._note("ft = |F x n| from the total force (6-digit positions: Coulomb ratio good to ~1e-3)")
        else:
            raise MaxforceError("cannot get tangential forces: the dump needs force_tangential or force")
        if F is not None:
            np.negative(F, out=self._col("force", 3)[lo:hi])
        elif fnv is not None and ftv is not None:
            fo = self._col("force", 3)[lo:hi]
            np.add(fnv, ftv, out=fo)
            np.negative(fo, out=fo)
        for key, col in (("vel", "extra.vel"), ("torque", "extra.torque"), ("history", "extra.history"),
                         ("contactArea", "extra.contact_area"), ("delta", "extra.delta"), ("heatFlux", "extra.heat_flux")):
            if key in c:
                w = c[key].stop - c[key].start
                v = a[:, c[key]]
                self._col(col, 0 if w == 1 else w)[lo:hi] = v[:, 0] if w == 1 else v
        self.n = hi

    def contacts(self) -> dict:
        n = self.n
        kw = {"extra": {}}
        for k, v in self.out.items():
            v = v[:n]
            v.flags.writeable = False  # hand over without a copy: nothing else holds the buffer
            if k.startswith("extra."):
                kw["extra"][k[6:]] = v
            else:
                kw[k] = v
        if "i" in kw:
            kw["wall"] = np.full(n, self.is_wall)
        return kw
