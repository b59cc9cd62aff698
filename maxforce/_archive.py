"""The members of an ``.npz`` archive, checked against the archive before any is read.

``numpy.load`` allocates each member from the shape its ``.npy`` header declares, before it
reads a byte of data: a header that declares ``(10**12,)`` float64 asks for 7 TiB. A deflated
member can also decompress far beyond its stored size (a zip bomb). :func:`npz_members`
reads only the zip directory and each member's ``.npy`` header, and refuses the archive
(:class:`ArchiveError`) unless every member

* is stored or deflated (not another method, not encrypted),
* declares a data size (its ``.npy`` header's shape times the dtype's item size) that, with the
  header, is exactly the member's uncompressed size in the zip directory,
* and that uncompressed size is within the archive's own size (stored) or within
  :attr:`maxforce.registry.ReadLimits.max_ratio` times it (deflated, past 1 MiB), and all of
  them within :attr:`~maxforce.registry.ReadLimits.max_bytes`;
* holds no Python objects (``allow_pickle=False`` would refuse them later; here they are
  refused before anything is read).

Then ``numpy.load`` can read the members it is asked for in memory their sizes bound.
"""
from __future__ import annotations

import math
import os
import zipfile
import zlib

import numpy as np
from numpy.lib import format as _npy

from .errors import MaxforceError

__all__ = ["ArchiveError", "npz_members"]

_RATIO_FROM = 1 << 20
# what zipfile and the .npy header parser raise on a damaged archive
_DAMAGE = (OSError, ValueError, EOFError, zipfile.BadZipFile, RuntimeError, NotImplementedError, zlib.error,
           SyntaxError, TypeError, KeyError, OverflowError, RecursionError, MemoryError)


class ArchiveError(MaxforceError, ValueError):
    """An ``.npz`` archive that is damaged, or whose members declare more than it can hold.

    Internal: each reader turns it into its own error (``SourceError`` for ``Contacts.read``, ``CheckpointError`` for checkpoints), with
    the file's name. ``reason`` is ``"damaged"`` or ``"too_large"``; ``member`` the entry.
    """

    def __init__(self, message, *, reason="damaged", member=None, **values):
        super().__init__(message)
        self.reason, self.member, self.values = reason, member, values


def npz_members(path) -> dict:
    """``{name: (shape, dtype)}`` of the ``.npy`` members of the archive at ``path`` (names
    without ``.npy``), each checked as the module docstring says; :class:`ArchiveError`
    otherwise. Nothing but the zip directory and the ``.npy`` headers is read."""
    from ._limits import read_limits

    lim = read_limits()
    size = os.path.getsize(path)
    out, total = {}, 0
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            for zi in infos:
                name = zi.filename
                if not name.endswith(".npy"):
                    raise ArchiveError(f"member {name[:60]!r} is not a .npy array", member=name)
                if zi.flag_bits & 0x1:
                    raise ArchiveError(f"member {name[:60]!r} is encrypted", member=name)
                if zi.compress_type == zipfile.ZIP_STORED:
                    if zi.file_size != zi.compress_size or zi.file_size > size:
                        raise ArchiveError(f"member {name[:60]!r} declares {zi.file_size} bytes, stored in "
                                           f"{zi.compress_size}, in a file of {size}", member=name)
                elif zi.compress_type == zipfile.ZIP_DEFLATED:
                    if zi.compress_size > size:
                        raise ArchiveError(f"member {name[:60]!r} declares {zi.compress_size} compressed bytes in "
                                           f"a file of {size}", member=name)
                    if zi.file_size > _RATIO_FROM and zi.file_size > lim.max_ratio * max(zi.compress_size, 1):
                        raise ArchiveError(
                            f"member {name[:60]!r} declares {zi.file_size} bytes from {zi.compress_size} compressed "
                            f"(more than max_ratio = {lim.max_ratio:g} times): a zip bomb or a damaged file; if it "
                            f"is neither, raise the limit (environment variable MAXFORCE_MAX_RATIO)",
                            reason="too_large", member=name, option="max_ratio")
                else:
                    raise ArchiveError(f"member {name[:60]!r} uses compression method {zi.compress_type} "
                                       "(numpy writes stored or deflated members)", member=name)
                total += zi.file_size
                if total > lim.max_bytes:
                    raise ArchiveError(f"the members declare more than max_bytes = {lim.max_bytes} bytes; if the "
                                       "archive is right, raise the limit (environment variable MAXFORCE_MAX_BYTES)",
                                       reason="too_large", member=name, option="max_bytes")
                with zf.open(zi) as fp:
                    version = _npy.read_magic(fp)
                    if version == (1, 0):
                        shape, _fortran, dtype = _npy.read_array_header_1_0(fp)
                    elif version in ((2, 0), (3, 0)):
                        shape, _fortran, dtype = _npy.read_array_header_2_0(fp)
                    else:
                        raise ArchiveError(f"member {name[:60]!r}: .npy format version {version}", member=name)
                    header = fp.tell()
                if dtype.hasobject:
                    raise ArchiveError(f"member {name[:60]!r} holds Python objects (refused: no pickles)", member=name)
                if not all(isinstance(d, int) and d >= 0 for d in shape):
                    raise ArchiveError(f"member {name[:60]!r} declares the shape {shape!r}", member=name)
                need = header + math.prod(shape) * dtype.itemsize
                if need != zi.file_size:
                    raise ArchiveError(f"member {name[:60]!r} declares shape {shape} of {dtype} ({need - header} "
                                       f"bytes) but holds {zi.file_size - header}", member=name, shape=shape)
                out[name[:-4]] = (tuple(shape), np.dtype(dtype))
    except ArchiveError:
        raise
    except _DAMAGE as e:
        raise ArchiveError(f"{type(e).__name__}: {str(e)[:200]}") from e
    return out
