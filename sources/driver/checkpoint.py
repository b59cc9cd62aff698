"""Simulation checkpoints that carry data only: one ``.npz`` archive, read with ``allow_pickle=False``.

A checkpoint holds the engine state after the last finished stage (arrays and numbers),
the stage records and snapshots so far, and a JSON header (entry ``__meta__``) with the
format name, its version and the SHA-256 of the scene (seed included) it belongs to.
Resuming checks the format, the version and the hash before anything is used, and raises
:class:`CheckpointError` on a mismatch or a damaged file; nothing in the file is executed
(no pickles), so a planted checkpoint can at most fail to load.

Layout (plain ``numpy.load`` reads it): ``__meta__`` (JSON string), ``engine.<name>``
(engine arrays), ``snap<k>.<column>`` (the columns of the snapshot of stage ``k``, as
``Contacts.save`` writes them; its metadata is in the header).
"""
from __future__ import annotations

import hashlib
import json
import os
import zipfile
import zlib
from pathlib import Path

import numpy as np

from maxforce.contacts import _OPTIONAL, Contacts, Provenance
from maxforce._archive import ArchiveError, npz_members
from maxforce._plain import plain
from maxforce.errors import MaxforceError, quote

__all__ = ["CheckpointError", "FORMAT", "VERSION", "scene_hash", "write", "read"]

FORMAT = "maxforce-checkpoint"
VERSION = 1


class CheckpointError(MaxforceError, ValueError):
    """A checkpoint cannot be resumed.

    Attributes
    ----------
    path : str
        The checkpoint file.
    reason : str
        ``"damaged"`` (not a readable checkpoint archive), ``"format"`` (another format or a
        newer version) or ``"scene"`` (written for another scene or seed).
    expected, found : str or None
        With ``"scene"``: the hash of the scene given and the one the file was written for;
        with ``"format"``: this reader's ``format/version`` and the file's.
    """

    def __init__(self, message: str, *, path, reason: str, expected=None, found=None):
        super().__init__(message)
        self.path = str(path)
        self.reason = reason
        self.expected = expected
        self.found = found


