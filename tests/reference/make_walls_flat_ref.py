"""Writes tests/reference/walls_flat_regression.npz: two small flat-wall scenes (servo and strain
drive, N = 60, mu = 0.3, every measurement) run by the driver *before* walls made of particles
were added (commit 919704e), for tests/test_driver_walls.py's bit-identity regression.

    python tests/reference/make_walls_flat_ref.py OUT.npz     # run on that commit
"""
import sys

import numpy as np

import maxforce
from maxforce import scenes

MEASURE = ["forces", "stress", "walls", "slips"]


def reference_scenes():
    servo = scenes.default(packing={"n": 60}, physics={"mu": 0.3},
                           protocol={"compress": [5.0], "decompress": [2.0]}, measure=MEASURE)
    strain = scenes.default(packing={"n": 60}, physics={"mu": 0.3},
                            protocol={"compress": [5.0], "decompress": [2.0], "drive": "strain",
                                      "strain_step": 2e-3}, measure=MEASURE)
    return {"servo": servo, "strain": strain}


#: the per-stage fields kept
FIELDS = ("pressure_walls", "pressure_stress", "steps", "slips", "wall_slips", "phi", "height")


def arrays(name, run) -> dict:
    out = {}
    for k, s in enumerate(run.snapshots):
        for col in ("fn", "ft", "i", "j", "branch"):
            out[f"{name}_{k}_{col}"] = getattr(s, col)
    for f in FIELDS:
        out[f"{name}_stage_{f}"] = np.asarray(run.stages[f], float)
    return out


if __name__ == "__main__":
    out = {}
    for name, sc in reference_scenes().items():
        out.update(arrays(name, maxforce.simulate(sc)))
    np.savez_compressed(sys.argv[1], **out)
