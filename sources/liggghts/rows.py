"""Numeric rows of dump files: a buffered line reader and a compiled row parser.

:func:`read_rows` parses a block of whitespace-separated numeric rows in one pass over the
file's bytes (no per-line Python objects) with :func:`parse_rows`, a numba kernel. A field
is what ``bytes.split()`` makes of the line (ASCII whitespace separates fields) and its value
is what ``float()`` gives, bit for bit:

* the kernel converts a field ``[+-]digits[.digits][(e|E)[+-]digits]`` (a digit before or
  after the point) whose significand ``w`` (the digits as an integer) is at most ``2**53`` and
  whose decimal exponent ``e`` has ``|e| <= 22`` (or ``22 < e <= 37`` with ``w * 10**(e - 22)``
  still at most ``2**53``): then ``w`` and ``10**|e|`` are exact doubles and one IEEE
  multiplication or division rounds the exact value correctly (Clinger's fast path). That
  covers LIGGGHTS' 6-significant-digit output (magnitudes down to 1e-16) and ``%.15g``
  down to 1e-7.
* every other field (``nan``, ``inf``, ``w`` above ``2**53`` -- 17 significant digits, some
  of 16 --, large exponents, underscores, anything malformed) flags its line, and the flagged
  lines go through Python: ``float()`` per field, or ``numpy.loadtxt`` a block at a time when
  more than 1/8 of a block is flagged (both round with CPython's ``dtoa``), with the
  field-count and non-numeric checks that give a malformed line's error its line number and
  reason.

Only ASCII whitespace separates fields: a byte that is not printable ASCII inside a field
makes the row malformed unless ``float()`` takes the field (``numpy.loadtxt`` would also
split at ``\\x1c``-``\\x1f``, latin-1 ``\\x85`` and ``\\xa0``).
"""
from __future__ import annotations

import io
import os
import warnings

import numba
import numpy as np

from maxforce.errors import SourceError, quote
from maxforce.registry import line_too_long, read_limits

from .._checks import isnum

__all__ = ["parse_rows", "read_rows", "Reader"]

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")

#: 10**k, k = 0..22: all exact doubles
_POW10 = np.array([10.0**k for k in range(23)])
_IPOW10 = np.array([10**k for k in range(16)], dtype=np.int64)
_TWO53 = 2**53

#: status of a line after :func:`parse_rows`
OK, BAD_COUNT, SLOW_FIELD, ODD_BYTES = 0, 1, 2, 3


@_jit
def _blank(c):
    # the ASCII whitespace of bytes.split() except the newline: space \t \v \f \r
    return c == 32 or c == 9 or c == 11 or c == 12 or c == 13


@_jit
def _odd(c):
    # a byte inside a field that is not printable ASCII: numpy.loadtxt reads some as whitespace
    # (\x1c-\x1f, latin-1 \x85 and \xa0) or may stop at them (\x00): such a line never goes to it
    return c < 32 or c >= 127