def scene_hash(scene) -> str:
    """SHA-256 of the scene's canonical JSON (``Scene.to_dict``, seed included)."""
    text = json.dumps(scene.to_dict(), sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _plain(v):
    """``v`` JSON-ready for the archive's metadata, its NaN and inf kept (``json.dumps``
    writes them; the engine's state round-trips exactly): the core's one conversion."""
    return plain(v, nonfinite="keep")


def write(path, scene, done: int, engine_state: dict, out: list) -> Path:
    """Write a checkpoint atomically (a temporary file renamed over ``path``).

    ``out`` is the list of ``(stage, record, Contacts or None)`` so far; ``engine_state``
    maps names to arrays or numbers (``cost`` a dict of counts)."""
    path = Path(path)
    arrays, scalars = {}, {}
    for k, v in engine_state.items():
        if isinstance(v, np.ndarray):
            arrays[f"engine.{k}"] = v
        else:
            scalars[k] = _plain(v)
    stages = []
    for k, rec, snap in out:
        entry = {"stage": int(k), "record": _plain(rec), "snapshot": None}
        if snap is not None:
            cols = _columns(snap)
            for name, col in cols.items():
                arrays[f"snap{k}.{name}"] = col
            entry["snapshot"] = {"meta": snap.metadata(), "columns": sorted(cols)}
        stages.append(entry)
    meta = {"format": FORMAT, "version": VERSION, "scene_hash": scene_hash(scene), "scene": scene.to_dict(),
            "done": int(done), "engine": scalars, "stages": stages}
    arrays["__meta__"] = np.array(json.dumps(meta))
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
    os.replace(tmp, path)
    return path


def read(path, scene, *, template: dict | None = None) -> tuple[int, dict, list]:
    """``(stages done, engine state, [(stage, record, Contacts or None), ...])`` from the
    checkpoint at ``path``, after checking that it is one, of a version this code reads,
    written for ``scene`` (same hash); else :class:`CheckpointError`.

    Before any member is loaded, every member's declared dtype and shape is checked against
    the archive (:func:`maxforce._archive.npz_members`: a header that declares more than the
    file holds is refused, never allocated), the JSON header against the layout :func:`write`
    gives it (types, the members it names), and, with ``template`` (the ``state()`` of a fresh
    engine for ``scene``), every engine field against the template's type, dtype and shape
    (per-contact lists may differ in length; those of one list agree), so that ``set_state``
    gets only fields of the right kind. Every damage is a ``CheckpointError`` with reason
    ``"damaged"`` (``"format"`` and ``"scene"`` as before)."""
    path = Path(path)
    try:
        try:
            members = npz_members(path)
        except ArchiveError as e:
            raise _damaged(path, str(e), e) from e
        if "__meta__" not in members:
            raise _damaged(path, "no __meta__ header member")
        shape, dtype = members["__meta__"]
        if shape != () or dtype.kind not in "US":
            raise _damaged(path, f"the header member is {dtype} of shape {shape}, not a JSON string")
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["__meta__"]))
            if not isinstance(meta, dict):
                raise CheckpointError(f"checkpoint {path} is damaged: the header is not a JSON object; delete it to start the run afresh", path=path, reason="damaged")
            if meta.get("format") != FORMAT or not isinstance(meta.get("version"), int) or meta["version"] > VERSION:
                raise CheckpointError(
                    f"checkpoint {path}: format {quote(meta.get('format'))} version {quote(meta.get('version'))}; this "
                    f"maxforce reads {FORMAT!r} up to version {VERSION}; delete it or resume with the code that "
                    "wrote it", path=path, reason="format", expected=f"{FORMAT}/{VERSION}",
                    found=f"{meta.get('format')}/{meta.get('version')}"[:200])
            want = scene_hash(scene)
            if meta.get("scene_hash") != want:
                raise CheckpointError(
                    f"checkpoint {path} belongs to another scene or seed (scene hash {str(meta.get('scene_hash'))[:12]}, "
                    f"this scene {want[:12]}); delete it or use another path", path=path, reason="scene",
                    expected=want, found=meta.get("scene_hash"))
            _check_layout(meta, members, path)
            state = dict(meta["engine"])
            for name in z.files:
                if name.startswith("engine."):
                    state[name[7:]] = z[name]
            if template is not None:
                _check_state(state, template, path)
            out = []
            for entry in meta["stages"]:
                k, snap = int(entry["stage"]), None
                if entry["snapshot"] is not None:
                    sm = entry["snapshot"]["meta"]
                    cols = {c: z[f"snap{k}.{c}"] for c in entry["snapshot"]["columns"]}
                    snap = _contacts(cols, sm)
                out.append((k, entry["record"], snap))
            done = int(meta["done"])
    except CheckpointError:
        raise
    except (*_DAMAGE, MaxforceError) as e:
        raise _damaged(path, f"{type(e).__name__}: {str(e)[:300]}", e) from e
    if not 0 <= done <= len(scene.stages()) or len(out) != done:
        raise CheckpointError(f"checkpoint {path} is damaged: {done} stages done, {len(out)} recorded, the scene "
                              f"has {len(scene.stages())}; delete it", path=path, reason="damaged")
    return done, state, out


# what reading a damaged archive raises: zipfile, zlib, numpy's .npy parser, json (a deeply
# nested header: RecursionError), the header's fields used as write() lays them out
_DAMAGE = (OSError, ValueError, EOFError, KeyError, TypeError, AttributeError, IndexError, OverflowError,
           RecursionError, NotImplementedError, RuntimeError, zipfile.BadZipFile, zlib.error, json.JSONDecodeError)

# the engine's per-contact lists (their length is the number of contacts, any; the fields of
# one list have one length): pair contacts, wall contacts, the slip log
_PER_CONTACT = (("pi", "pj", "hist", "slide"), ("wi", "wk", "whist", "wslide", "wg"), ("events",))


def _damaged(path, what, cause=None) -> CheckpointError:
    return CheckpointError(f"checkpoint {path} is damaged or not a maxforce checkpoint ({what}); delete it to "
                           "start the run afresh", path=path, reason="damaged")


def _is_int(v):
    return isinstance(v, int) and not isinstance(v, bool)


