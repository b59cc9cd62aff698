"""MercuryDPM ``.fstat`` contact-force files (``BaseInteraction::writeToFStat``).

Each output time starts with three ``#`` lines (``DPMBase::writeFstatHeader``):
``# time 0`` / ``# xmin ymin zmin xmax ymax zmax`` / ``# rmin rmax r1 r2 r3 r4``; then one row
per contact *side*, 16 whitespace-separated columns::

    time  i  j  cx cy cz  delta  delta_t  fn  ft  nx ny nz  tx ty tz

``i, j`` are 0-based particle indices; ``j < 0`` is wall number ``-j - 1``. ``fn`` is the
normal force (positive repulsive), ``ft`` the tangential magnitude, ``(c)`` the contact point,
``(n)``/``(t)`` unit normal and tangential directions. Particle-particle contacts are written
twice, as ``(i, j)`` and ``(j, i)`` with the same forces: ``pairs="once"`` (default) keeps the
``i < j`` row of each pair (the provenance counts any pair that has one row only, which is
then kept; two rows of a pair that disagree in ``fn`` or ``ft`` raise, or with
``errors="warn"`` are counted and the ``i < j`` row kept); ``pairs="both"`` keeps every row.
Rows with a non-finite force raise ``reason="non_finite"`` (``errors="warn"``: dropped and
counted in ``provenance.dropped``).
"""
from __future__ import annotations

import warnings

import numpy as np

from maxforce.contacts import Contacts, Provenance, beyond_coulomb
from maxforce.errors import ArgumentError, SourceError, SourceWarning, quote
from maxforce.registry import expand_spec, open_binary, read_line

from ._checks import Repeats, choice, friction

__all__ = ["description", "iter_load", "sniff", "NCOLS"]

description = "MercuryDPM .fstat contact files (fn, |ft|, contact point, normal and tangent; walls marked)"

NCOLS = 16


def sniff(path, head):
    """A MercuryDPM contact file: named ``*.fstat`` (or ``*.fstat.gz``)."""
    name = path.name.lower()
    return name.endswith(".fstat") or name.endswith(".fstat.gz")


def iter_load(spec, *, pairs="once", mu=None, units=None, errors="raise", duplicates="raise", empty="keep"):
    """Stream the output times of MercuryDPM ``.fstat`` file(s), one ``Contacts`` each.

    Parameters
    ----------
    spec : path, glob, directory or list
    pairs : {"once", "both"}
        Keep one row per particle-particle contact (default) or both of its rows.
    mu : float, optional
        Friction coefficient (MercuryDPM does not write it to the .fstat).
    units : dict, optional
        MercuryDPM is unit-free; default ``{}`` (unstated).
    errors : {"raise", "warn"}
        ``"warn"`` skips malformed rows with one counted ``SourceWarning`` per file.
    duplicates : {"raise", "keep", "first"}
        An output time that appears twice.
    empty : {"keep", "skip", "raise"}
        Output times with no contacts (files start with an empty t = 0 block).
    """
    for opt, val, allowed in (("pairs", pairs, ("once", "both")), ("errors", errors, ("raise", "warn")),
                              ("duplicates", duplicates, ("raise", "keep", "first")),
                              ("empty", empty, ("keep", "skip", "raise"))):
        choice(opt, val, allowed)
    mu = friction(mu)
    if units is not None and not isinstance(units, dict):
        raise ArgumentError("load('mercurydpm')", "units", units, "a dict such as {'force': 'N'}",
                            message=f"units must be a dict such as {{'force': 'N'}}; got {units!r}")
    for path in expand_spec(spec, pattern="*.fstat"):
        yield from _read(path, pairs, mu, units or {}, errors, duplicates, empty)


