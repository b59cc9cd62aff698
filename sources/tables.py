"""Experiment tables: any CSV/TSV/whitespace table with a column mapping (the ``table`` source).

``table``
    Any delimited text table with a column mapping: ``fn=`` and ``ft=``, or a force
    magnitude and angle (``force=``, ``angle=``; ``fn = |F| cos a``, ``ft = |F sin a|``, as
    PeGS defines its ``alpha``), optional ids, wall marker, friction, per-frame splitting,
    comment lines, header detection and units. The text itself is read in chunks by
    :func:`._text.read_table`.

Contacts measured once per side (PeGS, :mod:`.pegs`) are merged here too
(:func:`symmetrize_sides`), with self-contacts and repeated rows left out and counted.
Signed tangential values are kept in ``extra["ft_signed"]`` (``ft`` itself is the magnitude).
Negative normal forces (bad photoelastic fits) are kept and flagged (``Contacts.negative``).
"""
from __future__ import annotations

import warnings

import numpy as np

from maxforce.contacts import Contacts, Provenance, beyond_coulomb
from maxforce.errors import ArgumentError, SourceError, SourceWarning
from maxforce.registry import expand_spec

from ._checks import Repeats, choice, count, friction, positive
from ._text import CHUNK_LINES, _guess_sep, _split, read_table

__all__ = ["table", "TableSource", "read_table", "symmetrize_sides", "header_columns"]


# ---------------------------------------------------------------------- header auto-mapping
#: header spellings (lower case, units in brackets and every non-alphanumeric removed) that
#: name a column by themselves when no mapping is given
_SPELLINGS = {
    "fn": ("fn", "fnormal", "normalforce", "forcenormal", "normal", "fnorm", "forcen", "fnor"),
    "ft": ("ft", "ftangential", "tangentialforce", "forcetangential", "tangential", "ftan",
           "ftang", "forcet", "fs", "fshear", "shearforce"),
    "force": ("force", "f", "fmag", "forcemagnitude", "magnitude", "absf", "fabs", "forcemag"),
    "angle": ("angle", "alpha", "theta", "angledeg", "anglerad", "forceangle"),
}
_TABLE_SUFFIXES = (".csv", ".tsv", ".txt", ".dat", ".tab")


def _spelling(name: str) -> str:
    import re

    return re.sub(r"[^a-z0-9]", "", re.sub(r"\[.*?\]|\(.*?\)", "", name.lower()))


def header_columns(names) -> dict:
    """The column mapping a header implies by itself: ``{"fn": name, "ft": name}`` or
    ``{"force": name, "angle": name}`` (with ``"angle_unit": "deg"`` when the angle's name
    says degrees), matched case-insensitively over common spellings (``Fn``, ``F_n [N]``,
    ``normal force``, ``f_tangential``, ``|F|``, ``alpha (deg)``, ...); ``{}`` when the
    header names neither pair, or names one quantity twice."""
    hits: dict = {}
    for name in names:
        sp = _spelling(str(name))
        for key, spellings in _SPELLINGS.items():
            if sp in spellings:
                hits.setdefault(key, []).append(str(name))
    one = {k: v[0] for k, v in hits.items() if len(v) == 1}
    if "fn" in one and "ft" in one:
        return {"fn": one["fn"], "ft": one["ft"]}
    if "force" in one and "angle" in one and "fn" not in hits and "ft" not in hits:
        out = {"force": one["force"], "angle": one["angle"]}
        if "deg" in one["angle"].lower():
            out["angle_unit"] = "deg"
        return out
    return {}


def _first_line(text: str, comment):
    for ln in text.splitlines():
        if comment:
            ln = ln.split(comment, 1)[0]
        if ln.strip():
            return ln
    return None


def _header_of(line, sep):
    sep = _guess_sep(line) if sep == "auto" else sep
    return [t.strip().strip('"').strip("'") for t in _split(line, sep)]


def _auto_columns(path, sep, comment):
    """The mapping the first line of ``path`` implies (:func:`header_columns`) and the header."""
    from maxforce.registry import open_binary

    with open_binary(path) as f:
        head = f.read(1 << 16).decode(errors="replace")
    line = _first_line(head, comment)
    names = _header_of(line, sep) if line is not None else []
    return header_columns(names), names


