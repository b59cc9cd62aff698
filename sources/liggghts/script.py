"""The LIGGGHTS 3.8 column layout of ``compute pair/gran/local`` and reading it from input scripts."""
from __future__ import annotations

import re
from pathlib import Path


from maxforce.errors import ArgumentError, SourceError


#: (keyword, width) in LIGGGHTS 3.8's fixed output order; history width is set by the model
BLOCKS = (
    ("pos", 6), ("vel", 6), ("id", 3), ("force", 3), ("force_normal", 3), ("force_tangential", 3),
    ("torque", 3), ("history", None), ("contactArea", 1), ("delta", 1), ("contactPoint", 3), ("heatFlux", 1),
)
DEFAULT_KEYWORDS = ("pos", "vel", "id", "force", "torque", "history", "contactArea")
_KNOWN = tuple(k for k, _ in BLOCKS)

UNIT_STYLES = {
    "si": {"force": "N", "length": "m", "time": "s"},
    "cgs": {"force": "dyne", "length": "cm", "time": "s"},
    # LAMMPS/LIGGGHTS reduced units: lengths in sigma, energies in epsilon, masses in m
    "lj": {"force": "epsilon/sigma", "length": "sigma", "time": "tau"},
}



def columns(keywords=None, *, history_size: int = 3) -> tuple[dict[str, slice], int]:
    """Column slices of each requested block, and the total column count.

    ``keywords`` is the keyword list as typed in the ``compute`` command (a string or a
    sequence; ``None`` or empty = LIGGGHTS' default set). Order and repetition do not matter.
    """
    if keywords is None:
        kws = set(DEFAULT_KEYWORDS)
    else:
        if not isinstance(keywords, str) and not (isinstance(keywords, (list, tuple))
                                                  and all(isinstance(k, str) for k in keywords)):
            raise ArgumentError("pair_gran_local", "keywords", keywords, "a string or a list of strings",
                                message=f"keywords must be a string or a list of strings as typed in the compute command "
                                        f"(e.g. 'pos id force'); got {keywords!r}")
        toks = keywords.split() if isinstance(keywords, str) else list(keywords)
        bad = [t for t in toks if t not in _KNOWN]
        if bad:
            raise ArgumentError("pair_gran_local", "keywords", bad, "keywords LIGGGHTS 3.8 knows",
                                message=f"unknown pair/gran/local keyword(s) {bad}; LIGGGHTS 3.8 knows {' '.join(_KNOWN)}")
        kws = set(toks) if toks else set(DEFAULT_KEYWORDS)
    out, n = {}, 0
    for name, width in BLOCKS:
        if name in kws:
            w = history_size if width is None else width
            out[name] = slice(n, n + w)
            n += w
    return out, n


_COMPUTE = re.compile(r"^\s*compute\s+(\S+)\s+\S+\s+(pair/gran/local|wall/gran/local)\b(.*)$")


def keywords_from_script(path) -> dict:
    """Read a LIGGGHTS input script for what the reader needs.

    Returns ``{"computes": {id: (style, keywords)}, "timestep": float|None,
    "units": str|None, "mu": float|None}``. ``mu`` is read from
    ``coefficientFriction peratomtypepair 1 <mu>`` (one atom type only). ``include``d files are
    followed relative to the script's directory.
    """
    path = Path(path)
    info = {"computes": {}, "timestep": None, "units": None, "mu": None}
    _scan_script(path, info, depth=0)
    return info


def _scan_script(path: Path, info: dict, depth: int):
    try:
        text = path.read_text(errors="replace")
    except OSError as e:
        raise SourceError(f"cannot read input script: {e.strerror or e}", file=str(path), reason="not_found") from e
    text = re.sub(r"&[ \t]*\r?\n", " ", text)  # LAMMPS line continuation
    for ln in text.splitlines():
        ln = ln.split("#", 1)[0].strip()
        if not ln:
            continue
        m = _COMPUTE.match(ln)
        if m:
            kws = m.group(3).split()
            if any("$" in k for k in kws):
                raise SourceError(f"compute {m.group(1)} uses variables ({' '.join(kws)}); pass keywords= explicitly",
                                  file=str(path), reason="format")
            info["computes"][m.group(1)] = (m.group(2), tuple(kws))
            continue
        toks = ln.split()
        if toks[0] == "timestep" and len(toks) > 1:
            try:
                info["timestep"] = float(toks[1])
            except ValueError:
                pass
        elif toks[0] == "units" and len(toks) > 1:
            info["units"] = toks[1]
        elif toks[0] == "include" and len(toks) > 1 and depth < 8:
            inc = Path(toks[1])
            _scan_script(inc if inc.is_absolute() else path.parent / inc, info, depth + 1)
        elif "coefficientFriction" in toks:
            k = toks.index("coefficientFriction")
            rest = toks[k + 1:]
            if len(rest) == 3 and rest[0] == "peratomtypepair" and rest[1] == "1":
                try:
                    info["mu"] = float(rest[2])
                except ValueError:
                    pass


# ---------------------------------------------------------------------- reading