@_jit
def parse_rows(buf, pos, nmax, out, flag, starts, final):
    """Parse up to ``nmax`` lines of ``buf`` (uint8) from offset ``pos``.

    Row ``k`` goes to ``out[k]`` (``out.shape[1]`` fields expected), its status to
    ``flag[k]`` (:data:`OK`; :data:`BAD_COUNT`: not ``out.shape[1]`` fields;
    :data:`SLOW_FIELD`: the right count, but a field outside the fast path, ``out[k]`` then
    incomplete; :data:`ODD_BYTES`: the same with a byte that is not printable ASCII) and its
    start offset to ``starts[k]``. Lines end at ``\\n``; a last line without one is parsed
    when ``final`` (the end of the file) and left for the next call otherwise. Returns ``(lines parsed, offset after the last one)``; ``starts[lines]`` is
    that offset.
    """
    end = buf.shape[0]
    ncols = out.shape[1]
    k = 0
    while k < nmax and pos < end:
        starts[k] = pos
        col = 0
        slow = False
        odd = False
        while True:
            c = 10
            while pos < end:
                c = int(buf[pos])
                if _blank(c):
                    pos += 1
                else:
                    break
            if pos >= end or c == 10:
                break
            if slow:                       # the line goes to Python anyway: only count its fields
                while pos < end:
                    c = int(buf[pos])
                    if c == 10 or _blank(c):
                        break
                    odd |= _odd(c)
                    pos += 1
                col += 1
                continue
            # one field: sign, digits, point, digits, exponent
            neg = c == 45
            if neg or c == 43:
                pos += 1
            w = 0                          # wraps past 18 digits: then unused
            p0 = pos
            while pos < end and buf[pos] == 48:
                pos += 1                   # leading zeros
            nz = pos - p0
            p0 = pos
            while pos < end:
                d = int(buf[pos]) - 48
                if d < 0 or d > 9:
                    break
                w = w * 10 + d
                pos += 1
            ndig = pos - p0                # significant digits
            e10 = 0
            if pos < end and buf[pos] == 46:
                pos += 1
                p1 = pos
                if ndig == 0:
                    while pos < end and buf[pos] == 48:
                        pos += 1
                    nz += pos - p1
                    p1z = pos
                else:
                    p1z = p1
                while pos < end:
                    d = int(buf[pos]) - 48
                    if d < 0 or d > 9:
                        break
                    w = w * 10 + d
                    pos += 1
                e10 = p1 - pos
                ndig += pos - p1z
            good = 0 < ndig + nz and ndig <= 18
            if good and pos < end and (int(buf[pos]) | 32) == 101:  # e or E
                pos += 1
                eneg = False
                if pos < end and (buf[pos] == 45 or buf[pos] == 43):
                    eneg = buf[pos] == 45
                    pos += 1
                ed = 0
                ex = 0
                while pos < end:
                    d = int(buf[pos]) - 48
                    if d < 0 or d > 9:
                        break
                    ed += 1
                    if ex < 100000:
                        ex = ex * 10 + d
                    pos += 1
                if ed == 0:
                    good = False
                e10 += -ex if eneg else ex
            if pos < end:
                c = int(buf[pos])
                if not (c == 10 or _blank(c)):
                    good = False
                    while pos < end:       # skip the rest of the field
                        c = int(buf[pos])
                        if c == 10 or _blank(c):
                            break
                        odd |= _odd(c)
                        pos += 1
            if good:
                v = 0.0
                if w != 0:
                    if w > _TWO53:
                        good = False
                    elif e10 >= 0:
                        if e10 <= 22:
                            v = w * _POW10[e10]
                        elif e10 <= 37 and w <= _TWO53 // _IPOW10[e10 - 22]:
                            v = (w * _IPOW10[e10 - 22]) * _POW10[22]
                        else:
                            good = False
                    elif e10 >= -22:
                        v = w / _POW10[-e10]
                    else:
                        good = False
                if good and col < ncols:
                    out[k, col] = -v if neg else v
            if not good:
                slow = True
            col += 1
        if pos < end:
            pos += 1                       # the newline
        elif not final:
            pos = starts[k]                # an incomplete line: wait for more bytes
            break
        if col != ncols:
            flag[k] = BAD_COUNT
        elif odd:
            flag[k] = ODD_BYTES
        elif slow:
            flag[k] = SLOW_FIELD
        else:
            flag[k] = OK
        k += 1
    starts[k] = pos
    return k, pos


