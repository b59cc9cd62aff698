"""Per-atom ``dump custom`` files: positions and radii for branch vectors."""
from __future__ import annotations

import numpy as np

from maxforce.errors import quote
from maxforce.registry import expand_spec, open_binary

from .dump import _ITEM, _Lookahead, _box, _int_line
from .rows import Reader as _Reader, read_rows


def iter_atoms(spec):
    """Stream per-atom ``dump custom`` snapshots: yields ``(step, box, {column: array})``."""
    for path in expand_spec(spec):
        with open_binary(path) as f:
            r = _Reader(f, str(path))
            while True:
                step = n = box = names = None
                while True:
                    ln = r.readline()
                    if not ln:
                        if step is None:
                            break
                        raise r.error("file ends inside a snapshot header", "truncated")
                    st = ln.strip()
                    if not st:
                        continue
                    if not st.startswith(_ITEM):
                        raise r.error(f"expected an 'ITEM:' header line, found {quote(st)}", "format")
                    item = st[5:].strip().upper()
                    if item == b"TIMESTEP":
                        step = _int_line(r, "time step")
                    elif item == b"NUMBER OF ATOMS":
                        n = _int_line(r, "number of atoms")
                    elif item.startswith(b"BOX BOUNDS"):
                        box = _box(r, st[5:].strip().split()[2:])
                    elif item.startswith(b"ATOMS"):
                        names = [t.decode("ascii", "replace") for t in st[5:].split()[1:]]
                        break
                    elif item in (b"TIME", b"UNITS"):
                        r.readline()
                    else:
                        raise r.error(f"not a per-atom dump header item: {quote(st)}", "format")
                if step is None:
                    break
                if n is None or names is None:
                    raise r.error("per-atom snapshot lacks NUMBER OF ATOMS or ATOMS", "format")
                have = r.lines_ahead(n)
                if have < n:
                    raise r.error(f"per-atom snapshot at step {step} is truncated: {have} of {n} rows",
                                  "truncated", line=r.lineno + have, expected=n, found=have)
                a, _, _ = read_rows(r, n, len(names), "raise")
                yield step, box, {nm: a[:, k] for k, nm in enumerate(names)}


class _AtomsIndex:
    """Per-atom positions and radii by id, for the local-dump step asked for (steps ascending)."""

    def __init__(self, it):
        self.it = _Lookahead(it)

    def get(self, step, r):
        x = self.it.peek()
        while x is not None and x[0] < step:
            self.it.pop()
            x = self.it.peek()
        if x is None or x[0] != step:
            raise r.error(f"no per-atom snapshot for time step {step} in atoms=", "atoms_mismatch", step=step)
        _, box, cols = x
        if "id" not in cols:
            raise r.error("the atoms= dump has no id column", "columns")
        for trip in (("x", "y", "z"), ("xu", "yu", "zu"), ("xs", "ys", "zs")):
            if all(t in cols for t in trip):
                xyz = np.column_stack([cols[t] for t in trip])
                if trip[0] == "xs":
                    xyz = box.lo + xyz * box.length
                break
        else:
            raise r.error("the atoms= dump has no x y z (or xu yu zu, xs ys zs) columns", "columns")
        ids = cols["id"]
        if ids.size and (ids.min() < 0 or ids.max() > 1e8 or np.any(ids != np.rint(ids))):
            raise r.error("the atoms= dump's ids are not small non-negative integers", "format")
        size = int(ids.max()) + 1 if ids.size else 0
        pos = np.full((size, 3), np.nan)
        pos[ids.astype(np.int64)] = xyz
        rad = None
        if "radius" in cols:
            rad = np.full(size, np.nan)
            rad[ids.astype(np.int64)] = cols["radius"]
        return pos, rad
