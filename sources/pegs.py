"""PeGS output (the ``pegs`` source): photoelastic contact forces per particle side.

PeGS2 ``Adjacency_list.txt`` / ``*_Adjacency.txt`` (``frame, id1, id2, f_tangential,
f_normal``; ``id2 = -1`` is a wall) and PeGS1-style post-processed outputs: the dense
``*_NormWeightedAdjacencyMatrix.dlm`` + ``*_TanWeightedAdjacencyMatrix.dlm`` pair and the
sparse ``*_bonds.txt`` (``i, j, 0, f_tangential, f_normal``). PeGS fits each particle's
image on its own, so a contact has two independent estimates, one per side.
``symmetrize="average"`` (default) gives one row per contact with ``fn`` the mean of the
sides and ``ft`` the mean of their magnitudes (the per-side values are kept in
``extra["fn_sides"]`` / ``extra["ft_sides"]``, NaN where a side is missing);
``symmetrize="both"`` keeps every row. The provenance says which was done and how many
contacts had one or two sides.

Adjacency lists and bonds files are read through the ``table`` source
(:mod:`.tables`); the matrices through the streamed text reader (:mod:`._text`).
Signed tangential values are kept in ``extra["ft_signed"]`` (``ft`` itself is the magnitude).
Negative normal forces (bad photoelastic fits) are kept and flagged (``Contacts.negative``).
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from maxforce.contacts import Contacts, Provenance
from maxforce.errors import SourceError, SourceWarning
from maxforce.registry import expand_spec

from ._checks import choice, friction
from ._text import _guess_sep, _Lines, _parse_chunk, _split
from .tables import _counts, _drop_self_contacts, symmetrize_sides, table

__all__ = ["pegs", "PegsSource"]


class PegsSource:
    """The ``pegs`` source (PeGS2 adjacency lists, PeGS1 matrices and bonds files)."""

    description = "PeGS2 Adjacency_list.txt and PeGS1 contact matrices / bonds files (photoelastic experiments)"

    name = "pegs"

    def sniff(self, path, head):
        """PeGS files by name: ``*Adjacency*`` lists, ``*_bonds.txt`` and the normal-force
        matrix ``*NormWeightedAdjacencyMatrix.dlm`` (its ``Tan`` partner is found from it, so
        it is not a file of its own)."""
        n = path.name.lower()
        n = n[:-3] if n.endswith(".gz") else n
        if n.endswith(".dlm"):
            return "normweightedadjacencymatrix" in n
        return "adjacency" in n or n.endswith("_bonds.txt")

    def iter_load(self, spec, *, format="auto", symmetrize="average", mu=None, units=None, errors="raise",
                  duplicates="raise", empty="keep", tangential=None):
        """Stream PeGS snapshots.

        Parameters
        ----------
        spec : path, glob, directory or list
            ``Adjacency_list.txt`` / ``*_Adjacency.txt`` (frames inside), or
            ``*_NormWeightedAdjacencyMatrix.dlm`` (its ``Tan`` partner is found by name, or give
            ``tangential=``), or ``*_bonds.txt``; one snapshot per frame or per file.
        format : {"auto", "adjacency", "matrix", "bonds"}
            Auto-detected from the file name (``.dlm`` matrices, ``bonds``, else adjacency list).
        symmetrize : {"average", "both"}
            See the module docstring. Bonds files hold one side only (nothing to average).
        mu : float, optional
        units : dict, optional
            Default ``{"force": "N"}`` (PeGS' nominal calibration).
        errors, duplicates, empty :
            As for ``table``.
        """
        choice("symmetrize", symmetrize, ("average", "both"))
        choice("format", format, ("auto", "adjacency", "matrix", "bonds"))
        choice("errors", errors, ("raise", "warn"))
        mu = friction(mu)
        units = {"force": "N"} if units is None else units
        for path in expand_spec(spec):
            fmt = format if format != "auto" else _detect(path)
            if fmt == "adjacency":
                yield from table.iter_load(path, names=["frame", "id1", "id2", "f_tangential", "f_normal"], header=False,
                                           sep=",", fn="f_normal", ft="f_tangential", i="id1", j="id2", frame="frame",
                                           wall_id=-1, mu=mu, units=units, errors=errors, duplicates=duplicates,
                                           empty=empty, _symmetrize=symmetrize, _source="pegs",
                                           _fixed_options={"format": "adjacency", "symmetrize": symmetrize})
            elif fmt == "bonds":
                for snap in table.iter_load(path, names=["i", "j", "zero", "f_tangential", "f_normal"], header=False,
                                            sep=None, fn="f_normal", ft="f_tangential", i="i", j="j", mu=mu,
                                            units=units, errors=errors, empty=empty, _source="pegs", _unique_pairs=True,
                                            _fixed_options={"format": "bonds", "symmetrize": "n/a (one side per contact)"}):
                    yield _with_note(snap, "bonds file: one row per contact (lower-triangle entry, i > j), "
                                           "from one side's fit only; nothing to symmetrize")
            else:   # "matrix": format was checked above and _detect returns only the three
                yield self._matrix(path, tangential, symmetrize, mu, units, errors)

    def _matrix(self, path, tangential, symmetrize, mu, units, errors):
        path = Path(path)
        if tangential is None:
            if "Norm" not in path.name:
                raise SourceError("cannot find the tangential matrix: the file name has no 'Norm' to replace "
                                  "by 'Tan'; pass tangential=", file=str(path), reason="not_found")
            tpath = path.with_name(path.name.replace("Norm", "Tan"))
        else:
            tpath = Path(tangential)
        N = _dense(path, errors)
        T = _dense(tpath, errors)
        if N.shape != T.shape:
            raise SourceError(f"normal matrix is {N.shape[0]}x{N.shape[1]} but tangential {tpath.name} is "
                              f"{T.shape[0]}x{T.shape[1]}", file=str(path), reason="columns")
        nz = (N != 0) | (T != 0)
        r, c = np.nonzero(nz)
        notes, dropped = [], {}
        bad = ~(np.isfinite(N[r, c]) & np.isfinite(T[r, c]))
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            if errors == "raise":
                raise SourceError(f"non-finite force at matrix entry ({r[k]}, {c[k]}): normal {float(N[r[k], c[k]])!r}, "
                                  f"tangential {float(T[r[k], c[k]])!r}; pass errors='warn' to leave such entries out (counted)",
                                  file=str(path), line=int(r[k]) + 1, reason="non_finite")
            dropped["non_finite"] = int(bad.sum())
            notes.append(f"{int(bad.sum())} non-finite matrix entrie(s) left out")
        rows_in = int(r.size)
        r, c = r[~bad], c[~bad]
        kw = dict(fn=N[r, c], ft=np.abs(T[r, c]), i=r.astype(np.int64), j=c.astype(np.int64),
                  wall=np.zeros(r.size, bool), extra={"ft_signed": T[r, c]} if np.any(T[r, c] < 0) else {})
        kw, _ = _drop_self_contacts(kw, r + 1, str(path), errors, dropped, notes)
        kw, snotes, sdrop = symmetrize_sides(kw, mode=symmetrize, name=str(path), errors=errors)
        notes = snotes + notes
        for k2, v in sdrop.items():
            dropped[k2] = dropped.get(k2, 0) + v
        nneg = int((kw["fn"] < 0).sum())
        if nneg:
            notes.append(f"{nneg} contact(s) with fn < 0 kept (flagged: Contacts.negative)")
        if dropped:
            warnings.warn(f"{path}: skipped {_counts(dropped)} (errors='warn')", SourceWarning, stacklevel=4)
        prov = Provenance("pegs", file=str(path), lines=(1, N.shape[0]), rows_in=rows_in, dropped=dropped,
                          notes=tuple(notes + [f"tangential matrix: {tpath}", "ids are 0-based matrix indices"]),
                          options={"format": "matrix", "symmetrize": symmetrize})
        return Contacts(**kw, mu=mu, units=units, provenance=prov)


def _dense(path, errors):
    rows = []
    for data, lines in _dense_rows(path):
        rows.append(data)
    if not rows:
        raise SourceError("empty matrix file", file=str(path), reason="empty")
    M = np.concatenate(rows)
    if M.shape[0] != M.shape[1]:
        raise SourceError(f"contact matrix must be square; it is {M.shape[0]}x{M.shape[1]}", file=str(path),
                          reason="columns", rows=M.shape[0], cols=M.shape[1])
    return M


def _dense_rows(path):
    L = _Lines(path, None)
    try:
        ncols = None
        for lines, nums in L.chunks(4096):
            sep = _guess_sep(lines[0])
            if ncols is None:
                ncols = len(_split(lines[0], sep))
            a, kept, bad = _parse_chunk(lines, nums, sep, list(range(ncols)), ncols, L.name, "raise")
            yield a, kept
    finally:
        L.close()


def _with_note(snap, note):
    from dataclasses import replace

    return replace(snap, provenance=snap.provenance.with_note(note))


def _detect(path: Path) -> str:
    n = path.name.lower()
    if n.endswith(".dlm") and "adjacencymatrix" in n:
        return "matrix"
    if "bonds" in n:
        return "bonds"
    return "adjacency"


pegs = PegsSource()