def sniff(path, head: bytes):
    """The ``table`` source reads a ``.csv``/``.tsv``/``.txt``/``.dat``/``.tab`` file (``.gz``
    too) whose header names its columns by itself (:func:`header_columns`)."""
    name = path.name.lower()
    name = name[:-3] if name.endswith(".gz") else name
    if not name.endswith(_TABLE_SUFFIXES):
        return False
    line = _first_line(head.decode(errors="replace"), "#")
    return bool(line is not None and header_columns(_header_of(line, "auto")))


def _frames(stream, has_frame, name, duplicates):
    """Group streamed chunks into frames (contiguous runs of equal frame value).

    Yields ``(frame value, data, line numbers, first line of the next frame or None)``.
    With ``duplicates="first"`` the rows of a frame's later blocks are left out, and counted
    in one :class:`SourceWarning` at the end of the file (the snapshot of that frame has
    already been yielded, so its provenance cannot carry them).
    """
    buf: list = []
    cur = None
    seen = set()
    skip = False
    skipped = Repeats(name)

    def flush(next_first=None):
        if not buf:
            return None
        data = {k: np.concatenate([b[0][k] for b in buf]) for k in buf[0][0]}
        lines = np.concatenate([b[1] for b in buf])
        return cur, data, lines, next_first

    for data, lines in stream:
        if not has_frame:
            buf.append((data, lines))
            continue
        fr = data["frame"]
        if fr.size == 0:
            continue
        cuts = np.flatnonzero(np.diff(fr) != 0) + 1
        starts = np.r_[0, cuts]
        ends = np.r_[cuts, fr.size]
        for s, e in zip(starts, ends):
            v = fr[s]
            if cur is not None and v != cur:
                out = flush(int(lines[s]))
                buf = []
                if out is not None:
                    yield out
            if v != cur:
                skip = False
                if v in seen:
                    if duplicates == "raise":
                        raise SourceError(f"frame {v:g} appears again (its rows are not contiguous, or the file holds it twice); "
                                          "pass duplicates='keep' or 'first'", file=name, line=int(lines[s]),
                                          reason="duplicate_frame", frame=float(v))
                    skip = duplicates == "first"
                seen.add(v)
                cur = v
            if not skip:
                buf.append(({k: d[s:e] for k, d in data.items()}, lines[s:e]))
            else:
                skipped.add(float(v), e - s)
    out = flush()
    if out is not None:
        yield out
    skipped.warn()


def _counts(d) -> str:
    return ", ".join(f"{v} {k.replace('_', ' ')} row(s)" for k, v in sorted(d.items()))


def _ids(x, name, what, lines):
    if x is None:
        return None
    badm = ~np.isfinite(x) | (x != np.rint(x)) | (np.abs(x) > 2.0**53)
    if x.size and badm.any():
        k = int(np.flatnonzero(badm)[0])
        raise SourceError(f"{what} must be integers; found {x[k]!r}", file=name, line=int(lines[k]), reason="non_numeric")
    return x.astype(np.int64)


