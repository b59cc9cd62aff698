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


#: The blocks the reader turns into fn, ft and the contact's particles (``infer_layout``).
_READ = ("pos", "id", "force", "force_normal", "force_tangential")


def infer_layout(ncols: int, *, history_size: int = 3):
    """The columns of a local dump written with unknown keywords, from its column count alone.

    Every keyword set of LIGGGHTS' fixed order (:data:`BLOCKS`) that holds ``pos id force``
    (what the reader needs for ``fn``, ``ft`` and the periodic flag) and is ``ncols`` wide is a
    candidate. When every candidate puts the blocks the reader uses at the same columns, those
    blocks are returned with the names of the candidates (the other columns are left unread:
    which of them they are, the count cannot tell); else ``None``. A wrong guess cannot pass
    silently: the id block must hold non-negative integers, which the reader checks row by row.

    Returns
    -------
    (dict of str to slice, list of str) or None
        The used blocks' columns, and the candidate keyword sets (as typed).
    """
    import itertools

    names = [k for k, _ in BLOCKS]
    found = []
    for r in range(3, len(names) + 1):
        for sub in itertools.combinations(names, r):
            if not {"pos", "id", "force"} <= set(sub):
                continue
            cols, n = columns(" ".join(sub), history_size=history_size)
            if n == ncols:
                found.append((" ".join(sub), {k: v for k, v in cols.items() if k in _READ}))
    if not found or any(c != found[0][1] for _, c in found):
        return None
    return found[0][1], [k for k, _ in found]


_COMPUTE = re.compile(r"^\s*compute\s+(\S+)\s+\S+\s+(pair/gran/local|wall/gran/local)\b(.*)$")
_VAR = re.compile(r"\$\{(\w+)\}|\$(\w)")


def keywords_from_script(path) -> dict:
    """Read a LIGGGHTS input script for what the reader needs.

    Returns ``{"computes": {id: (style, keywords)}, "timestep": float|None,
    "units": str|None, "mu": float|None, "mu_note": str|None}``. ``mu`` is read from
    ``coefficientFriction peratomtypepair N m11 m12 ... mNN`` (values may be ``${var}``s of
    ``variable NAME equal|index|string VALUE``): with one atom type its value; with several,
    the particle-particle entry, the particle types being those of ``particletemplate``
    (``atom_type T``) or ``create_atoms T`` and the wall types those of ``mesh/surface``
    (``type T``) (when the deck names no particle type, every type no mesh uses); ``None``
    when the particle-particle entries differ. ``mu_note`` says which entry was taken.
    ``include``d files are followed relative to the script's directory.
    """
    path = Path(path)
    info = {"computes": {}, "timestep": None, "units": None, "mu": None, "mu_note": None,
            "_vars": {}, "_friction": None, "_particle_types": set(), "_wall_types": set()}
    _scan_script(path, info, depth=0)
    info["mu"], info["mu_note"] = _particle_mu(info)
    for k in ("_vars", "_friction", "_particle_types", "_wall_types"):
        info.pop(k)
    return info


def _subst(tok: str, variables: dict) -> str:
    return _VAR.sub(lambda m: variables.get(m.group(1) or m.group(2), m.group(0)), tok)


def _int(tok):
    try:
        return int(tok)
    except ValueError:
        return None


def _particle_mu(info):
    fr = info["_friction"]
    if fr is None:
        return None, None
    n, vals, where = fr
    try:
        m = [float(v) for v in vals]
    except ValueError:
        return None, (f"coefficientFriction in {where} has entries that are not numbers "
                      f"({' '.join(vals)}); pass mu=")
    if n == 1:
        return m[0], None
    types = set(range(1, n + 1))
    ptypes = {t for t in info["_particle_types"] if t in types}
    how = "the particle types of the deck (particletemplate atom_type / create_atoms)"
    if not ptypes:
        ptypes = types - info["_wall_types"]
        how = ("every type no mesh/surface uses" if info["_wall_types"] else
               "every type (the deck names no particle or wall type)")
    if not ptypes:
        return None, f"coefficientFriction peratomtypepair {n}: no particle type found; pass mu="
    pp = {(i, j): m[(i - 1) * n + (j - 1)] for i in ptypes for j in ptypes}
    values = sorted(set(pp.values()))
    names = ", ".join(f"{i}-{j}" for i, j in sorted(pp) if i <= j)
    if len(values) != 1:
        return None, (f"coefficientFriction peratomtypepair {n} in {where}: the particle-particle "
                      f"entries ({names}) differ ({values}); pass mu=")
    others = sorted({m[(a - 1) * n + (b - 1)] for a in types for b in types if (a, b) not in pp})
    return values[0], (f"mu = {values[0]:g} from coefficientFriction peratomtypepair {n} in {where}: "
                       f"the particle-particle entry (types {names}; particles: {how})"
                       + (f"; the particle-wall entries ({', '.join(f'{v:g}' for v in others)}) "
                          "not used" if others else ""))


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
        toks = [_subst(t, info["_vars"]) for t in ln.split()]
        if toks[0] == "variable" and len(toks) >= 4 and toks[2] in ("equal", "index", "string"):
            info["_vars"].setdefault(toks[1], toks[3])     # LAMMPS: the first definition wins
        elif toks[0] == "timestep" and len(toks) > 1:
            try:
                info["timestep"] = float(toks[1])
            except ValueError:
                pass
        elif toks[0] == "units" and len(toks) > 1:
            info["units"] = toks[1]
        elif toks[0] == "include" and len(toks) > 1 and depth < 8:
            inc = Path(toks[1])
            _scan_script(inc if inc.is_absolute() else path.parent / inc, info, depth + 1)
        elif toks[0] == "create_atoms" and len(toks) > 1 and _int(toks[1]):
            info["_particle_types"].add(_int(toks[1]))
        elif "coefficientFriction" in toks:
            k = toks.index("coefficientFriction")
            rest = toks[k + 1:]
            n = _int(rest[1]) if len(rest) > 1 and rest[0] == "peratomtypepair" else None
            if n and n > 0 and len(rest) >= 2 + n * n:
                info["_friction"] = (n, rest[2:2 + n * n], path.name)
        if "atom_type" in toks and toks.index("atom_type") + 1 < len(toks) and "particletemplate" in ln:
            t = _int(toks[toks.index("atom_type") + 1])
            if t:
                info["_particle_types"].add(t)
        if len(toks) > 3 and toks[0] == "fix" and toks[3].startswith("mesh/surface") and "type" in toks:
            t = _int(toks[toks.index("type") + 1]) if toks.index("type") + 1 < len(toks) else None
            if t:
                info["_wall_types"].add(t)


