"""The force-source registry's public functions, as ``maxforce.sources``.

``maxforce.sources.available()`` lists the registered sources, ``get(name)`` returns one,
``register(name, obj)`` adds one for this process, ``drivers()``/``get_driver(name)`` are the
subset that run a :class:`maxforce.Scene`, ``sniff(path)`` names the sources that claim a file. Everything here is defined in
:mod:`maxforce.registry` (which also documents the ``Source`` and ``Driver`` protocols and
the entry-point group); the sources themselves live in the separate import package
``maxforce_sources`` and are reached only through the registry.
"""
from __future__ import annotations

from .registry import (GROUP, Driver, Source, available, drivers, expand_spec, format_available, get,
                       get_driver, iter_load, limits, load, open_binary, read_limits, read_line, register,
                       sniff)

__all__ = ["GROUP", "Source", "Driver", "available", "drivers", "get", "get_driver", "register", "load",
           "iter_load", "format_available", "expand_spec", "open_binary", "read_line",
           "limits", "read_limits", "sniff"]