class TableSource:
    """The ``table`` source (see the module docstring and ``docs/sources.md``)."""

    description = "CSV/TSV/whitespace tables with a column mapping (fn/ft or |F| + angle), per-frame splitting"
    name = "table"

    def sniff(self, path, head):
        """See :func:`sniff`."""
        return sniff(path, head)

    def iter_load(self, spec, *, fn=None, ft=None, force=None, angle=None, angle_unit="rad", frame=None,
                  i=None, j=None, wall_id=None, mu=None, mu_contact=None, sliding=None, extra=(),
                  sep="auto", comment="#", header=None, names=None, units=None, scale=1.0,
                  errors="raise", duplicates="raise", empty="keep", chunk_lines=CHUNK_LINES, _symmetrize=None,
                  _source="table", _fixed_options=None, _unique_pairs=False):
        """Stream the snapshots (one per frame value, or one per file) of delimited table(s).

        Parameters
        ----------
        fn, ft : str or int
            Columns of the normal and tangential forces (header name or 0-based index).
            ``ft`` may be signed; ``ft`` becomes its magnitude, the sign is kept in
            ``extra["ft_signed"]``. When no column is given (none of ``fn``, ``ft``,
            ``force``, ``angle``), each file's header maps itself (:func:`header_columns`:
            ``fn``/``ft`` or ``force``/``angle`` in common spellings, any case); the mapping
            taken is in the provenance's options and notes.
        force, angle : str or int
            Alternatively a force magnitude and its angle to the normal (``angle_unit``
            ``"rad"`` or ``"deg"``): ``fn = |F| cos(angle)``, ``ft = |F sin(angle)|``.
        frame : str or int, optional
            Column whose value changes from one snapshot to the next (rows of a frame must be
            contiguous); the frame value becomes ``step`` when it is an integer.
        i, j : str or int, optional
            Particle id columns. ``wall_id``: the ``j`` value marking a wall contact (PeGS: -1).
        mu : float, optional
            The friction coefficient. ``mu_contact``/``sliding``: optional per-contact columns.
        extra : sequence of str or int
            Further numeric columns to carry along in ``Contacts.extra``.
        sep : "auto", None or str
            Field separator (``None`` = whitespace; ``"auto"`` guesses from the first data line).
        comment : str or None
            Comment marker (whole lines and trailing comments).
        header : bool, optional
            Whether the first line is a header (default: guessed: any non-numeric field).
        names : sequence of str, optional
            Column names for a headerless table.
        units : dict, optional
            e.g. ``{"force": "N"}``.
        scale : float
            Multiply the forces by this (e.g. a calibration); finite and > 0.
        errors : {"raise", "warn"}
            ``"warn"`` skips malformed rows, non-finite forces and self-contacts (``i == j``),
            counted per snapshot in ``provenance.dropped`` (and in ``rows_in``), with one
            counted ``SourceWarning`` per file.
        duplicates : {"raise", "keep", "first"}
            A frame value that reappears after other frames: an error, a snapshot per block,
            or the first block only (the rows left out are counted in a ``SourceWarning``).
        empty : {"keep", "skip", "raise"}
            A file with no data rows.
        """
        auto = fn is None and ft is None and force is None and angle is None and _fixed_options is None
        if auto:
            yield from self._auto(spec, dict(frame=frame, i=i, j=j, wall_id=wall_id, mu=mu,
                                             mu_contact=mu_contact, sliding=sliding, extra=extra,
                                             angle_unit=angle_unit, sep=sep, comment=comment,
                                             header=header, names=names, units=units, scale=scale,
                                             errors=errors, duplicates=duplicates, empty=empty,
                                             chunk_lines=chunk_lines, _source=_source))
            return
        if (fn is None) == (force is None):
            raise ArgumentError("load('table')", "columns", None, "fn= and ft=, or force= and angle=",
                                message="give either fn= and ft= columns, or force= and angle= columns")
        if fn is not None and ft is None:
            raise ArgumentError("load('table')", "ft", None, "a column when fn= is given",
                                message="fn= needs ft= too (pass a column of zeros if the table has none)")
        if force is not None and angle is None:
            raise ArgumentError("load('table')", "angle", None, "a column when force= is given",
                                message="force= needs angle= (the angle between the force and the contact normal)")
        choice("angle_unit", angle_unit, ("rad", "deg"))
        for opt, val, allowed in (("errors", errors, ("raise", "warn")), ("duplicates", duplicates, ("raise", "keep", "first")),
                                  ("empty", empty, ("keep", "skip", "raise"))):
            choice(opt, val, allowed)
        mu = friction(mu)
        scale = positive("scale", scale)
        if not (sep in ("auto", None) or (isinstance(sep, str) and sep)):
            raise ArgumentError("load('table')", "sep", sep, "'auto', None or a non-empty string",
                                message=f"sep must be 'auto', None (whitespace) or a non-empty string; got {sep!r}")
        if not (comment is None or (isinstance(comment, str) and comment)):
            raise ArgumentError("load('table')", "comment", comment, "None or a non-empty string",
                                message=f"comment must be None or a non-empty string; got {comment!r}")
        if header is not None and not isinstance(header, bool):
            raise ArgumentError("load('table')", "header", header, "True, False or None",
                                message=f"header must be True, False or None (detect); got {header!r}")
        if wall_id is not None and (isinstance(wall_id, bool) or not isinstance(wall_id, (int, np.integer))):
            raise ArgumentError("load('table')", "wall_id", wall_id, "an integer",
                                message=f"wall_id must be the integer j value that marks a wall (PeGS: -1); got {wall_id!r}")
        chunk_lines = count("chunk_lines", chunk_lines)
        if units is not None and not isinstance(units, dict):
            raise ArgumentError("load('table')", "units", units, "a dict such as {'force': 'N'}",
                                message=f"units must be a dict such as {{'force': 'N'}}; got {units!r}")
        extra = [extra] if isinstance(extra, (str, int)) else list(extra)
        bad = [e for e in extra if isinstance(e, bool) or not isinstance(e, (str, int, np.integer))]
        if bad:
            raise ArgumentError("load('table')", "extra", bad[0], "header names or 0-based indices",
                                message=f"extra= lists columns by header name or 0-based index; got {bad[0]!r}")
        cols = {"fn": fn, "ft": ft, "force": force, "angle": angle, "frame": frame, "i": i, "j": j,
                "mu_contact": mu_contact, "sliding": sliding}
        for e in extra:
            cols[f"extra:{e}"] = e
        options = _fixed_options or {k: v for k, v in dict(fn=fn, ft=ft, force=force, angle=angle, frame=frame, i=i, j=j,
                                                             wall_id=wall_id, scale=scale).items() if v is not None}
        for path in expand_spec(spec):
            yield from self._read_file(path, cols, frame is not None, dict(
                angle_unit=angle_unit, wall_id=wall_id, mu=mu, sep=sep, comment=comment, header=header,
                names=names, units=units or {}, scale=float(scale), errors=errors, duplicates=duplicates,
                empty=empty, chunk_lines=chunk_lines, symmetrize=_symmetrize, source=_source, options=options,
                unique_pairs=_unique_pairs))

    def _auto(self, spec, kw):
        """``iter_load`` with each file's columns told from its header (no mapping given)."""
        from dataclasses import replace

        for path in expand_spec(spec):
            if kw["names"] is not None:
                cols, names = header_columns(kw["names"]), list(kw["names"])
            else:
                cols, names = _auto_columns(path, kw["sep"], kw["comment"])
            if not cols:
                raise ArgumentError("load('table')", "columns", None, "fn= and ft=, or force= and angle=",
                                    message=f"{path}: no column mapping given and the header "
                                            f"{names[:12]!r} names no fn/ft (or force/angle) column by "
                                            "itself; give fn= and ft= (or force= and angle=) columns, "
                                            "by header name or 0-based index")
            k = dict(kw, **cols)
            note = "columns told from the header: " + ", ".join(f"{a} = {b!r}" for a, b in cols.items())
            for snap in self.iter_load(path, **k):
                yield replace(snap, provenance=snap.provenance.with_note(note))

    def _read_file(self, path, cols, has_frame, o):
        name = str(path)
        stream = read_table(path, cols, sep=o["sep"], comment=o["comment"], header=o["header"], names=o["names"],
                            errors=o["errors"], chunk_lines=o["chunk_lines"])
        _, info = next(stream)
        produced = 0
        taken = [0]   # malformed rows already attributed to a snapshot

        def bad_before(limit):
            """Malformed rows not yet attributed with a line number below ``limit`` (None: all)."""
            allbad = np.concatenate(info["bad_lines"]) if info["bad_lines"] else np.empty(0, np.int64)
            upto = allbad.size if limit is None else int(np.searchsorted(allbad, limit))
            n, taken[0] = max(upto - taken[0], 0), max(upto, taken[0])
            return n

        def bad_left():
            return bad_before(None)

        lost: dict = {}
        for fr, data, lines, next_first in _frames(stream, has_frame, name, o["duplicates"]):
            # a malformed row belongs to the frame of the good rows before it
            snap = self._snapshot(fr, data, lines, name, info, o, bad_before(next_first))
            if snap is None:
                continue
            produced += 1
            for k, v in snap.provenance.dropped.items():
                lost[k] = lost.get(k, 0) + v
            yield snap
        if produced == 0 and info["bad"]:
            lost["malformed"] = info["bad"]
        if lost:
            warnings.warn(f"{name}: skipped {_counts(lost)} (errors='warn'; counted in provenance.dropped)",
                          SourceWarning, stacklevel=4)
        if produced == 0:
            nbad = bad_left()
            if o["empty"] == "raise":
                raise SourceError("no data rows" + (f" ({nbad} malformed row(s) skipped)" if nbad else ""),
                                  file=name, reason="empty", malformed=nbad)
            if o["empty"] == "keep":
                yield Contacts(fn=np.empty(0), ft=np.empty(0), mu=o["mu"], units=o["units"],
                               provenance=Provenance(o["source"], file=name, rows_in=nbad, options=o["options"],
                                                     dropped={"malformed": nbad} if nbad else {},
                                                     notes=("no data rows",)))

    def _snapshot(self, fr, data, lines, name, info, o, nbad=0):
        notes = []
        dropped = {"malformed": nbad} if nbad else {}
        rows_in = int(lines.size) + nbad
        sc = o["scale"]
        if "fn" in data:
            fnv = data["fn"] * sc
            fts = data["ft"] * sc
        else:
            F = data["force"] * sc
            a = data["angle"] if o["angle_unit"] == "rad" else np.deg2rad(data["angle"])
            fa = np.abs(data["angle"][np.isfinite(data["angle"])])
            if o["angle_unit"] == "rad" and fa.size and fa.min() > 2 * np.pi:
                warnings.warn(f"{name}: every angle exceeds 2 pi (smallest |angle| {fa.min():g}): they look like "
                              "degrees; pass angle_unit='deg' if they are", SourceWarning, stacklevel=5)
                notes.append("every angle exceeds 2 pi (degrees read as radians?)")
            fnv = F * np.cos(a)
            fts = F * np.sin(a)
            notes.append("fn = |F| cos(angle), ft = |F sin(angle)|")
        bad_nf = ~np.isfinite(fnv) | ~np.isfinite(fts)
        if bad_nf.any():
            k = int(np.flatnonzero(bad_nf)[0])
            if o["errors"] == "raise":
                raise SourceError(f"non-finite force {fnv[k]!r}/{fts[k]!r}", file=name, line=int(lines[k]), reason="non_finite")
            keep = ~bad_nf
            data = {k2: v[keep] for k2, v in data.items()}
            lines, fnv, fts = lines[keep], fnv[keep], fts[keep]
            info["bad"] += int(bad_nf.sum())
            dropped["non_finite"] = int(bad_nf.sum())
        ii = _ids(data.get("i"), name, "i ids", lines)
        jj = _ids(data.get("j"), name, "j ids", lines)
        wall = None
        if jj is not None and o["wall_id"] is not None:
            wall = jj == int(o["wall_id"])
        elif ii is not None and jj is not None:
            wall = np.zeros(ii.size, bool)
        extra = {"ft_signed": fts} if np.any(fts < 0) else {}
        for k, v in data.items():
            if k.startswith("extra:"):
                extra[k[6:]] = v
        kw = dict(fn=fnv, ft=np.abs(fts), i=ii, j=jj, wall=wall,
                  mu_contact=data.get("mu_contact"),
                  sliding=None if data.get("sliding") is None else data["sliding"] != 0, extra=extra)
        if ii is not None and jj is not None:
            kw, lines = _drop_self_contacts(kw, lines, name, o["errors"], dropped, notes)
            if o["unique_pairs"]:
                kw, lines = _drop_repeated_pairs(kw, lines, name, o["errors"], dropped, notes)
        sym = o["symmetrize"]
        if sym is not None and ii is not None and jj is not None:
            kw, snotes, sdrop = symmetrize_sides(kw, mode=sym, name=name, lines=lines, errors=o["errors"])
            notes.extend(snotes)
            for k2, v in sdrop.items():
                dropped[k2] = dropped.get(k2, 0) + v
        nneg = int((kw["fn"] < 0).sum())
        if nneg:
            notes.append(f"{nneg} contact(s) with fn < 0 kept (flagged: Contacts.negative)")
        if o["mu"] is not None:
            mu = o["mu"] if kw.get("mu_contact") is None else kw["mu_contact"]
            nover = int(beyond_coulomb(kw["fn"], kw["ft"], mu).sum())
            if nover:
                notes.append(f"{nover} contact(s) with ft > mu fn kept (Contacts.over_coulomb())")
        step = None
        if fr is not None and np.isfinite(fr) and fr == int(fr):
            step = int(fr)
        prov = Provenance(o["source"], file=name, lines=(int(lines[0]), int(lines[-1])) if lines.size else None,
                          rows_in=rows_in, dropped=dropped, notes=tuple(notes),
                          options={**o["options"], **({"frame_value": float(fr)} if fr is not None else {})})
        return Contacts(**kw, step=step, mu=o["mu"], units=o["units"], provenance=prov)


