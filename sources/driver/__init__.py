"""The ``driver`` force source: frictional compression / decompression of a :class:`maxforce.Scene`.

A scene driver in the sense of :class:`maxforce.registry.Driver`, reached through the
registry and never imported by the core::

    maxforce.load("driver", scene)         # one Contacts per read-out stage
    maxforce.simulate(scene)               # the full Run (stages, slips, snapshots)
    maxforce.simulate_ensemble(scene, 10)  # independent packings on any executor
    scene.to_liggghts("deck/")             # an equivalent LIGGGHTS 3.8 input deck (write_deck)

Which engine does what (``scene.physics.contact`` chooses):

* ``"hertz-mindlin"``: the contact model of V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force Distributions in Frictional Granular Media"
  (Eqs. (6)-(13)), in :mod:`.hertz`, a soft-sphere DEM engine of
  its own compiled with numba (:mod:`._hertz_kernel`); it does not use pymunk.
* ``"rigid"``: :mod:`.rigid`, pymunk's rigid-body impulse solver.

:mod:`.protocol` runs the stages (relax to static, read out) on either engine, under the
force servo or the strain drive (``protocol.drive``), :mod:`.static` holds the one stopping
rule of both engines, :mod:`.measures` the dimensionless state every snapshot records,
:mod:`.packing` builds the initial packing, :mod:`.liggghts_deck` writes the LIGGGHTS deck.
The registry name ``"pymunk"`` is an alias of ``"driver"`` (with a ``DeprecationWarning``).
"""
from __future__ import annotations

from maxforce.errors import ArgumentError

__all__ = ["description", "iter_load", "simulate", "write_deck"]

description = ("scene driver: 2D frictional compression/decompression of a Scene "
               "(hertz-mindlin: numba DEM engine; rigid: pymunk)")


def _scene(spec):
    from maxforce.scene import Scene
    if isinstance(spec, Scene):
        return spec
    if isinstance(spec, dict):
        return Scene.from_dict(spec)
    if isinstance(spec, str) or hasattr(spec, "__fspath__"):
        return Scene.from_toml(spec)
    raise ArgumentError("load", "spec", type(spec).__name__, "a Scene, a scene mapping or a TOML path",
                        message=f"the driver source needs a Scene, a scene mapping or a TOML path; got {type(spec).__name__}")


def iter_load(spec, *, progress: bool = False, checkpoint=None, **options):
    """Run the scene ``spec`` and yield one ``Contacts`` per read-out stage, as each becomes static."""
    if options:
        raise ArgumentError("load", "options", sorted(options), "no options besides the driver's own",
                            message=f"unknown option(s) for the driver source: {', '.join(sorted(options))}; "
                                    "set physics and accuracy in the Scene")
    from .protocol import iter_stages
    for _k, _rec, snap in iter_stages(_scene(spec), progress=progress, checkpoint=checkpoint):
        if snap is not None:
            yield snap


def simulate(scene, *, progress: bool = False, checkpoint=None):
    """Run ``scene`` through its protocol and return a :class:`maxforce.ensemble.Run`.

    The result is the core's ``Run``: a driver depends on the core (it builds ``Contacts``
    too), the core never on a driver, so importing ``Run`` here keeps the dependency one way.
    """
    from .protocol import simulate as _sim
    return _sim(_scene(scene), progress=progress, checkpoint=checkpoint)


def write_deck(scene, directory, **options):
    """Write an equivalent LIGGGHTS 3.8 input deck; see :mod:`.liggghts_deck`."""
    from .liggghts_deck import write_deck as _write
    return _write(_scene(scene), directory, **options)


write_liggghts = write_deck  # alias of write_deck
