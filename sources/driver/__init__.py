"""The ``pymunk`` force source: a frictional-compression driver for :class:`maxforce.Scene`.

Reached through the registry, never imported by the core::

    maxforce.load("pymunk", scene)        # one Contacts per read-out stage
    maxforce.simulate(scene)              # the full Run (stages, slips, snapshots)
    maxforce.simulate_ensemble(scene, 10) # independent packings on any executor
    scene.to_liggghts("deck/")            # an equivalent LIGGGHTS 3.8 input deck

Two contact models (``scene.physics.contact``): ``"hertz-mindlin"`` (the source paper's
model, :mod:`.hertz`) and ``"rigid"`` (pymunk's impulse solver, :mod:`.rigid`).
"""
from __future__ import annotations

from maxforce.errors import MaxforceError

__all__ = ["description", "iter_load", "simulate", "write_liggghts"]

description = "pymunk driver: 2D frictional compression/decompression of a Scene (hertz-mindlin or rigid contacts)"


def _scene(spec):
    from maxforce.scene import Scene
    if isinstance(spec, Scene):
        return spec
    if isinstance(spec, dict):
        return Scene.from_dict(spec)
    if isinstance(spec, str) or hasattr(spec, "__fspath__"):
        return Scene.from_toml(spec)
    raise MaxforceError(f"the pymunk source needs a Scene, a scene mapping or a TOML path; got {type(spec).__name__}")


def iter_load(spec, *, progress: bool = False, checkpoint=None, **options):
    """Run the scene ``spec`` and yield one ``Contacts`` per read-out stage, as each becomes static."""
    if options:
        raise MaxforceError(f"unknown option(s) for the pymunk source: {', '.join(sorted(options))}; "
                            "set physics and accuracy in the Scene")
    from .protocol import iter_stages
    for _k, _rec, snap in iter_stages(_scene(spec), progress=progress, checkpoint=checkpoint):
        if snap is not None:
            yield snap


def simulate(scene, *, progress: bool = False, checkpoint=None):
    """Run ``scene`` through its protocol and return a :class:`maxforce.ensemble.Run`."""
    from .protocol import simulate as _sim
    return _sim(_scene(scene), progress=progress, checkpoint=checkpoint)


def write_liggghts(scene, directory, **options):
    """Write an equivalent LIGGGHTS 3.8 input deck; see :mod:`.liggghts_deck`."""
    from .liggghts_deck import write_deck
    return write_deck(_scene(scene), directory, **options)
