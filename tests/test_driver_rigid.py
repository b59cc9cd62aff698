"""The rigid driver (pymunk's impulse solver): exact forces at a static state."""
from __future__ import annotations

import numpy as np
import pytest

import maxforce
from maxforce import scenes


@pytest.fixture(scope="module")
def rigid_run():
    return maxforce.simulate(scenes.rigid(packing={"n": 150}, protocol={"compress": [4.0]}))


def test_rigid_static_state_is_exact(rigid_run):
    run = rigid_run
    assert run.stages["static"].all()
    assert run.stages["residual"][0] < 1e-8                  # force balance from the impulses
    c = run.snapshots[0]
    assert len(c) > 150 and c.wall.any()
    assert np.all(c.fn >= 0)                                  # impulses only push
    # Coulomb clamp exact (pymunk friction = product of sqrt(mu) per shape)
    assert np.all(c.ft <= c.mu_contact * c.fn * (1 + 1e-9))
    # contact stress tensor (wall contacts included) equals the wall pressure
    assert c.pressure == pytest.approx(run.stages["pressure_walls"][0], rel=1e-5)
    assert run.stages["pressure_walls"][0] == pytest.approx(4.0, rel=run.scene.accuracy.pressure_tol)
    # independent force balance from the table
    f = np.zeros((150, 2))
    np.add.at(f, c.j[~c.wall], c.force[~c.wall])
    np.add.at(f, c.i, -c.force)
    assert np.sqrt(np.mean(np.sum(f ** 2, 1))) / c.fn.mean() < 1e-8
    # some contacts are fully mobilised at mu = 0.1, none beyond
    assert 0 < c.sliding.mean() < 0.9


def test_rigid_has_no_slip_accounting_or_history(rigid_run):
    eff = rigid_run.scene.effects
    assert "tangential_history" not in eff and "slip_accounting" not in eff
    assert rigid_run.events is None and rigid_run.stages["slips"][0] == -1