def symmetrize_sides(kw: dict, *, mode: str, name=None, lines=None, errors="raise"):
    """Combine the two independent per-side estimates of each particle-particle contact.

    ``mode="average"``: one row per unordered pair ``{i, j}`` (``i < j``): ``fn`` = mean of
    the sides, ``ft`` = mean of the magnitudes; ``extra["fn_sides"]``/``["ft_sides"]`` hold
    both (NaN for a missing side) and ``extra["sides"]`` the count. ``mode="both"``: rows kept.
    Wall rows pass through unchanged. A pair with more than two rows raises
    (``errors="raise"``) or keeps its first two, the others counted as dropped
    ``"duplicate_row"``. Returns the new column dict, provenance notes and dropped counts.
    """
    if mode not in ("average", "both"):
        raise ArgumentError("load('table')", "symmetrize", mode, "'average' or 'both'",
                            message=f"symmetrize must be 'average' or 'both'; got {mode!r}")
    i, j = kw["i"], kw["j"]
    wall = kw["wall"] if kw.get("wall") is not None else np.zeros(i.size, bool)
    pp = ~wall
    a = np.minimum(i, j)
    b = np.maximum(i, j)
    key_order = np.lexsort((b[pp], a[pp]))
    idx = np.flatnonzero(pp)[key_order]
    if idx.size:
        newgrp = np.r_[True, (a[idx][1:] != a[idx][:-1]) | (b[idx][1:] != b[idx][:-1])]
    else:
        newgrp = np.zeros(0, bool)
    gid = np.cumsum(newgrp) - 1
    ngroups = int(gid[-1] + 1) if idx.size else 0
    counts = np.bincount(gid, minlength=ngroups) if ngroups else np.zeros(0, np.int64)
    if np.any(counts > 2):
        g = int(np.flatnonzero(counts > 2)[0])
        rows = idx[gid == g]
        msg = (f"contact {a[rows[0]]}-{b[rows[0]]} appears {counts[g]} times in one frame "
               f"(at most one row per side expected)")
        if errors == "raise":
            raise SourceError(msg + "; pass errors='warn' to keep the first two", file=name,
                              line=None if lines is None else int(lines[rows[-1]]), reason="duplicate_row")
    nmore = int(np.maximum(counts - 2, 0).sum())
    dropped = {"duplicate_row": nmore} if nmore and mode == "average" else {}
    n2 = int((counts == 2).sum())
    n1 = int((counts == 1).sum())
    nw = int(wall.sum())
    if mode == "both":
        return kw, [f"symmetrize='both': every row kept ({n2} contacts seen from both sides appear twice, "
                    f"{n1} from one side, {nw} wall rows)"], {}
    fn, ft = kw["fn"], kw["ft"]
    first = np.flatnonzero(newgrp)
    fn_sides = np.full((ngroups, 2), np.nan)
    ft_sides = np.full((ngroups, 2), np.nan)
    pos_in_group = np.arange(idx.size) - first[gid] if idx.size else np.zeros(0, np.int64)
    sel = pos_in_group < 2
    fn_sides[gid[sel], pos_in_group[sel]] = fn[idx[sel]]
    ft_sides[gid[sel], pos_in_group[sel]] = ft[idx[sel]]
    lead = idx[first]
    out = {}
    out["fn"] = np.r_[np.nanmean(fn_sides, axis=1) if ngroups else np.empty(0), fn[wall]]
    out["ft"] = np.r_[np.nanmean(ft_sides, axis=1) if ngroups else np.empty(0), ft[wall]]
    out["i"] = np.r_[a[lead], i[wall]]
    out["j"] = np.r_[b[lead], j[wall]]
    out["wall"] = np.r_[np.zeros(ngroups, bool), np.ones(nw, bool)]
    for k in ("mu_contact", "sliding"):
        v = kw.get(k)
        out[k] = None if v is None else np.r_[v[lead], v[wall]]
    wfn = np.full((nw, 2), np.nan)
    wft = np.full((nw, 2), np.nan)
    wfn[:, 0] = fn[wall]
    wft[:, 0] = ft[wall]
    extra = {"fn_sides": np.r_[fn_sides, wfn], "ft_sides": np.r_[ft_sides, wft],
             "sides": np.r_[np.minimum(counts, 2), np.ones(nw, np.int64)].astype(np.int64)}
    # a signed ft ("ft_signed" extra) is not carried per side: the two sides' signs are not
    # comparable between the two fits; their magnitudes are in ft_sides
    out["extra"] = extra
    notes = [f"symmetrize='average': {n2} contacts averaged over their two sides (fn mean, |ft| mean), "
             f"{n1} seen from one side kept as is, {nw} wall rows; {i.size} rows -> {ngroups + nw} contacts"]
    if nmore:
        notes.append(f"{nmore} row(s) beyond two per contact left out (errors='warn')")
    return out, notes, dropped


