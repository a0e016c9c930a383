"""Well-balancing (still water over an uneven bed stays still): the lake at rest over a
bump (physics.md 9f) in 1D and 2D and around the conical island keeps max |v| below 1e-10 m/s
(the aim was 1e-6) and the surface at its level over 10,000 steps; the plain scheme
(bed.well_balanced = false) does not, which is why the correction exists."""
import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.simulation import Simulation
from tests.conftest import CASES

BOUND_V = 1e-10      # m/s
BOUND_ETA = 1e-11    # m


def run_lake(name, steps, **sets):
    case = config.with_overrides(config.load(CASES / name), [f"{k}={v}" for k, v in sets.items()])
    sim = Simulation(case, comm=MPI.COMM_SELF)
    vmax = 0.0
    for _ in range(steps):
        sim.advance(sim.time_step())
        vmax = max(vmax, float(np.max(np.hypot(sim.state.vx, sim.state.vy))))
    p = sim.state
    eta = p.depth + sim.physics.bed_at(p.x, p.y)
    return sim, vmax, float(np.max(np.abs(eta - case.lake.eta)))


@pytest.mark.slow      # 4-6 s each (10,000 steps): skipped by the quick run, -m "not slow"
@pytest.mark.parametrize("name,sets", [
    ("lake_bump_1d.toml", {"particles.spacing": 0.02}),
    ("lake_bump_2d.toml", {"particles.spacing": 0.1}),
    ("island_lake.toml", {"particles.spacing": 0.5}),
    # the conservative variational form with the residual correction: exact and stable in 1D
    ("lake_bump_1d.toml", {"particles.spacing": 0.02, "numerics.momentum": "variational"}),
])
def test_still_water_stays_still_for_10000_steps(name, sets):
    sim, vmax, deta = run_lake(name, 10_000, **sets)
    assert sim.step == 10_000
    assert vmax < BOUND_V, vmax
    assert deta < BOUND_ETA, deta
    assert sim.beta_max < 0.1 * sim.case.lake.eta    # bed correction: small, O(dx^2) but at shores
    if sim.physics.form.residual_balance:                   # residual force of the conservative form
        assert sim.residual_max < 0.5 * sim.case.numerics.gravity


def test_plain_scheme_is_not_well_balanced():
    _, vmax, deta = run_lake("lake_bump_1d.toml", 500, **{"particles.spacing": 0.02,
                                                           "numerics.momentum": "variational",
                                                           "bed.well_balanced": "false"})
    assert vmax > 1e-5      # spurious currents of order dx^2 b'' (1e-3 m/s at dx = 0.01)
