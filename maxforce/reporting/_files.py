"""Where a report writes: only inside its directory, and never through a symbolic link.

:func:`prepare_dir` checks a report path before any work and creates nothing: the path is a
string or path-like without NUL bytes whose every name fits a file system (at most
:data:`NAME_MAX` bytes; the whole under :data:`PATH_MAX`), it is not itself a symbolic link
(unless ``allow_symlink=True``), it is a new path, an empty directory or an earlier report,
and the directory (or the nearest existing one above it) takes a file: a write test with a
fresh random name made with ``O_CREAT | O_EXCL`` (``tempfile.mkstemp``), so a planted link
is never followed.

:class:`ReportDir` creates the directory when the report is written and writes each file
as a temporary file beside it (created exclusively, relative to the directory's descriptor
opened with ``O_NOFOLLOW``) that is then ``os.replace``\\ d onto the name: a symbolic link
planted under that name is replaced, its target never touched. If the report fails, the
files this report wrote and the directories it created are removed again: a failed report
leaves nothing behind.
"""
from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

from ..errors import ArgumentError, MaxforceError, quote

__all__ = ["ReportError", "prepare_dir", "ReportDir", "write", "NAME_MAX", "PATH_MAX"]

#: the longest name (one path component, in bytes) the report takes: POSIX file systems' limit
NAME_MAX = 255
#: the longest path (in bytes)
PATH_MAX = 4096
_DIR_FD = {os.open, os.rename, os.unlink} <= os.supports_dir_fd
_FILE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,200}")


class ReportError(MaxforceError, ValueError):
    """The report cannot be written as asked (``path`` holds something else, is a symbolic
    link, cannot be written, or an input is not something the report knows). ``path`` and
    ``what`` carry the offending values."""

    def __init__(self, message, *, path=None, what=None):
        super().__init__(message)
        self.path = path
        self.what = what


def check_path(path, who: str = "report") -> Path:
    """``path`` as a :class:`~pathlib.Path` if a file system can hold it; else
    :class:`~maxforce.errors.ArgumentError` (a NUL byte, an empty path, a name past
    :data:`NAME_MAX` bytes, a path past :data:`PATH_MAX`)."""
    if isinstance(path, bytes):
        path = os.fsdecode(path)
    if not isinstance(path, (str, os.PathLike)):
        raise ArgumentError(who, "path", path, "a path (str or os.PathLike)",
                            message=f"{who}: the report path must be a str or a path; got {type(path).__name__}")
    s = os.fspath(path)
    if isinstance(s, bytes):
        s = os.fsdecode(s)
    if "\x00" in s:
        raise ArgumentError(who, "path", s, "a path without NUL bytes",
                            message=f"{who}: the report path {quote(s)} holds a NUL byte (\\x00); no file "
                                    "system takes it in a name")
    if not s.strip():
        raise ArgumentError(who, "path", s, "a non-empty path")
    b = os.fsencode(s)
    if len(b) >= PATH_MAX:
        raise ArgumentError(who, "path", s, f"a path shorter than {PATH_MAX} bytes",
                            message=f"{who}: the report path is {len(b)} bytes long; it must be shorter than "
                                    f"{PATH_MAX}: {quote(s)}")
    for part in Path(s).parts:
        n = len(os.fsencode(part))
        if n > NAME_MAX:
            raise ArgumentError(who, "path", s, f"names of at most {NAME_MAX} bytes",
                                message=f"{who}: the name {quote(part)} in the report path is {n} bytes long; "
                                        f"file systems take names of at most {NAME_MAX} bytes")
    return Path(s)


def _probe(d: Path, out: Path):
    try:
        fd, name = tempfile.mkstemp(prefix=".maxforce-write-test-", dir=d)
        os.close(fd)
        os.unlink(name)
    except OSError as e:
        raise ReportError(f"cannot write the report into {str(out)!r}: {e.strerror or e}", path=str(out)) from e


