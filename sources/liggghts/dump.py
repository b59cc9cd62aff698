"""Streaming reader of ``dump local`` files: headers, chunked numeric rows, boxes, decomposition."""
from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np

from maxforce.contacts import Contacts, Provenance
from maxforce.errors import ArgumentError, SourceError, SourceWarning, quote
from maxforce.registry import open_binary

from .decompose import branch_vectors, particle_ids, total_force
from .rows import Reader as _Reader, read_rows
from .script import columns, infer_layout

CHUNK_ROWS = 65536
_NO_IDS, _NO_FLAGS = np.empty(0, np.int64), np.empty(0, np.bool_)

def _iter_files(paths, opts):
    for p in paths:
        yield from _read_file(p, opts)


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
            produced = 0
            while True:
                try:
                    snap = _read_snapshot(r, opts, warned)
                except (OSError, EOFError) as e:  # corrupt .gz and the like
                    raise r.error(f"cannot read: {e}", "io") from e
                if snap is None:
                    break
                produced += 1
                yield snap
            if not produced:
                # 0 bytes, only whitespace, an empty .gz: no step to report, but never silence
                if opts["empty"] == "raise":
                    raise SourceError("the file holds no snapshot (it is empty or only whitespace)", file=name,
                                      reason="empty")
                if opts["empty"] == "keep":
                    yield Contacts(fn=np.empty(0), ft=np.empty(0), mu=opts["mu"], units=opts["units"],
                                   provenance=Provenance("liggghts", file=name, rows_in=0,
                                                         notes=("empty file: no snapshot",)))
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
                raise r.error(f"expected an 'ITEM:' header line, found {quote(s)} (more rows than NUMBER OF ENTRIES said, "
                              "or not a dump local file)", "count_mismatch")
            raise r.error(f"expected an 'ITEM:' header line, found {quote(s)}", "format")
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
            raise r.error(f"unknown header item {quote(s.decode('ascii', 'replace'))}", "format")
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
    inferred = None
    if len(names) != ncols and keywords is None and script is None:
        # no keywords and no deck: the column count alone, where it tells the used blocks apart
        inferred = infer_layout(len(names), history_size=opts["history_size"])
        if inferred is not None:
            cols, ncols = inferred[0], len(names)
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
    # preallocate as many rows as the header says, if the rest of the file can hold them (a
    # field takes >= 2 bytes) and up to 4M rows; beyond, the columns grow geometrically
    acc = _Accumulator(nrows, cols, is_wall, box, atoms, sure=min(r.bytes_left() // (2 * ncols), 1 << 22),
                       where=(r.name, header_line))
    acc.add(np.empty((0, ncols)))  # allocate the columns (and check the keywords suffice)
    got = 0
    dropped_rows = 0
    truncated = False
    out = None
    while got < nrows:
        want = min(opts["chunk_rows"], nrows - got)
        if out is None:
            out = np.empty((want, ncols))
        data, nlines, bad = read_rows(r, want, ncols, opts["errors"], out=out)
        dropped_rows += bad
        acc.add(data)
        got += nlines
        if nlines < want:
            truncated = True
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
            raise ArgumentError("load('liggghts')", "volume", vol, "a number or 'box'",
                                message=f"volume must be a number or 'box'; got {vol!r}")
        vol = box.volume if box is not None else None
    elif vol is None and box is not None and box.all_periodic and not is_wall:
        vol = box.volume
        notes.append("volume = periodic box volume")
    if inferred is not None:
        notes.append(f"keywords inferred from the {ncols} columns (no keywords= and no deck): read as "
                     f"{' '.join(cols)}, the other columns left unread (the count fits "
                     f"{' | '.join(inferred[1])}); pass keywords= to read them")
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
        raise r.error(f"expected the {what} (an integer), found {quote(ln.strip())}", "format")


def _float_line(r, what):
    ln = r.readline()
    try:
        return float(ln.split()[0])
    except (ValueError, IndexError):
        raise r.error(f"expected the {what} (a number), found {quote(ln.strip())}", "format")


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
            raise r.error(f"bad BOX BOUNDS line {quote(ln.strip())}", "format")
        if len(rows[-1]) not in (2, 3):
            raise r.error(f"BOX BOUNDS line needs 2 (or 3, triclinic) numbers, found {len(rows[-1])}", "format")
    tric = any(len(x) == 3 for x in rows)
    lo = np.array([x[0] for x in rows])
    hi = np.array([x[1] for x in rows])
    bflags = [f.decode("ascii", "replace") for f in flags if f not in (b"xy", b"xz", b"yz")]
    per = np.array([f.startswith("p") for f in bflags[:3]] + [False] * (3 - len(bflags[:3])))
    return _Box(lo, hi, per, tric)


class _Accumulator:
    """Turns chunks of raw rows into Contacts columns, preallocated to the declared row count."""

    def __init__(self, nrows, cols, is_wall, box, atoms=None, sure=0, where=(None, None)):
        self.cap, self.cols, self.is_wall, self.box = nrows, cols, is_wall, box
        self.where = where   # file name and header line, for error messages
        self.sure = min(nrows, sure)   # rows the rest of the file can certainly hold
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
        # grow geometrically (never trust the header's count for allocation beyond what the
        # file's size can back: it may be corrupt)
        if hi <= self.size:
            return
        new = min(max(hi, 2 * self.size, self.sure), max(self.cap, hi))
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
                self._col("point", 3)[lo:hi] = a[:, p0:p0 + 3]
            # pairs: pos = x1, x2 (remapped into the box); minimum image along periodic directions
            image = np.zeros(3, dtype=np.bool_)
            if self.box is not None and np.any(self.box.periodic):
                if self.box.triclinic:
                    self._note("triclinic box: branch vectors not minimum-imaged")
                else:
                    image = np.asarray(self.box.periodic, dtype=np.bool_)
            L = np.asarray(self.box.length if self.box is not None else np.ones(3), dtype=np.float64)
            branch_vectors(a, p0, self.is_wall, image, L, branch)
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
                raise SourceError("the atoms= dump lacks some particle ids of the local dump at this step", reason='atoms_missing')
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
            i, j = self._col("i", 0, np.int64)[lo:hi], self._col("j", 0, np.int64)[lo:hi]
            if self.is_wall:   # id = mesh, triangle, particle
                tri, per = self._col("extra.triangle", 0, np.int64)[lo:hi], _NO_FLAGS
            else:              # id = id1, id2, periodic flag
                tri, per = _NO_IDS, self._col("extra.periodic", 0, np.bool_)[lo:hi]
            bad, mx = particle_ids(a, c["id"].start, self.is_wall, i, j, tri, per)
            if bad >= 0:
                row = a[bad, c["id"]]
                name, hl = self.where
                raise SourceError(f"particle ids must be finite non-negative integers; found {row.tolist()} in data row "
                                  f"{self.n + bad + 1} of the snapshot", file=name,
                                  line=None if hl is None else hl + self.n + bad + 1, reason="bad_id",
                                  ids=row.tolist())
            if m:
                self.id_max = mx if self.id_max is None else max(self.id_max, mx)
        # normal and tangential: fn = -(F . n), ft = |F x n|, n = branch/|branch|
        fnv = a[:, c["force_normal"]] if "force_normal" in c else None
        ftv = a[:, c["force_tangential"]] if "force_tangential" in c else None
        fn = self._col("fn", 0)[lo:hi]
        ft = self._col("ft", 0)[lo:hi]
        if F is not None and branch is not None and fnv is None and ftv is None:
            total_force(a, c["force"].start, branch, fn, ft, self._col("force", 3)[lo:hi])
            self._note("fn from the total force on the centre line")
            self._note("ft = |F x n| from the total force (6-digit positions: Coulomb ratio good to ~1e-3)")
        else:
            self._split(F, fnv, ftv, branch, fn, ft, lo, hi)
        for key, col in (("vel", "extra.vel"), ("torque", "extra.torque"), ("history", "extra.history"),
                         ("contactArea", "extra.contact_area"), ("delta", "extra.delta"), ("heatFlux", "extra.heat_flux")):
            if key in c:
                w = c[key].stop - c[key].start
                v = a[:, c[key]]
                self._col(col, 0 if w == 1 else w)[lo:hi] = v[:, 0] if w == 1 else v
        self.n = hi

    def _split(self, F, fnv, ftv, branch, fn, ft, lo, hi):
        """fn, ft and force from force_normal / force_tangential (or the total force without pos)."""
        norm = None if branch is None else np.sqrt(np.einsum("ij,ij->i", branch, branch))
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
            raise SourceError("cannot get normal forces: the dump needs force_normal, or force together with pos "
                                "(add them to the compute pair/gran/local keywords)", reason='columns', missing=('force_normal',))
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
            raise SourceError("cannot get tangential forces: the dump needs force_tangential or force", reason='columns', missing=('force_tangential',))
        if F is not None:
            np.negative(F, out=self._col("force", 3)[lo:hi])
        elif fnv is not None and ftv is not None:
            fo = self._col("force", 3)[lo:hi]
            np.add(fnv, ftv, out=fo)
            np.negative(fo, out=fo)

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
