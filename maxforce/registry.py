"""Pluggable force sources: the protocol, entry-point discovery, ``load`` and ``iter_load``.

A *source* is any object (a module, a class instance, ...) with

* ``description`` - a one-line ``str`` shown by ``maxforce sources``, and
* ``iter_load(spec, **options)`` - a generator of :class:`~maxforce.contacts.Contacts`,
  one per snapshot, in file order, reading lazily (a snapshot is parsed when asked for),

and optionally

* ``sniff(path, head)`` - whether this source reads the file ``path`` (a ``pathlib.Path``)
  whose first bytes (decompressed, up to :data:`SNIFF_BYTES`) are ``head``: false when not;
  true, or a ``dict`` of the options the file implies (e.g. the LIGGGHTS deck found beside
  a dump), when it does. ``maxforce fit`` tells the source of a file by asking every
  registered source (:func:`sniff`); a source without ``sniff`` is used only when named.

Sources are registered under the entry-point group ``maxforce.sources``. A package adds
one by declaring, in its ``pyproject.toml``::

    [project.entry-points."maxforce.sources"]
    mysource = "mypackage.mymodule"          # a module with description + iter_load
    other = "mypackage.mymodule:OtherSource"  # or a class (instantiated without arguments)

The core never imports a source by name: it finds them all here. ``register`` adds one at
run time (in-process, e.g. in a notebook) without packaging.

A *driver* is a source that runs a :class:`maxforce.Scene` rather than reading files: on
top of ``description`` and ``iter_load(scene, **options)`` it has

* ``simulate(scene, *, progress=False, checkpoint=None)`` returning a
  :class:`maxforce.ensemble.Run`, and
* ``write_deck(scene, directory, **options)`` writing an equivalent input deck for an
  external engine (returns the script path; may raise ``MaxforceError`` if it has none).

Drivers register in the same ``maxforce.sources`` group; the ``Driver`` protocol tells them
apart (``get_driver`` and ``drivers``). One group keeps one namespace of names, so
``maxforce.load("driver", scene)`` and ``maxforce.simulate(scene, source="driver")`` reach
the same object.

The helpers ``expand_spec`` and ``open_binary`` are for source authors: they turn the
``spec`` a user passes (a path, a glob pattern, a directory, or a list of those) into
naturally sorted paths, and open plain or ``.gz`` files.

The registry imports no source and ``Contacts`` only for type checks: sources import the
core, never the other way round.
"""
from __future__ import annotations

import difflib
import glob
import inspect
import gzip
import io
import importlib.metadata as _md
import re
import zlib
import warnings
from pathlib import Path
from typing import Any, Iterator, Protocol, runtime_checkable

from .contacts import Contacts
from ._limits import _RATIO_FROM, LIMIT_ENV, ReadLimits, _how_to_raise, _mib, limits, read_limits
from .errors import ArgumentError, MaxforceError, NotADriverError, SourceError, UnknownSourceError

__all__ = [
    "GROUP",
    "Source",
    "Driver",
    "available",
    "drivers",
    "get",
    "get_driver",
    "register",
    "load",
    "iter_load",
    "format_available",
    "sniff",
    "sniff_options",
    "SNIFF_BYTES",
    "expand_spec",
    "open_binary",
    "read_line",
    "ReadLimits",
    "LIMIT_ENV",
    "read_limits",
    "limits",
    "line_too_long",
]

GROUP = "maxforce.sources"

_runtime: dict[str, Any] = {}
_cache: dict[str, Any] = {}
# old names kept working (with a DeprecationWarning): old -> current
_ALIASES = {"pymunk": "driver"}


@runtime_checkable
class Source(Protocol):
    """What a force source provides (see the module docstring)."""

    description: str

    def iter_load(self, spec, **options) -> Iterator[Contacts]:  # pragma: no cover - protocol
        ...

    # optional: ``sniff(self, path, head) -> bool | dict`` (see the module docstring); not
    # declared here, so that a source without it still satisfies the protocol


@runtime_checkable
class Driver(Protocol):
    """What a scene driver provides on top of ``Source`` (see the module docstring)."""

    description: str

    def iter_load(self, spec, **options) -> Iterator[Contacts]:  # pragma: no cover - protocol
        ...

    def simulate(self, scene, *, progress: bool = False, checkpoint=None):  # pragma: no cover - protocol
        ...

    def write_deck(self, scene, directory, **options):  # pragma: no cover - protocol
        ...


def _entry_points() -> dict[str, _md.EntryPoint]:
    eps = {}
    for ep in _md.entry_points(group=GROUP):
        eps.setdefault(ep.name, ep)  # first distribution on sys.path wins, like importlib
    return eps


def _names() -> list[str]:
    return sorted(set(_entry_points()) | set(_runtime))