# ---------------------------------------------------------------------- finding the deck
_DECK_NAMES = re.compile(r"^(in[._-].*|.*\.in|.*\.lmp|.*\.liggghts|.*\.deck)$", re.I)
_ENTRIES = re.compile(rb"^ITEM: ENTRIES\s+(.*)$", re.M)
_CID = re.compile(r"^c_([^\[\s]+)\[\d+\]$")


def _entries(head: bytes):
    """``(compute id, number of columns)`` from a dump local header, or None."""
    m = _ENTRIES.search(head)
    if not m:
        return None
    toks = m.group(1).decode(errors="replace").split()
    ids = {mm.group(1) for t in toks if (mm := _CID.match(t))}
    return (ids.pop() if len(ids) == 1 else None), len(toks)


def _decks_in(folder: Path):
    """Input scripts in ``folder``: a deck-like name (``in.*``, ``*.in``, ``*.lmp``, ...; no
    log) whose text defines a pair/gran/local or wall/gran/local compute."""
    out = []
    try:
        cands = sorted(p for p in folder.iterdir() if p.is_file() and _DECK_NAMES.match(p.name)
                       and not p.name.lower().startswith("log"))
    except OSError:
        return out
    for p in cands:
        try:
            if p.stat().st_size > 1 << 20:
                continue
            with open(p, "rb") as f:
                text = f.read(1 << 20)
        except OSError:
            continue
        if text.startswith(b"ITEM:"):         # a dump, not a deck
            continue
        if re.search(rb"^\s*compute\s+\S+\s+\S+\s+(pair|wall)/gran/local", text, re.M):
            out.append(p)
    return out


def find_deck(dump: Path, head: bytes):
    """The input script beside the dump ``dump`` (its folder, then the folder above, as in
    a run folder with the dumps in ``post/``) that defines the compute named in the dump's
    ``ENTRIES`` header with that many columns; None when there is none or several disagree."""
    ent = _entries(head)
    if ent is None or ent[0] is None:
        return None
    cid, ncols = ent
    for folder in (dump.parent, dump.parent.parent):
        fits = []
        for deck in _decks_in(folder):
            try:
                info = keywords_from_script(deck)
            except SourceError:
                continue
            if cid not in info["computes"]:
                continue
            style, kws = info["computes"][cid]
            try:
                n = columns(kws or None)[1]
            except ArgumentError:
                continue
            if n == ncols:
                fits.append((deck, (style, kws, info["mu"], info["units"], info["timestep"])))
        if fits and len({f[1] for f in fits}) == 1:
            return fits[0][0]
        if fits:
            return None
    return None


def sniff(path, head: bytes):
    """The ``liggghts`` source reads ``path`` when it is a ``dump local`` (``ITEM: TIMESTEP``
    then ``ITEM: NUMBER OF ENTRIES``; a per-atom ``dump custom`` has ``NUMBER OF ATOMS`` and
    is not one). Returns ``{"input_script": deck}`` when :func:`find_deck` finds its deck,
    with ``"_merge_as": "walls"`` when the deck says the dump is a ``wall/gran/local`` one
    (``maxforce fit`` then merges it into the pair dumps of the same run by time step)."""
    if not head.lstrip().startswith(b"ITEM: TIMESTEP") or b"ITEM: NUMBER OF ENTRIES" not in head:
        return False
    deck = find_deck(Path(path), head)
    if deck is None:
        return True
    out = {"input_script": str(deck)}
    cid = _entries(head)[0]
    if keywords_from_script(deck)["computes"][cid][0] == "wall/gran/local":
        out["_merge_as"] = "walls"      # beside pair dumps, merged into them by time step
    return out


# ---------------------------------------------------------------------- reading
