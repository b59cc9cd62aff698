"""Exceptions of maxforce: each says what was wrong with which input, and carries the numbers."""
from __future__ import annotations

__all__ = ["MaxforceError", "NoMaxentSolution", "FitError", "SourceError", "UnknownSourceError", "SourceWarning",
           "clip", "quote"]

#: the most characters an error message keeps (the start and the end; the middle is cut and counted)
MESSAGE_LIMIT = 2000
#: the most characters (or bytes) of a piece of data an error message quotes
QUOTE_LIMIT = 60


def clip(text, limit: int = MESSAGE_LIMIT) -> str:
    """``str(text)`` cut to about ``limit`` characters: its start and its end are kept and
    the middle is replaced by ``[... N characters cut ...]``, so a message that quotes data
    stays readable whatever the data (a 200 MB line of a damaged file, a header of 10^5
    names). Every :class:`MaxforceError` passes its message through it."""
    s = str(text)
    if len(s) <= limit:
        return s
    head = max(limit * 3 // 4, 1)
    tail = max(limit - head, 0)
    cut = len(s) - head - tail
    return f"{s[:head]} [... {cut} characters cut ...] " + (s[-tail:] if tail else "")


def quote(data, limit: int = QUOTE_LIMIT) -> str:
    """``repr`` of the first ``limit`` characters (``str``) or bytes (``bytes``) of ``data``,
    followed by ``... (N more characters/bytes)`` when there were more: the one way an error
    message quotes a token, a line or a name read from input."""
    if isinstance(data, (bytes, bytearray, memoryview)):
        data, unit = bytes(data), "bytes"
    else:
        data, unit = str(data), "characters"
    if len(data) <= limit:
        return repr(data)
    return f"{data[:limit]!r}... ({len(data) - limit} more {unit})"


class MaxforceError(Exception):
    """Base class of everything maxforce raises: ``except MaxforceError`` catches it all.

    Each subclass also says what kind of error it is: the bad-input ones are ``ValueError``
    (the lookups ``LookupError``), :class:`ConvergenceError` is a ``RuntimeError``. Code raises
    the subclass it means, never this class itself (see ``docs/reliability.md``, "Which error
    means what").

    A message longer than :data:`MESSAGE_LIMIT` characters is cut by :func:`clip` (the count of
    what was cut is in it); the numbers stay whole in the attributes.
    """

    def __init__(self, *args):
        super().__init__(*(clip(a) if isinstance(a, str) else a for a in args))


class NoMaxentSolution(MaxforceError, ValueError):
    """No maximum-entropy density on the support has the requested moments.

    One class for both families; which fields are set says which raised it:

    * the marginal (:meth:`maxforce.maxent_marginal.solve_multipliers`, ``from_moments``) sets
      ``sigma2`` only (``moments``, ``reached``, ``multipliers``, ``direction`` are
      ``None``, ``boundary`` is ``False``);
    * the joint (:meth:`maxforce.coulomb_joint.from_moments`) sets ``moments`` and, when
      the solver ran, ``reached``, ``multipliers``, ``boundary`` and ``direction``
      (``sigma2`` is ``None``).

    Attributes
    ----------
    sigma2 : float or ndarray or None
        Marginal: the offending normalized variance(s) (``var / mean**2``).
    moments : ndarray or dict or None
        Joint: the requested moments ``<xn>, <xn^2>, <xt>, <xt^2>, <xn xt>`` (a dict with
        ``slope`` when they failed the attainability check before any solve).
    reached : ndarray or None
        Joint: the moments of the closest member the solver found (the minimum of the
        convex dual).
    multipliers : Multipliers or None
        Joint: that member's ``ln, lnn, lt, ltt, lc``, a read-only name -> value mapping
        (``multipliers`` means the values of the multipliers everywhere in maxforce's API).
    direction : float or None
        Joint, on the domain boundary: ``u* = xt/xn`` where the quadratic form vanishes.
    boundary : bool
        Joint: that closest member lies on the boundary of the normalizable domain.
    """

    def __init__(self, message: str, *, sigma2=None, moments=None, reached=None,
                 multipliers=None, direction=None, boundary=False):
        super().__init__(message)
        self.sigma2 = sigma2
        self.moments = moments
        self.reached = reached
        self.multipliers = multipliers
        self.direction = direction
        self.boundary = boundary


class FitError(MaxforceError, ValueError):
    """The data cannot be fitted as asked.

    Attributes
    ----------
    reason : str
        A short machine-readable tag (``"nonfinite"``, ``"negative"``, ``"too_few"``,
        ``"constant"``, ``"cv_too_large"``, ...).
    values : dict
        The numbers that caused it (counts, mean, variance, indices).
    """

    def __init__(self, message: str, *, reason: str, **values):
        super().__init__(message)
        self.reason = reason
        self.values = values


class SourceError(MaxforceError, ValueError):
    """A force source could not read its input: names the file, the line and the problem.

    Attributes
    ----------
    file : str or None
        The file being read.
    line : int or None
        1-based line number of the offending line (``None`` when not tied to one line).
    reason : str
        A short machine-readable tag (``"truncated"``, ``"count_mismatch"``, ``"non_numeric"``,
        ``"columns"``, ``"unknown_column"``, ``"duplicate_frame"``, ``"empty"``, ``"format"``, ...).
    values : dict
        The numbers involved (expected and found counts, the frame, ...).
    """

    def __init__(self, message: str, *, file=None, line=None, reason: str = "format", **values):
        where = ""
        if file is not None:
            where = f"{file}"
            if line is not None:
                where += f", line {line}"
            where += ": "
        super().__init__(where + message)
        self.file = None if file is None else str(file)
        self.line = line
        self.reason = reason
        self.values = values


class UnknownSourceError(MaxforceError, LookupError):
    """No force source is registered under the requested name.

    Attributes
    ----------
    name : str
        The name asked for.
    available : tuple of str
        The names that are registered.
    """

    def __init__(self, message: str, *, name: str, available=()):
        super().__init__(message)
        self.name = name
        self.available = tuple(available)


class SourceWarning(UserWarning):
    """A lenient source skipped or flagged rows; the message says how many, where and why."""


class SceneError(MaxforceError, ValueError):
    """A scene field has an invalid value, or the scene asks for what its physics cannot give.

    Attributes
    ----------
    field : str
        The dotted name of the offending field (``"physics.mu"``, ``"measure"``, ...).
    value : object
        The value given.
    reason : str
        Why it was rejected (also in the message).
    """

    def __init__(self, field: str, value, reason: str):
        super().__init__(f"scene field {field!r} = {value!r}: {reason}")
        self.field = field
        self.value = value
        self.reason = reason


class NotStaticWarning(UserWarning):
    """A simulated stage hit its step budget before meeting the static criterion.

    Raise ``accuracy.max_steps`` or loosen the tolerances; the snapshot is kept and
    flagged ``static=False`` in its provenance.
    """

__all__ += ["SceneError", "NotStaticWarning"]


class NotNormalizable(MaxforceError, ValueError):
    """Multipliers whose density has infinite mass on its support (or are not finite): the
    joint's on the Coulomb wedge, the marginal's on ``[0, inf)``.

    Attributes
    ----------
    params : dict
        The multipliers (and, for the joint, the slope) given.
    u : float or None
        Joint: the failing direction ``xt/xn`` inside the wedge.
    B, A : float or None
        Joint: the quadratic and linear parts of the exponent along that direction.
    """

    def __init__(self, message: str, *, params=None, u=None, B=None, A=None):
        super().__init__(message)
        self.params = params
        self.u = u
        self.B = B
        self.A = A


__all__ += ["NotNormalizable"]


class BoundaryFitWarning(UserWarning):
    """A joint fit's maximum-likelihood member lies on the boundary of the normalizable
    domain (``B(u) = 0`` along some wedge direction), so it does not reproduce the sample
    moments: the data are broader than the family. The fit is returned (``on_boundary``).

    Attributes
    ----------
    direction : float
        ``u* = xt/xn`` where the quadratic form vanishes.
    moments, reached : ndarray
        The sample moments of ``(xn, xn^2, xt, xt^2, xn xt)`` and those of the fitted member.
    """

    def __init__(self, message: str, *, direction=None, moments=None, reached=None):
        super().__init__(message)
        self.direction = direction
        self.moments = moments
        self.reached = reached


__all__ += ["BoundaryFitWarning"]


class NotADriverError(MaxforceError, LookupError):
    """A registered force source was asked to run a scene but is a file reader.

    Attributes
    ----------
    name : str
        The source's registered name.
    missing : tuple of str
        The ``Driver`` methods it lacks (``"simulate"``, ``"write_deck"``).
    """

    def __init__(self, message: str, *, name: str, missing=()):
        super().__init__(message)
        self.name = name
        self.missing = tuple(missing)


__all__ += ["NotADriverError"]



class ArgumentError(MaxforceError, ValueError):
    """An argument (of a distribution, a fit, a source, ``Contacts``, a run: a tolerance, an
    option, a column, a shape, a seed) has a value it cannot take; raised before any work is
    done.

    ``message`` replaces the default one (``"{who}: {name} must be {expected}; got {value!r}"``)
    where a sentence says it better; the attributes are set either way.

    Attributes
    ----------
    who : str
        The function or class that was called.
    name : str
        The argument's name (``"rtol"``, ``"on_violation"``, ``"scale"``, ...).
    value : object
        The value given.
    expected : str
        What it must be (also in the message).
    """

    def __init__(self, who: str, name: str, value, expected: str, *, message: str | None = None):
        super().__init__(message if message is not None else f"{who}: {name} must be {expected}; got {value!r}")
        self.who = who
        self.name = name
        self.value = value
        self.expected = expected


class ConvergenceError(MaxforceError, RuntimeError):
    """An iteration of the numerics hit its bound without meeting its tolerance.

    Not bad input: a ``RuntimeError`` only (not a ``ValueError``), and still a
    :class:`MaxforceError`, so that one ``except MaxforceError`` catches everything the
    library raises. Report it with the numbers below.

    Attributes
    ----------
    what : str
        The iteration (``"stage-1 envelope"``, ``"multipliers root"``, ...).
    iterations : int or None
        Iterations (or pieces, or rounds) used.
    values : dict
        The numbers involved (parameters, residuals, status codes).
    """

    def __init__(self, message: str, *, what: str, iterations=None, **values):
        super().__init__(message)
        self.what = what
        self.iterations = iterations
        self.values = values


__all__ += ["ArgumentError", "ConvergenceError"]


class DataError(MaxforceError, ValueError):
    """The data given (a snapshot, a run, statistics to merge) lack what the operation needs,
    or the parts of a pooled or merged whole disagree: the input is well-formed but cannot
    serve this request.

    Attributes
    ----------
    reason : str
        A short machine-readable tag (``"empty"``, ``"missing"``, ``"mismatch"``,
        ``"not_measured"``, ...).
    values : dict
        The numbers involved (the missing columns, the disagreeing values, ...).
    """

    def __init__(self, message: str, *, reason: str, **values):
        super().__init__(message)
        self.reason = reason
        self.values = values


__all__ += ["DataError"]