def _resolve(obj, name: str):
    if isinstance(obj, type):
        obj = obj()
    if not callable(getattr(obj, "iter_load", None)):
        raise ArgumentError("register", "obj", obj, "a source with description and iter_load(spec, **options)",
                            message=f"source {name!r} ({obj!r}) has no iter_load(spec, **options); "
                                    "a source needs description and iter_load")
    return obj


def register(name: str, source, *, replace: bool = False) -> None:
    """Register ``source`` (an object with ``description`` and ``iter_load``) under ``name`` for this process.

    Raises ``MaxforceError`` if ``name`` is taken (entry point or earlier ``register``)
    unless ``replace=True``.
    """
    if not replace and name in _names():
        raise ArgumentError("register", "name", name, "a name not yet registered (or replace=True)",
                            message=f"a source named {name!r} is already registered; pass replace=True to override it")
    _runtime[name] = _resolve(source, name)
    _cache.pop(name, None)


def get(name: str):
    """The source registered as ``name`` (importing its module on first use)."""
    if name in _ALIASES and name not in _runtime and name not in _entry_points():
        new = _ALIASES[name]
        warnings.warn(f"the force source {name!r} is now called {new!r}; use {new!r}",
                      DeprecationWarning, stacklevel=3)
        name = new
    if name in _runtime:
        return _runtime[name]
    if name in _cache:
        return _cache[name]
    eps = _entry_points()
    if name not in eps:
        names = _names()
        close = [n for n in names if n.lower() == str(name).lower()]
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise UnknownSourceError(
            f"no force source named {name!r}; available: {', '.join(names) or '(none)'}.{hint} "
            f"A package adds one with an entry point in the {GROUP!r} group.",
            name=name, available=names)
    try:
        obj = _resolve(eps[name].load(), name)
    except MaxforceError:
        raise
    except Exception as e:
        raise SourceError(f"force source {name!r} ({eps[name].value}) failed to import: "
                            f"{type(e).__name__}: {e}", reason='import', source=name) from e
    _cache[name] = obj
    return obj


def get_driver(name: str):
    """The driver registered as ``name``: a source with ``simulate`` and ``write_deck``.

    Raises ``UnknownSourceError`` when nothing is registered as ``name`` and
    ``NotADriverError`` when ``name`` is a file reader (it cannot run a scene).
    """
    src = get(name)
    missing = [m for m in ("simulate", "write_deck") if not callable(getattr(src, m, None))]
    if missing:
        raise NotADriverError(
            f"force source {name!r} is not a scene driver: it lacks {', '.join(missing)}(scene, ...); "
            f"drivers: {', '.join(drivers()) or '(none)'}", name=name, missing=missing)
    return src


def drivers() -> dict[str, str]:
    """``name -> description`` of the registered sources that are drivers (``Driver`` protocol)."""
    out = {}
    for name in _names():
        try:
            src = get(name)
        except MaxforceError:
            continue
        if all(callable(getattr(src, m, None)) for m in ("simulate", "write_deck")):
            desc = str(getattr(src, "description", "")).strip().splitlines()
            out[name] = desc[0] if desc else "(no description)"
    return out


def available() -> dict[str, str]:
    """``name -> one-line description`` of every registered source (sorted by name).

    A source whose module fails to import is listed with the error instead of hiding it.
    """
    out = {}
    for name in _names():
        try:
            src = get(name)
            desc = str(getattr(src, "description", "")).strip().splitlines()
            out[name] = desc[0] if desc else "(no description)"
        except MaxforceError as e:
            out[name] = f"(unavailable: {e})"
    return out


def format_available() -> str:
    """The text ``maxforce sources`` prints: one source per line, name and description."""
    av = available()
    if not av:
        return f"no force sources registered (entry-point group {GROUP!r})\n"
    w = max(len(n) for n in av)
    return "".join(f"{n:<{w}}  {d}\n" for n, d in av.items())


#: how many (decompressed) bytes of a file ``sniff`` sees
SNIFF_BYTES = 4096


def _head(path) -> bytes:
    try:
        with open_binary(path) as f:
            return f.read(SNIFF_BYTES)
    except (SourceError, *DAMAGED_GZIP):
        return b""


def _sniff_one(name, src, path, head):
    f = getattr(src, "sniff", None)
    if not callable(f):
        return None
    try:
        return f(path, head)
    except Exception as e:   # a third-party sniff that fails is not a match, but is said
        warnings.warn(f"force source {name!r}: sniff({str(path)!r}) failed "
                      f"({type(e).__name__}: {e}); not used to tell the file's source",
                      RuntimeWarning, stacklevel=3)
        return None