def _is_num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_layout(meta, members, path):
    """The header's fields have the types :func:`write` gives them, and name only members
    the archive has (with the layout's names); else a ``"damaged"`` CheckpointError."""
    def bad(what):
        raise _damaged(path, f"the header's {what}")

    if not _is_int(meta.get("done")):
        bad("'done' is not an integer")
    if not isinstance(meta.get("engine"), dict):
        bad("'engine' is not an object")
    stages = meta.get("stages")
    if not isinstance(stages, list):
        bad("'stages' is not a list")
    named = {"__meta__"}
    for i, entry in enumerate(stages):
        if not (isinstance(entry, dict) and _is_int(entry.get("stage")) and isinstance(entry.get("record"), dict)
                and "snapshot" in entry):
            bad(f"stage entry {i} is not {{stage: int, record: object, snapshot}}")
        sn = entry["snapshot"]
        if sn is None:
            continue
        if not (isinstance(sn, dict) and isinstance(sn.get("meta"), dict) and isinstance(sn.get("columns"), list)
                and all(isinstance(c, str) for c in sn["columns"])):
            bad(f"stage {entry['stage']}'s snapshot is not {{meta: object, columns: [str]}}")
        for c in sn["columns"]:
            key = f"snap{entry['stage']}.{c}"
            if key not in members:
                bad(f"stage {entry['stage']} names the column {quote(c)} the archive lacks")
            named.add(key)
    extra = sorted(k for k in members if k not in named and not k.startswith("engine."))
    if extra:
        bad(f"layout: the archive holds members it does not name ({quote(', '.join(extra))})")


def _kind(v):
    if isinstance(v, np.ndarray):
        return f"{v.dtype} array of shape {v.shape}"
    return type(v).__name__


def _check_state(state: dict, template: dict, path):
    """Each engine field of the checkpoint has the type, dtype and shape of the fresh
    engine's (``template``); a per-contact list any length, its fields one length."""
    def bad(k, what):
        raise _damaged(path, f"engine field {quote(k)}: {what}")

    extra = sorted(set(state) - set(template))
    if extra:
        bad(extra[0], "not a field of this engine")
    variable = {k: grp for grp in _PER_CONTACT for k in grp}
    for k, t in template.items():
        if k not in state:
            bad(k, "missing")
        v = state[k]
        if isinstance(t, np.ndarray):
            if not isinstance(v, np.ndarray):
                bad(k, f"a {_kind(v)} where the engine has a {_kind(t)}")
            if v.dtype.kind != t.dtype.kind or v.ndim != t.ndim:
                bad(k, f"a {_kind(v)} where the engine has a {_kind(t)}")
            if v.shape[1:] != t.shape[1:] or (k not in variable and v.shape != t.shape):
                bad(k, f"a {_kind(v)} where the engine has a {_kind(t)}")
            if v.dtype.kind == "f" and not np.all(np.isfinite(v)):
                bad(k, "holds non-finite values")
            if v.dtype.kind in "iu" and v.size and v.min() < 0:
                bad(k, f"holds a negative index {int(v.min())}")
        elif isinstance(t, dict):
            if not (isinstance(v, dict) and all(isinstance(n, str) and _is_int(c) for n, c in v.items())):
                bad(k, "not an object of integer counts")
        elif _is_int(t):
            if not _is_int(v):
                bad(k, f"a {_kind(v)} where the engine has an integer")
        elif isinstance(t, float):
            if not _is_num(v):
                bad(k, f"a {_kind(v)} where the engine has a number")
    for grp in _PER_CONTACT:
        lens = {k: len(state[k]) for k in grp if k in template}
        if len(set(lens.values())) > 1:
            raise _damaged(path, f"engine fields {', '.join(lens)} have the lengths {list(lens.values())}, "
                                 "one list's fields one length")


def _columns(snap: Contacts) -> dict:
    """The snapshot's arrays under the names ``Contacts.save`` gives them."""
    cols = {k: getattr(snap, k) for k in ("fn", "ft") + _OPTIONAL if getattr(snap, k) is not None}
    cols.update({f"extra.{k}": v for k, v in snap.extra.items()})
    return cols


def _contacts(cols: dict, meta: dict) -> Contacts:
    kw = {k: v for k, v in cols.items() if not k.startswith("extra.")}
    return Contacts(**kw, extra={k[6:]: v for k, v in cols.items() if k.startswith("extra.")},
                    step=meta["step"], time=meta["time"], pressure=meta["pressure"], volume=meta["volume"],
                    mu=meta["mu"], units=meta["units"], meta=meta.get("meta") or {},
                    provenance=Provenance.from_dict(meta["provenance"]))