class Reader:
    """Buffered line reader over a binary file that counts lines (1-based).

    ``readline`` serves the headers; :func:`read_rows` takes blocks of whole lines straight
    from the buffer. An ``OSError``/``EOFError`` of the file (a corrupt ``.gz``) is raised
    when the lines it cut off are asked for, as a plain line-by-line read would.
    """

    PIECE = 1 << 18

    def __init__(self, f, name):
        self.f, self.name, self.lineno = f, name, 0
        self.buf, self.pos, self.eof, self.exc = b"", 0, False, None
        self.max_line = read_limits().max_line

    def _more(self, nbytes):
        """Append about ``nbytes`` (at least one piece; less at the end of the file) to the unread rest."""
        parts = [self.buf[self.pos:]]
        got = 0
        while not self.eof and (got == 0 or got < nbytes):
            try:
                b = self.f.read(self.PIECE)
            except (OSError, EOFError) as e:
                self.exc, self.eof = e, True
                break
            if not b:
                self.eof = True
                break
            parts.append(b)
            got += len(b)
        self.buf, self.pos = b"".join(parts), 0
        self._check_tail()

    def _check_tail(self):
        """A :class:`SourceError` if the unread bytes end in a line longer than ``max_line``
        (a file without line ends is never buffered whole)."""
        n, lim = len(self.buf), self.max_line
        if n <= lim or self.buf.rfind(b"\n", n - lim - 1) >= 0:
            return
        start = self.buf.rfind(b"\n") + 1
        raise line_too_long(self.name, self.lineno + self.buf.count(b"\n", 0, start) + 1, n - start,
                            self.buf[start:start + (1 << 16)])

    def readline(self) -> bytes:
        while True:
            i = self.buf.find(b"\n", self.pos)
            if i >= 0:
                if i - self.pos >= self.max_line:
                    raise line_too_long(self.name, self.lineno + 1, i - self.pos, self.buf[self.pos:self.pos + (1 << 16)])
                ln = self.buf[self.pos:i + 1]
                self.pos = i + 1
                self.lineno += 1
                return ln
            if self.eof:
                if self.exc is not None:
                    raise self.exc
                ln = self.buf[self.pos:]
                self.buf, self.pos = b"", 0
                if ln:
                    self.lineno += 1
                return ln
            self._more(self.PIECE)

    def lines_ahead(self, n):
        """Buffer ``n`` more lines (or the rest of the file); returns ``min(n, lines left)``."""
        have = self.buf.count(b"\n", self.pos)
        while have < n and not self.eof:
            rest = len(self.buf) - self.pos
            per = rest / have if have else 128.0
            self._more(int((n - have) * per * 1.02))
            have += self.buf.count(b"\n", rest)
        if have >= n:
            return n
        if self.exc is not None:
            raise self.exc
        return have + (not self.buf.endswith(b"\n") and len(self.buf) > self.pos)

    def bytes_left(self):
        """Unread bytes of a plain file (0 when unknown: compressed or not a file)."""
        raw = getattr(self.f, "raw", None)
        if not isinstance(raw, io.FileIO):
            return 0
        try:
            return max(os.fstat(raw.fileno()).st_size - self.f.tell(), 0) + len(self.buf) - self.pos
        except (OSError, ValueError):
            return 0

    def error(self, msg, reason, line=None, **values):
        return SourceError(msg, file=self.name, line=self.lineno if line is None else line, reason=reason, **values)


#: a block with more flagged lines than this and than 1/8 of its lines (and none with a wrong
#: field count) goes to numpy.loadtxt at once; the others line by line to float()
_BATCH = 256