def sniff(path, *, names=None) -> dict:
    """``name -> options`` of the registered sources (or of ``names``) whose ``sniff``
    recognises the file ``path`` (options ``{}`` when the source implies none). Sources
    without ``sniff``, or whose module fails to import, are not asked."""
    path = Path(path)
    head = _head(path)
    out = {}
    for name in (names if names is not None else _names()):
        try:
            src = get(name)
        except MaxforceError:
            continue
        hit = _sniff_one(name, src, path, head)
        if hit:
            out[name] = dict(hit) if isinstance(hit, dict) else {}
    return out


def sniff_options(name: str, path) -> dict:
    """The options the source ``name`` reads from the file ``path`` itself (its ``sniff``'s
    dict, e.g. the LIGGGHTS deck beside a dump); ``{}`` when it says none or has no sniff."""
    path = Path(path)
    hit = _sniff_one(name, get(name), path, _head(path))
    return dict(hit) if isinstance(hit, dict) else {}


def iter_load(source, spec, **options) -> Iterator[Contacts]:
    """Stream the snapshots of ``spec`` through ``source``, one ``Contacts`` at a time.

    Parameters
    ----------
    source : str or Source
        A registered name (see ``available()``) or a source object.
    spec :
        What to read; for file sources a path, a glob pattern, a directory or a list of them.
    **options :
        Passed to the source (see each source's documentation, ``docs/sources.md``).

    Yields
    ------
    Contacts
        In file order; only one snapshot need be in memory at a time.
    """
    src = get(source) if isinstance(source, str) else _resolve(source, repr(source))
    name = source if isinstance(source, str) else type(source).__name__
    _check_options(src, name, options)
    for snap in src.iter_load(spec, **options):
        if not isinstance(snap, Contacts):
            raise SourceError(f"source {name!r} yielded {type(snap).__name__}, not Contacts", reason='not_contacts', source=name, yielded=type(snap).__name__)
        yield snap


def _check_options(src, name, options):
    """Options the source's ``iter_load`` does not take are named before any file is opened
    (instead of Python's ``TypeError`` about a keyword argument)."""
    try:
        sig = inspect.signature(src.iter_load)
    except (TypeError, ValueError):   # a builtin or C callable: nothing to check against
        return
    params = list(sig.parameters.values())
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return
    named = [p for p in params if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)]
    if named and named[0].kind is named[0].POSITIONAL_OR_KEYWORD:
        named = named[1:]                                  # the spec
    known = [p.name for p in named if not p.name.startswith("_")]
    unknown = sorted(k for k in options if k not in known)
    if unknown:
        close = {k: difflib.get_close_matches(k, known, n=1) for k in unknown}
        hints = "; ".join(f"{k!r} (did you mean {c[0]!r}?)" if c else repr(k)
                          for k, c in close.items())
        raise ArgumentError(f"load({name!r})", f"option {hints}", unknown,
                            f"one of the {name!r} source's options: {', '.join(known)}")


def load(source, spec, **options) -> list[Contacts]:
    """All snapshots of ``spec`` read through ``source``, as a list (see ``iter_load``)."""
    return list(iter_load(source, spec, **options))


# ---------------------------------------------------------------------- helpers for sources
_num = re.compile(r"(\d+)")


def _natural_key(p: Path):
    return [int(t) if t.isdigit() else t for t in _num.split(str(p))]


def expand_spec(spec, *, pattern: str = "*") -> list[Path]:
    """Paths named by ``spec``: a path, a glob pattern, a directory (its files matching
    ``pattern``) or a list/tuple of those. Globs and directories are sorted naturally
    (``pair500`` before ``pair1000``); explicit lists keep their order.

    Raises ``SourceError`` (reason ``"not_found"``) when something names no file.
    """
    items = list(spec) if isinstance(spec, (list, tuple)) else [spec]
    if not items:
        raise SourceError("the list of files is empty", reason="not_found")
    out: list[Path] = []
    for it in items:
        if not isinstance(it, (str, Path)):
            raise ArgumentError("load", "spec", type(it).__name__, "a path, a glob pattern or a list of them",
                                message=f"a file spec must be a path, a glob pattern or a list of them; got {type(it).__name__}")
        p = Path(it)
        if p.is_dir():
            found = sorted((q for q in p.glob(pattern) if q.is_file()), key=_natural_key)
        elif p.exists():
            found = [p]
        elif glob.has_magic(str(it)):
            found = sorted((Path(q) for q in glob.glob(str(it)) if Path(q).is_file()), key=_natural_key)
        else:
            found = []
        if not found:
            raise SourceError("no such file (or the pattern/directory matches no file)", file=str(it), reason="not_found")
        out.extend(found)
    return out


#: what reading a damaged ``.gz`` raises (BadGzipFile is an OSError)
DAMAGED_GZIP = (OSError, EOFError, zlib.error)