def _take_rows(kw, keep):
    out = dict(kw)
    for k, v in kw.items():
        if k == "extra":
            out[k] = {e: x[keep] for e, x in v.items()}
        elif v is not None:
            out[k] = v[keep]
    return out


def _drop_self_contacts(kw, lines, name, errors, dropped, notes):
    """Rows with ``i == j`` that are not wall rows: a particle does not touch itself."""
    wall = kw["wall"] if kw.get("wall") is not None else np.zeros(kw["i"].size, bool)
    self_ = (kw["i"] == kw["j"]) & ~wall
    if not self_.any():
        return kw, lines
    k = int(np.flatnonzero(self_)[0])
    if errors == "raise":
        raise SourceError(f"self-contact: particle {int(kw['i'][k])} touches itself (i == j); pass errors='warn' "
                          "to leave such rows out (counted)", file=name, line=int(lines[k]), reason="self_contact")
    n = int(self_.sum())
    dropped["self_contact"] = dropped.get("self_contact", 0) + n
    notes.append(f"{n} self-contact row(s) (i == j) left out")
    return _take_rows(kw, ~self_), lines[~self_]


def _drop_repeated_pairs(kw, lines, name, errors, dropped, notes):
    """A file with one row per contact (bonds) holding a pair twice (as ``i, j`` or ``j, i``)."""
    pp = ~(kw["wall"] if kw.get("wall") is not None else np.zeros(kw["i"].size, bool))
    a, b = np.minimum(kw["i"], kw["j"]), np.maximum(kw["i"], kw["j"])
    key = np.where(pp, a, -1 - np.arange(a.size)), np.where(pp, b, -1)
    _, first = np.unique(np.stack(key, axis=1), axis=0, return_index=True)
    rep_ = np.ones(a.size, bool)
    rep_[first] = False
    if not rep_.any():
        return kw, lines
    k = int(np.flatnonzero(rep_)[0])
    if errors == "raise":
        raise SourceError(f"contact {int(a[k])}-{int(b[k])} appears twice (this file holds one row per contact); "
                          "pass errors='warn' to keep the first row (counted)", file=name, line=int(lines[k]),
                          reason="duplicate_row")
    n = int(rep_.sum())
    dropped["duplicate_row"] = dropped.get("duplicate_row", 0) + n
    notes.append(f"{n} repeated row(s) of one contact left out (first kept)")
    return _take_rows(kw, ~rep_), lines[~rep_]


table = TableSource()