def _read(path, pairs, mu, units, errors, duplicates, empty):
    name = str(path)
    seen = set()
    bad_total = 0
    mism_total = 0
    produced = 0
    repeats = Repeats(name, "output time")
    with open_binary(path) as f:
        lineno = 0
        header: list = []
        header_line = None
        rows: list = []
        row_lines: list = []

        def finish():
            nonlocal bad_total
            if header_line is None and not rows:
                return None
            if header_line is None:
                raise SourceError("contact rows before any '#' header block", file=name, line=row_lines[0],
                                  reason="format")
            nonlocal mism_total
            snap, bad, mism = _snapshot(name, header, header_line, rows, row_lines, pairs, mu, units, errors)
            bad_total += bad
            mism_total += mism
            return snap

        def emit(snap):
            nonlocal produced
            produced += 1
            t = snap.time
            if t in seen:
                if duplicates == "raise":
                    raise SourceError(f"output time {t!r} appears twice; pass duplicates='keep' or 'first'", file=name,
                                      line=snap.provenance.lines[0], reason="duplicate_frame", time=t)
                if duplicates == "first":
                    repeats.add(t, len(snap))
                    return None
            seen.add(t)
            if len(snap) == 0:
                if empty == "skip":
                    return None
                if empty == "raise":
                    raise SourceError(f"output time {t!r} has no contacts (pass empty='keep' or 'skip')", file=name,
                                      line=snap.provenance.lines[0], reason="empty", time=t)
            return snap

        while True:
            raw = read_line(f, name, lineno)
            if not raw:
                break
            lineno += 1
            s = raw.strip()
            if not s:
                continue
            if s.startswith(b"#"):
                if len(header) == 3 or (header and rows):
                    snap = finish()
                    out = emit(snap) if snap is not None else None
                    if out is not None:
                        yield out
                    header, rows, row_lines = [], [], []
                if not header:
                    header_line = lineno
                header.append(s[1:])
                continue
            if header and len(header) < 3:
                raise SourceError(f"header block has {len(header)} '#' lines; MercuryDPM writes 3", file=name,
                                  line=lineno, reason="format")
            rows.append(s)
            row_lines.append(lineno)
        if header or rows:
            if header and len(header) < 3:
                raise SourceError(f"file ends inside a header block ({len(header)} of 3 '#' lines)", file=name,
                                  line=lineno, reason="truncated")
            snap = finish()
            out = emit(snap) if snap is not None else None
            if out is not None:
                yield out
    if not produced:
        # 0 bytes, only whitespace, an empty .gz: never silence
        if empty == "raise":
            raise SourceError("the file holds no output time (it is empty or only whitespace)", file=name,
                              reason="empty")
        if empty == "keep":
            yield Contacts(fn=np.empty(0), ft=np.empty(0), mu=mu, units=units,
                           provenance=Provenance("mercurydpm", file=name, rows_in=0,
                                                 notes=("empty file: no output time",)))
    repeats.warn()
    if mism_total:
        warnings.warn(f"{name}: {mism_total} particle pair(s) whose two rows disagree in fn or ft; the i < j row "
                      "was kept (errors='warn')", SourceWarning, stacklevel=3)
    if bad_total:
        warnings.warn(f"{name}: skipped {bad_total} malformed row(s) (errors='warn')", SourceWarning, stacklevel=3)


