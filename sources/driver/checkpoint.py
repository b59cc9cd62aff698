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
from pathlib import Path

import numpy as np

from maxforce.contacts import _OPTIONAL, Contacts, Provenance
from maxforce.errors import MaxforceError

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
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    return v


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


def read(path, scene) -> tuple[int, dict, list]:
    """``(stages done, engine state, [(stage, record, Contacts or None), ...])`` from the
    checkpoint at ``path``, after checking that it is one, of a version this code reads,
    written for ``scene`` (same hash); else :class:`CheckpointError`."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["__meta__"]))
            if not isinstance(meta, dict):
                raise CheckpointError(f"checkpoint {path} is damaged: the header is not a JSON object; delete it to start the run afresh", path=path, reason="damaged")
            if meta.get("format") != FORMAT or not isinstance(meta.get("version"), int) or meta["version"] > VERSION:
                raise CheckpointError(
                    f"checkpoint {path}: format {meta.get('format')!r} version {meta.get('version')!r}; this "
                    f"maxforce reads {FORMAT!r} up to version {VERSION}; delete it or resume with the code that "
                    "wrote it", path=path, reason="format", expected=f"{FORMAT}/{VERSION}",
                    found=f"{meta.get('format')}/{meta.get('version')}")
            want = scene_hash(scene)
            if meta.get("scene_hash") != want:
                raise CheckpointError(
                    f"checkpoint {path} belongs to another scene or seed (scene hash {str(meta.get('scene_hash'))[:12]}, "
                    f"this scene {want[:12]}); delete it or use another path", path=path, reason="scene",
                    expected=want, found=meta.get("scene_hash"))
            state = dict(meta["engine"])
            for name in z.files:
                if name.startswith("engine."):
                    state[name[7:]] = z[name]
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
    except (OSError, ValueError, EOFError, KeyError, TypeError, zipfile.BadZipFile, json.JSONDecodeError,
            MaxforceError) as e:
        raise CheckpointError(f"checkpoint {path} is damaged or not a maxforce checkpoint ({type(e).__name__}: "
                              f"{e}); delete it to start the run afresh", path=path, reason="damaged") from e
    if not 0 <= done <= len(scene.stages()) or len(out) != done:
        raise CheckpointError(f"checkpoint {path} is damaged: {done} stages done, {len(out)} recorded, the scene "
                              f"has {len(scene.stages())}; delete it", path=path, reason="damaged")
    return done, state, out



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
