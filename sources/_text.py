"""Delimited text tables, streamed: the reader under the ``table`` and ``pegs`` sources.

:func:`read_table` yields ``(data, line_numbers)`` chunks of the mapped columns of a CSV, TSV
or whitespace table (separator guessed from the first data line, comment and blank lines
skipped, an optional header detected or given), so a file of any length is read in bounded
memory; every line it refuses is reported with its number (``errors="raise"``) or counted
(``errors="warn"``).
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from maxforce.errors import SourceError, quote
from maxforce.registry import open_binary, read_line

from ._checks import count, isnum

__all__ = ["read_table", "CHUNK_LINES"]

CHUNK_LINES = 65536


# ---------------------------------------------------------------------- low-level table reading
class _Lines:
    """Decoded, numbered, non-comment, non-blank lines of a file, in chunks."""

    def __init__(self, path, comment):
        self.path = Path(path)
        self.name = str(path)
        self.comment = comment
        self.f = open_binary(self.path)
        self.lineno = 0

    def chunks(self, n=CHUNK_LINES):
        f = self.f
        while True:
            lines, nums = [], []
            for _ in range(n):
                raw = read_line(f, self.name, self.lineno)
                if not raw:
                    break
                self.lineno += 1
                try:
                    s = raw.decode("utf-8-sig" if self.lineno == 1 else "utf-8")  # Excel's BOM
                except UnicodeDecodeError as e:
                    raise SourceError(f"not UTF-8 text ({e.reason} at byte {e.start})", file=self.name,
                                      line=self.lineno, reason="format") from e
                st = s.strip()
                if not st or (self.comment and st.startswith(self.comment)):
                    continue
                if self.comment and self.comment in st:
                    st = st.split(self.comment, 1)[0].strip()
                    if not st:
                        continue
                lines.append(st)
                nums.append(self.lineno)
            if not lines:
                if not raw:
                    return
                continue
            yield lines, np.asarray(nums, dtype=np.int64)
            if not raw:
                return

    def close(self):
        self.f.close()


def _split(line, sep):
    return line.split() if sep is None else [t.strip() for t in line.split(sep)]


def _guess_sep(line):
    if "," in line:
        return ","
    if "\t" in line:
        return "\t"
    if ";" in line:
        return ";"
    return None


def _parse_chunk(lines, nums, sep, usecols, ncols_file, name, errors):
    """Float array (m, len(usecols)) of the chunk, plus kept and malformed line numbers."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            a = np.loadtxt(lines, dtype=np.float64, delimiter=sep, comments=None, usecols=usecols, ndmin=2)
        if a.shape[0] == len(lines):
            # loadtxt ignores surplus columns outside usecols; check the field count per line cheaply
            if ncols_file is None or _fields_ok(lines, sep, ncols_file):
                return a, nums, nums[:0]
    except ValueError:
        pass
    rows, keep, bad = [], [], []
    for ln, no in zip(lines, nums):
        toks = _split(ln, sep)
        if ncols_file is not None and len(toks) != ncols_file:
            problem, reason = f"{len(toks)} fields where {ncols_file} were expected", "columns"
        elif max(usecols) >= len(toks):
            problem, reason = f"{len(toks)} fields; column {max(usecols)} (0-based) is needed", "columns"
        else:
            try:
                rows.append([float(toks[c]) for c in usecols])
                keep.append(no)
                continue
            except ValueError:
                badtok = next(toks[c] for c in usecols if not isnum(toks[c]))
                problem, reason = f"non-numeric field {quote(badtok, 30)}", "non_numeric"
        if errors == "raise":
            raise SourceError(problem, file=name, line=int(no), reason=reason)
        bad.append(no)
    return (np.array(rows, dtype=np.float64).reshape(-1, len(usecols)), np.asarray(keep, dtype=np.int64),
            np.asarray(bad, dtype=np.int64))


def _fields_ok(lines, sep, n):
    if sep is None:
        return all(len(ln.split()) == n for ln in lines)
    cnt = n - 1
    return all(ln.count(sep) == cnt for ln in lines)


def read_table(path, columns: dict, *, sep="auto", comment="#", header=None, names=None, errors="raise",
               chunk_lines=CHUNK_LINES):
    """Stream ``(data, line_numbers)`` chunks of the mapped columns of a delimited text table.

    ``columns`` maps our names to a column name (header or ``names``) or a 0-based index.
    ``data`` is a dict of float arrays by our names. Yields ``("meta", info)`` first, where
    ``info`` has the resolved column indices; the line numbers of malformed rows skipped
    (``errors="warn"``) accumulate in ``info["bad_lines"]`` (a list of arrays), their count in
    ``info["bad"]``.
    """
    chunk_lines = count("chunk_lines", chunk_lines)
    L = _Lines(path, comment)
    info = {"bad": 0, "bad_lines": [], "header_line": None, "sep": None, "columns": None}
    try:
        it = L.chunks(chunk_lines)
        first = next(it, None)
        if first is None:
            yield "meta", info
            return
        lines, nums = first
        if sep == "auto":
            sep = _guess_sep(lines[0])
        info["sep"] = sep
        toks = _split(lines[0], sep)
        numeric = all(isnum(t) for t in toks)
        is_header = header if header is not None else not numeric
        if is_header and numeric and names is None:
            raise SourceError(f"header=True but the first line {quote(lines[0])} is all numbers (a data row); "
                              "pass header=False (or leave header unset to detect it)", file=L.name,
                              line=int(nums[0]), reason="header")
        colnames = None
        if is_header:
            colnames = toks
            info["header_line"] = int(nums[0])
            lines, nums = lines[1:], nums[1:]
        if names is not None:
            if colnames is not None and len(names) != len(colnames):
                raise SourceError(f"names= gives {len(names)} columns but the header has {len(colnames)}",
                                  file=L.name, line=info["header_line"], reason="columns")
            colnames = list(names)
        ncols_file = len(colnames) if colnames is not None else (len(toks) if not is_header else None)
        idx = {}
        for ours, theirs in columns.items():
            if theirs is None:
                continue
            if isinstance(theirs, (int, np.integer)) and not isinstance(theirs, bool):
                k = int(theirs)
                if ncols_file is not None and not -ncols_file <= k < ncols_file:
                    raise SourceError(f"column index {k} for {ours}= is out of range: the table has {ncols_file} columns",
                                      file=L.name, reason="unknown_column", column=k)
                idx[ours] = k % ncols_file if ncols_file else k
            else:
                if colnames is None:
                    raise SourceError(f"{ours}={quote(theirs)} names a column but the table has no header; "
                                      "use a 0-based index or pass names=", file=L.name, reason="unknown_column")
                if theirs not in colnames:
                    raise SourceError(f"no column {quote(theirs)} (for {ours}=); the columns are {quote(colnames, 1000)}",
                                      file=L.name, line=info["header_line"], reason="unknown_column", column=theirs)
                idx[ours] = colnames.index(theirs)
        info["columns"] = idx
        yield "meta", info
        order = list(idx)
        usecols = [idx[k] for k in order]
        chunk = (lines, nums)
        while chunk is not None:
            lines, nums = chunk
            if lines:
                a, kept, bad = _parse_chunk(lines, nums, sep, usecols, ncols_file, L.name, errors)
                if bad.size:
                    info["bad"] += int(bad.size)
                    info["bad_lines"].append(bad)
                yield {k: a[:, c] for c, k in enumerate(order)}, kept
            chunk = next(it, None)
    finally:
        L.close()