def _snapshot(name, header, header_line, rows, row_lines, pairs, mu, units, errors):
    try:
        h0 = header[0].split()
        time = float(h0[0])
        box = [float(t) for t in header[1].split()]
    except (ValueError, IndexError):
        raise SourceError(f"bad header block {quote(b' | '.join(header), 80)}: expected '# time 0' then '# xmin ... zmax'",
                          file=name, line=header_line, reason="format")
    a, keep_lines, bad = _parse(rows, row_lines, name, errors)
    nonfinite = ~np.isfinite(a[:, 8:10]).all(axis=1)
    n_nonfinite = int(nonfinite.sum())
    if n_nonfinite:
        k = int(np.flatnonzero(nonfinite)[0])
        if errors == "raise":
            raise SourceError(f"non-finite force fn = {float(a[k, 8])!r}, ft = {float(a[k, 9])!r}", file=name,
                              line=int(keep_lines[k]), reason="non_finite")
        a, keep_lines = a[~nonfinite], keep_lines[~nonfinite]
    if a.shape[0]:
        tcol = a[:, 0]
        off = np.flatnonzero(tcol != time)
        if off.size:
            k = int(off[0])
            raise SourceError(f"row time {tcol[k]!r} differs from the header time {time!r}", file=name,
                              line=int(keep_lines[k]), reason="format")
        ij = a[:, 1:3]
        nonint = ~np.isfinite(ij) | (ij != np.rint(ij)) | (np.abs(ij) > 2.0**53)
        if nonint.any():
            k = int(np.flatnonzero(nonint.any(axis=1))[0])
            raise SourceError(f"particle indices must be integers; found {ij[k].tolist()}", file=name,
                              line=int(keep_lines[k]), reason="non_numeric")
    i = a[:, 1].astype(np.int64)
    j = a[:, 2].astype(np.int64)
    wall = j < 0
    notes = []
    rows_in = int(a.shape[0])
    sel = np.arange(a.shape[0])
    if pairs == "once":
        pp = ~wall
        lo, hi = np.minimum(i, j), np.maximum(i, j)
        order = np.lexsort((hi[pp], lo[pp]))
        lo_s, hi_s = lo[pp][order], hi[pp][order]
        ks = lo_s
        newg = np.r_[True, (lo_s[1:] != lo_s[:-1]) | (hi_s[1:] != hi_s[:-1])] if ks.size else np.zeros(0, bool)
        gid = np.cumsum(newg) - 1
        counts = np.bincount(gid) if ks.size else np.zeros(0, np.int64)
        ppidx = np.flatnonzero(pp)[order]
        # keep the i < j row of each pair (or the only row)
        keep_pp = (counts[gid] == 1) | ((counts[gid] >= 2) & (i[ppidx] < j[ppidx]))
        nsingle = int((counts == 1).sum())
        ndouble = int((counts == 2).sum())
        nmore = int((counts > 2).sum())
        # rows of a pair must carry the same forces
        mism = 0
        if ndouble:
            first = np.flatnonzero(newg)
            two = first[counts == 2]
            r1, r2 = ppidx[two], ppidx[two + 1]
            off = ~np.isclose(a[r1, 8], a[r2, 8], rtol=1e-9, atol=0) | ~np.isclose(a[r1, 9], a[r2, 9], rtol=1e-9, atol=0)
            mism = int(off.sum())
            if mism and errors == "raise":
                k = int(np.flatnonzero(off)[0])
                raise SourceError(f"the two rows of contact {int(i[r1[k]])}-{int(j[r1[k]])} disagree: fn {float(a[r1[k], 8])!r} vs "
                                  f"{float(a[r2[k], 8])!r}, ft {float(a[r1[k], 9])!r} vs {float(a[r2[k], 9])!r} (MercuryDPM writes one "
                                  "interaction twice with equal forces); pass errors='warn' to keep the i < j row",
                                  file=name, line=int(keep_lines[max(r1[k], r2[k])]), reason="pair_mismatch",
                                  pair=(int(i[r1[k]]), int(j[r1[k]])))
        sel = np.sort(np.r_[ppidx[keep_pp], np.flatnonzero(wall)])
        notes.append(f"pairs='once': {ndouble} particle-particle contacts written twice kept once (i < j row), "
                     f"{nsingle} written once kept, {int(wall.sum())} wall rows; {rows_in} rows -> {sel.size} contacts")
        if mism:
            notes.append(f"{mism} pair(s) whose two rows disagree in fn or ft (the i < j row kept)")
        if nmore:
            notes.append(f"{nmore} pair(s) with more than two rows")
    else:
        notes.append(f"pairs='both': every row kept ({rows_in}); particle-particle contacts appear twice")
    a = a[sel]
    i, j, wall = i[sel], j[sel], wall[sel]
    j = np.where(wall, -j - 1, j)
    fn, ft = a[:, 8], a[:, 9]
    nneg = int((fn < 0).sum())
    if nneg:
        notes.append(f"{nneg} contact(s) with fn < 0 kept (flagged: Contacts.negative)")
    if np.any(ft < 0):
        k = int(np.flatnonzero(ft < 0)[0])
        raise SourceError(f"tangential force magnitude is negative ({ft[k]!r})", file=name,
                          line=int(keep_lines[sel[k]]), reason="format")
    if mu is not None:
        nover = int(beyond_coulomb(fn, ft, mu).sum())
        if nover:
            notes.append(f"{nover} contact(s) with ft > mu fn kept (Contacts.over_coulomb())")
    last = int(keep_lines[-1]) if keep_lines.size else header_line + 2
    dropped = {k: v for k, v in (("malformed", bad), ("non_finite", n_nonfinite)) if v}
    prov = Provenance("mercurydpm", file=name, lines=(header_line, last), rows_in=rows_in + bad + n_nonfinite,
                      dropped=dropped, notes=tuple(notes),
                      options={"pairs": pairs, "box": box})
    snap = Contacts(fn=fn, ft=ft, i=i, j=j, wall=wall, point=a[:, 3:6], time=time, mu=mu, units=units,
                    extra={"delta": a[:, 6], "delta_t": a[:, 7], "normal": a[:, 10:13], "tangent": a[:, 13:16]},
                    provenance=prov)
    return snap, bad + n_nonfinite, mism if pairs == "once" else 0


def _parse(rows, row_lines, name, errors):
    nums = np.asarray(row_lines, dtype=np.int64)
    if not rows:
        return np.empty((0, NCOLS)), nums, 0
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            a = np.loadtxt(rows, dtype=np.float64, comments=None, ndmin=2)
        if a.shape == (len(rows), NCOLS):
            return a, nums, 0
    except ValueError:
        pass
    good, keep, bad = [], [], 0
    for r, no in zip(rows, row_lines):
        toks = r.split()
        if len(toks) != NCOLS:
            problem, reason = f"{len(toks)} fields where {NCOLS} were expected", "columns"
        else:
            try:
                good.append([float(t) for t in toks])
                keep.append(no)
                continue
            except ValueError:
                problem, reason = "non-numeric field", "non_numeric"
        if errors == "raise":
            raise SourceError(problem, file=name, line=int(no), reason=reason)
        bad += 1
    return np.array(good, dtype=np.float64).reshape(-1, NCOLS), np.asarray(keep, dtype=np.int64), bad