def prepare_dir(path, *, allow_symlink: bool = False) -> Path:
    """Check, before any work and creating nothing, that a report can be written at ``path``
    (see the module docstring); returns the directory the report will write into (the
    link's target when ``path`` is a symbolic link and ``allow_symlink=True``).

    Raises :class:`~maxforce.errors.ArgumentError` for a path no file system takes and
    :class:`ReportError` for a file, a symbolic link (without ``allow_symlink``), a non-empty
    directory that holds no earlier report (no ``results.json``), or one that cannot be
    written.
    """
    out = check_path(path)
    if out.is_symlink():
        target = os.readlink(out)
        if not allow_symlink:
            raise ReportError(f"report path {str(out)!r} is a symbolic link (to {target!r}); the report writes "
                              "only where it is told: give the directory itself, or pass allow_symlink=True to "
                              "write into the link's target", path=str(out), what="symlink")
        out = out.resolve()
    if out.exists() and not out.is_dir():
        raise ReportError(f"report path {str(out)!r} is a file; give a directory to write the "
                          "report into", path=str(out))
    if out.is_dir():
        try:
            entries = [e.name for e in os.scandir(out)]
        except OSError as e:
            raise ReportError(f"cannot read the report directory {str(out)!r}: {e.strerror or e}",
                              path=str(out)) from e
        results = out / "results.json"
        if entries and not (results.is_file() and not results.is_symlink()):
            raise ReportError(f"report directory {str(out)!r} is not empty and holds no earlier "
                              "report (no results.json); choose a new or empty directory",
                              path=str(out))
        _probe(out, out)
        return out
    anc = out.parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise ReportError(f"cannot make the report directory {str(out)!r}: {str(anc)!r} is a file",
                          path=str(out))
    _probe(anc, out)
    return out


class ReportDir:
    """The report directory being written: made (with its missing parents) on entry, every
    file written atomically inside it without following links, and everything it made
    removed again if the block raises."""

    def __init__(self, path, *, allow_symlink: bool = False):
        self.path = prepare_dir(path, allow_symlink=allow_symlink)
        self.created: list[Path] = []
        self.written: list[str] = []
        self.fd = None

    def __enter__(self):
        missing = []
        p = self.path
        while not p.exists() and p != p.parent:
            missing.append(p)
            p = p.parent
        try:
            for d in reversed(missing):
                d.mkdir()
                self.created.append(d)
            if _DIR_FD:
                flags = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_NOFOLLOW", 0)
                self.fd = os.open(self.path, flags)
        except OSError as e:
            self._undo()
            raise ReportError(f"cannot make the report directory {str(self.path)!r}: {e.strerror or e}",
                              path=str(self.path)) from e
        return self

    def __exit__(self, etype, exc, tb):
        if etype is not None:
            self._undo()
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
        return False

    def __truediv__(self, name):
        return self.path / name

    def _undo(self):
        """Remove what this report made (its files in a directory it created, then the
        directories); an earlier report's directory keeps what was there."""
        if not self.created:
            return
        for name in self.written:
            try:
                os.unlink(self.path / name)
            except OSError:
                pass
        for d in reversed(self.created):
            try:
                d.rmdir()
            except OSError:
                break

    def write(self, name: str, data) -> Path:
        """Write ``data`` (``str`` as UTF-8, or ``bytes``) as the file ``name`` of the
        directory: a temporary file made exclusively beside it, then renamed onto it (a link
        there is replaced, its target untouched). ``name`` is a plain file name."""
        if not _FILE.fullmatch(name):
            raise ReportError(f"report file name {quote(name)} is not a plain file name", path=str(self.path),
                              what=name)
        if isinstance(data, str):
            data = data.encode("utf-8")
        tmp = f".{name}.{os.getpid()}.{os.urandom(6).hex()}.tmp"
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_BINARY", 0)
        if _DIR_FD:     # relative to the directory's descriptor: a swapped-in link is not followed
            at, src, dst = {"dir_fd": self.fd}, tmp, name
            moved = {"src_dir_fd": self.fd, "dst_dir_fd": self.fd}
        else:
            at, src, dst, moved = {}, str(self.path / tmp), str(self.path / name), {}
        try:
            fd = os.open(src, flags, 0o666, **at)
            try:
                with os.fdopen(fd, "wb") as f:
                    f.write(data)
                os.replace(src, dst, **moved)
            except BaseException:
                try:
                    os.unlink(src, **at)
                except OSError:
                    pass
                raise
        except OSError as e:
            raise ReportError(f"cannot write {name} in the report directory {str(self.path)!r}: "
                              f"{e.strerror or e}", path=str(self.path), what=name) from e
        if name not in self.written:
            self.written.append(name)
        return self.path / name


def write(out, name: str, data) -> Path:
    """``out.write(name, data)`` for a :class:`ReportDir`; for a plain directory path the same
    safe write through a :class:`ReportDir` of it (which must exist)."""
    if isinstance(out, ReportDir):
        return out.write(name, data)
    d = ReportDir.__new__(ReportDir)
    d.path, d.created, d.written, d.fd = Path(out), [], [], None
    with d.__enter__():
        return d.write(name, data)