# ---------------------------------------------------------------------- reading limits
# (defined in ._limits, which the core's archive checks use without the registry)
def line_too_long(name, lineno, length, piece: bytes = b"") -> SourceError:
    """The :class:`~maxforce.errors.SourceError` (reason ``"line_too_long"``) of a line of
    ``length`` or more bytes past :attr:`ReadLimits.max_line`; ``piece`` (some of its bytes)
    tells a file whose lines end in CR only."""
    lim = read_limits().max_line
    hint = ""
    if b"\r" in piece:
        ncr = piece.count(b"\r")
        hint = (f" It holds {ncr} carriage return(s) (CR): the file's lines seem to end in CR "
                "only (classic Mac OS); convert them to LF (e.g. `tr '\\r' '\\n'`).")
    elif piece and not piece.strip(b"\x00"):
        hint = " It is all NUL bytes: the file is damaged or not text."
    return SourceError(f"line {lineno} is longer than the limit of {lim} bytes (max_line; {length} bytes read "
                       f"without a line end): {_how_to_raise('max_line')}.{hint}", file=str(name), line=lineno,
                       reason="line_too_long", limit=lim, option="max_line", length=length)


class _Bounded(io.RawIOBase):
    """A decompressing stream that stops, with a :class:`SourceError`, past
    :attr:`ReadLimits.max_bytes` decompressed bytes or :attr:`ReadLimits.max_ratio` times
    the compressed bytes read (a decompression bomb)."""

    def __init__(self, raw, inner, name):
        self.raw_file, self.inner, self.name, self.out = raw, inner, name, 0
        self.lim = read_limits()

    def readable(self):
        return True

    def readinto(self, b):
        n = self.inner.readinto(b)
        self.out += n
        if self.out > self.lim.max_bytes:
            raise SourceError(f"decompresses to more than the limit of {self.lim.max_bytes} bytes "
                              f"({_mib(self.lim.max_bytes)}; max_bytes): {_how_to_raise('max_bytes')}",
                              file=self.name, reason="too_large", limit=self.lim.max_bytes, option="max_bytes")
        if self.out > _RATIO_FROM:
            read = max(self.raw_file.tell(), 1)
            if self.out > self.lim.max_ratio * read:
                raise SourceError(f"decompresses {self.out / read:.0f} times its compressed size (more than the "
                                  f"limit max_ratio = {self.lim.max_ratio:g} after {_mib(self.out)}): a "
                                  f"decompression bomb or a damaged file; if it is neither, "
                                  f"{_how_to_raise('max_ratio')}", file=self.name, reason="too_large",
                                  limit=self.lim.max_ratio, option="max_ratio", ratio=self.out / read)
        return n

    def close(self):
        try:
            self.inner.close()
            self.raw_file.close()
        finally:
            super().close()


def read_line(f, name, lineno: int) -> bytes:
    """``f.readline()`` of a file from :func:`open_binary`, at most
    :attr:`ReadLimits.max_line` bytes; a longer line raises :class:`~maxforce.errors.SourceError`
    (reason ``"line_too_long"``), as does a damaged or cut ``.gz`` (naming the file and the
    last line read, instead of gzip's ``EOFError``/``BadGzipFile``/``zlib.error``)."""
    lim = getattr(f, "max_line", None) or read_limits().max_line
    try:
        ln = f.readline(lim + 1)
    except DAMAGED_GZIP as e:
        raise SourceError(f"damaged or cut compressed file after line {lineno} "
                          f"({type(e).__name__}: {e})", file=str(name), line=lineno or None,
                          reason="format") from e
    if len(ln) > lim:
        raise line_too_long(name, lineno + 1, len(ln), ln[:1 << 16])
    if b"\r" in ln.rstrip(b"\r\n"):
        raise SourceError(f"line {lineno + 1} holds a carriage return (CR) inside it: the file's lines seem to end "
                          "in CR only (classic Mac OS) or mix line ends; convert them to LF "
                          "(e.g. `tr '\\r' '\\n'`)", file=str(name), line=lineno + 1, reason="line_ends")
    return ln


def open_binary(path):
    """Open ``path`` for binary reading; ``.gz`` files (by name or magic bytes) are
    decompressed on the fly, within the :func:`read_limits` ``max_bytes`` and ``max_ratio``
    (a :class:`~maxforce.errors.SourceError` with reason ``"too_large"`` past them)."""
    path = Path(path)
    try:
        f = open(path, "rb")
    except OSError as e:
        raise SourceError(f"cannot open: {e.strerror or e}", file=str(path), reason="not_found") from e
    magic = f.read(2)
    f.seek(0)
    if magic == b"\x1f\x8b":
        # a large buffer in front of GzipFile makes line iteration ~1.5x faster
        f = io.BufferedReader(_Bounded(f, gzip.GzipFile(fileobj=f, mode="rb"), str(path)), 1 << 20)
    f.max_line = read_limits().max_line      # read_line's bound, looked up once per file
    return f