def read_rows(r: Reader, n, ncols, errors, out=None):
    """Read up to ``n`` rows of ``ncols`` numbers from ``r``.

    Returns ``(rows (m, ncols), lines read, malformed rows dropped)``; fewer than ``n`` lines
    read means the file ended. A malformed row raises :class:`SourceError` with its line
    number (``errors="raise"``) or is dropped and counted (``"warn"``). A header line
    (``ITEM:``) where a row was expected raises with ``errors="raise"``; with ``"warn"`` the
    rows stop before it (fewer lines read than asked: the snapshot is truncated) and the
    reader is left at that line, so the next snapshot is read from it. ``out``, if given, is a
    ``(>= n, ncols)`` float array to parse into (the result is then a view of it).
    """
    if n <= 0:
        return np.empty((0, ncols)), 0, 0
    if out is None or out.shape[0] < n or out.shape[1] != ncols:
        out = np.empty((n, ncols))
    flag = np.empty(n, dtype=np.int8)
    starts = np.empty(n + 1, dtype=np.int64)
    first = r.lineno + 1
    got = used = 0
    flagged = []                       # (row, line) for the per-line path
    while True:
        final = r.eof and r.exc is None
        m, end = parse_rows(np.frombuffer(r.buf, dtype=np.uint8), r.pos, n - got, out[got:], flag[got:],
                            starts[got:], final)
        stop = False
        if m:
            fl = np.flatnonzero(flag[got:got + m])
            if errors == "warn" and fl.size:
                heads = [k for k in fl[flag[got + fl] == BAD_COUNT].tolist()
                         if r.buf[starts[got + k]:starts[got + k + 1]].lstrip().startswith(b"ITEM:")]
                if heads:      # the next snapshot's header: this one is truncated
                    m, stop = heads[0], True
                    end = int(starts[got + m])
                    fl = fl[fl < m]
            if len(fl) > max(m >> 3, _BATCH) and (flag[fl + got] == SLOW_FIELD).all():
                # many fields off the fast path (%.17g output, say): the whole block at once
                a = _loadtxt(r.buf[r.pos:end], m, ncols)
                if a is not None:
                    out[got:got + m] = a
                    fl = fl[:0]
            for k in (fl + got).tolist():
                flagged.append((k, r.buf[starts[k]:starts[k + 1]]))
            used += end - r.pos
            r.pos = end
            r.lineno += m
            got += m
        if stop or got == n or r.eof:
            break
        r._more(int((n - got) * (used / got if got else 128.0) * 1.02) + 1)
    if got < n and r.exc is not None:
        raise r.exc
    data = out[:got]
    if not flagged:
        return data, got, 0
    keep = np.ones(got, dtype=bool)
    for k, ln in flagged:
        row = _slow_row(ln, ncols, r.name, first + k, errors)
        if row is None:
            keep[k] = False
        else:
            data[k] = row
    if keep.all():
        return data, got, 0
    return data[keep], got, int(got - keep.sum())


def _loadtxt(block: bytes, m, ncols):
    """``numpy.loadtxt`` of ``m`` lines of ``ncols`` numbers, or None if it does not make them.

    For blocks whose lines have ``ncols`` fields by ``bytes.split()`` and only printable ASCII
    in them (no :data:`BAD_COUNT` or :data:`ODD_BYTES` line): loadtxt then splits them the same
    way (a ``\\r`` inside a line makes it fail, and the lines go one by one) and converts each
    field as ``float()`` does, or fails (``1_0``).
    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            a = np.loadtxt(io.BytesIO(block), dtype=np.float64, comments=None, ndmin=2)
    except ValueError:
        return None
    return a if a.shape == (m, ncols) else None


def _slow_row(ln, ncols, name, lineno, errors):
    """One line's values by ``float()``; None for a malformed row (``errors="warn"``)."""
    toks = ln.split()
    if toks and toks[0] == b"ITEM:":
        raise SourceError(f"a header line {quote(ln.strip(), 40)} appears where a data row was expected "
                          "(fewer rows than NUMBER OF ENTRIES said)", file=name, line=lineno, reason="count_mismatch")
    if len(toks) != ncols:
        problem, reason = f"{len(toks)} fields where {ncols} were expected", "columns"
    else:
        try:
            return [float(t) for t in toks]
        except ValueError:
            badtok = next(t for t in toks if not isnum(t))
            problem, reason = f"non-numeric field {quote(badtok.decode('ascii', 'replace'), 30)}", "non_numeric"
    if errors == "raise":
        raise SourceError(problem, file=name, line=lineno, reason=reason)
    return None

