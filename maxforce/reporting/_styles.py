"""One colour and line style per model across every figure of a report.

A :class:`StyleMap` gives each name the next pair of :data:`STYLES` the first time it is
asked and the same pair ever after, so a form drawn in the marginal figure, in the comparison
at one pressure and in the comparison at another keeps its colour and dash whatever its rank.
The report makes one map per report (:func:`maxforce.report`), seeded with ``maxent`` (the
paper's form, Eq. (21)) and then every compared model in the order it was requested, and
writes it to ``results.json`` under ``styles``; while the report draws, it is the
:func:`current` map, which a figure function uses when it is given none (so a figure module
is called with the same arguments whatever map is in force).
"""
from __future__ import annotations

import contextlib
import contextvars

__all__ = ["STYLES", "COLOURS", "DASHES", "StyleMap", "current", "using"]

#: Okabe-Ito colours, distinct for colour-blind readers
COLOURS = ("#000000", "#d55e00", "#0072b2", "#009e73", "#cc79a7", "#e69f00")
#: line styles, distinct in grey scale too
DASHES = ("-", "--", ":", "-.", (0, (5, 1, 1, 1)), (0, (1, 1)))
#: the first six ``(colour, line style)`` pairs a :class:`StyleMap` hands out
STYLES = list(zip(COLOURS, DASHES))


def _dash_name(ls) -> str:
    return ls if isinstance(ls, str) else f"{ls[0]} {' '.join(str(v) for v in ls[1])}"


class StyleMap:
    """``name -> (colour, line style)``, fixed at the first request.

    The ``i``-th name gets colour ``i mod 6`` and line style ``(i + i // 6) mod 6``: the
    first six are :data:`STYLES`, and the first 36 names are all different pairs.

    Parameters
    ----------
    names : iterable of str
        Names to assign first, in order.
    """

    def __init__(self, names=()):
        self._map: dict = {}
        for n in names:
            self(n)

    def __call__(self, name) -> tuple:
        name = str(name)
        if name not in self._map:
            i = len(self._map)
            self._map[name] = (COLOURS[i % len(COLOURS)],
                               DASHES[(i + i // len(COLOURS)) % len(DASHES)])
        return self._map[name]

    def __contains__(self, name) -> bool:
        return str(name) in self._map

    def names(self) -> list:
        return list(self._map)

    def to_dict(self) -> dict:
        """``{name: {"color": "#rrggbb", "linestyle": "--"}}`` (a dash pattern as
        ``"offset on off ..."``), for ``results.json``."""
        return {n: {"color": c, "linestyle": _dash_name(ls)} for n, (c, ls) in self._map.items()}


_CURRENT: contextvars.ContextVar = contextvars.ContextVar("maxforce_report_styles", default=None)


def current() -> StyleMap:
    """The map of the report being drawn (:func:`using`); outside one, a fresh map with
    ``maxent`` first."""
    m = _CURRENT.get()
    return m if m is not None else StyleMap(["maxent"])


@contextlib.contextmanager
def using(styles: StyleMap):
    """A context in which :func:`current` is ``styles``."""
    token = _CURRENT.set(styles)
    try:
        yield styles
    finally:
        _CURRENT.reset(token)
