"""The source paper's numbers, in one place: its fitted multipliers (simulations and
experiments), its pressures and protocol, its system.

V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source file carries no arXiv id); figure
and section names are the paper's. Every other module reads these names (the claims,
the protocol, the report); nothing here is computed.
"""
from __future__ import annotations

__all__ = [
    "SIMULATION_TABLE",
    "PAPER_TABLE",
    "EXPERIMENT_TABLE",
    "SIMULATION_MU",
    "SIMULATION_N",
    "SIMULATION_LEGS",
    "SIMULATION_BOX",
    "DIAMETERS",
    "SLIP_RESET",
    "TOP_PRESSURE",
    "P_MAX",
    "LOADING",
    "UNLOADING",
    "PAPER_PRESSURES",
    "SLIP_LEG_STEPS",
    "SLIP_LEG_P_MIN",
    "UNDERSHOOT_RTOL",
]

#: The paper's fitted marginal multipliers ``(la, lb)`` of its simulations (mu = 0.1), by
#: pressure: Figs. comsim1 (normal) and comsim2 (tangential) at 83.5 and 20, Fig. low at 0.27.
#: Printed to two digits, and not unit-mean fits (docs/marginal.md).
SIMULATION_TABLE = {
    83.5: {"normal": (-0.99, 0.69), "tangential": (0.65, 0.10)},
    20.0: {"normal": (-0.44, 0.48), "tangential": (0.96, 0.01)},
    0.27: {"normal": (0.1, 0.28), "tangential": (0.97, 0.01)},
}
#: The name every module used before: the simulation table.
PAPER_TABLE = SIMULATION_TABLE

#: The paper's fitted multipliers of its photoelastic experiments, by ``(mu, P in N/m)``:
#: Figs. comexp1 (normal) and comexp2 (tangential); upper panels mu = 0.4 at 76 N/m,
#: lower panels mu = 0.27 at 20 N/m. ``maxforce.compare.paper_truths`` uses the upper normal fit.
EXPERIMENT_TABLE = {
    (0.4, 76.0): {"normal": (-0.65, 0.58), "tangential": (0.64, 0.11)},
    (0.27, 20.0): {"normal": (-1.32, 0.87), "tangential": (-2.81, 1.54)},
}

#: The simulations' friction coefficient, disk count, legs averaged for Fig. result, box
#: (x, y, z in small diameters), disk diameters and the slip reset ``Ft = 0.8 mu Fn``
#: ("Numerical Simulations").
SIMULATION_MU = 0.1
SIMULATION_N = 4000
SIMULATION_LEGS = 10
SIMULATION_BOX = (57.0, 102.0, 1.4)
DIAMETERS = (1.0, 1.4)
SLIP_RESET = 0.8

#: The top pressure (Figs. sim1, comsim1: the highest state) and the average maximal
#: pressure of the decompression legs (Fig. result: ``P_max = 35.4``).
TOP_PRESSURE = 83.5
P_MAX = 35.4
#: The compression stages below the top (ascending) and the decompression stages
#: (descending: Figs. comsim1, comsim2, probslip, low, result) of maxforce.paper's protocol.
LOADING = (20.0, 35.4)
UNLOADING = (35.4, 20.0, 5.0, 1.0, 0.27)
#: Every pressure of the paper's simulations, ascending.
PAPER_PRESSURES = tuple(sorted({TOP_PRESSURE, *LOADING, *UNLOADING}))

#: Not the paper's (it plots N_s from P_max = 35.4 toward 0 without listing its stages): the
#: slip-count legs of maxforce.paper (:func:`~maxforce.paper.protocol.slip_leg_scene`) load to
#: P_MAX and decompress in this many geometric steps down to SLIP_LEG_P_MIN (the paper's lowest
#: pressure, Fig. low), at least the 8 stages below P_max that the N_s criterion needs.
SLIP_LEG_STEPS = 10
SLIP_LEG_P_MIN = 0.27

#: Not the paper's: the rule (the demo's, ``maxforce.cli.POOL_RTOL``) by which a snapshot
#: that ended more than this (relative) from its stage's target (an undershoot) is another
#: state and is left out of that pressure's pool.
UNDERSHOOT_RTOL = 0.05
