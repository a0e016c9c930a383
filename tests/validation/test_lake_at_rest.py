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
    # the eta-gradient form (a wave running up over a bed)
    ("lake_bump_1d.toml", {"particles.spacing": 0.02, "numerics.momentum": "eta_gradient"}),
    # the eta form with pair mean depths alone (the hybrid default's rest state)
    ("lake_bump_1d.toml", {"particles.spacing": 0.02, "numerics.momentum": "eta_mean"}),
    ("lake_bump_2d.toml", {"particles.spacing": 0.1, "numerics.momentum": "eta_mean"}),
    ("island_lake.toml", {"particles.spacing": 0.5, "numerics.momentum": "eta_mean"}),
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


@pytest.mark.slow      # 4000 steps each, ~5 s
@pytest.mark.parametrize("name,sets,settled", [
    ("lake_bump_1d.toml", {"particles.spacing": 0.02}, 3e-4),
    ("lake_bump_2d.toml", {"particles.spacing": 0.1}, 3e-5),
])
def test_a_perturbed_rest_state_settles_back(name, sets, settled):
    # not the nodes the correction rasters were built on: every position jittered by up to 1 %
    # of the spacing, so the surface starts off level (by millimetres). Still water must not feed
    # on the perturbation: over 4000 steps the speed falls from its first peak to below
    # `settled` and the surface comes back to its level within 1e-4 m
    case = config.with_overrides(config.load(CASES / name), [f"{k}={v}" for k, v in sets.items()])
    sim = Simulation(case, comm=MPI.COMM_SELF)
    rng = np.random.default_rng(0)
    p = sim.state
    dx = case.particles.spacing
    p.x = p.x + 0.01 * dx * rng.uniform(-1, 1, p.n)
    if case.case.dim == 2:
        p.y = p.y + 0.01 * dx * rng.uniform(-1, 1, p.n)
    sim.acc = sim.physics.evaluate(p)
    eta = p.depth + sim.physics.bed_at(p.x, p.y)
    assert np.max(np.abs(eta - case.lake.eta)) > 1e-3          # the perturbation is real
    peak = 0.0
    for _ in range(4000):
        sim.advance(sim.time_step())
        peak = max(peak, float(np.max(np.hypot(sim.state.vx, sim.state.vy))))
    q = sim.state
    assert peak > 1e-3
    assert np.max(np.hypot(q.vx, q.vy)) < settled
    assert np.max(np.abs(q.depth + sim.physics.bed_at(q.x, q.y) - case.lake.eta)) < 1e-4


@pytest.mark.parametrize("form", [None, "eta_gradient", "eta_mean"])
def test_still_water_over_a_dem_step_stays_still(tmp_path, form):
    # a 0.39 m cliff in a DEM under 1 m of water, the default momentum (the eta-gradient form
    # over a bed with still water): still to round-off after 5 s
    n = 100
    cells = " ".join("0" if (i + 0.5) * 0.1 < 5.0 else "0.39" for i in range(n))
    (tmp_path / "step.asc").write_text(f"ncols {n}\nnrows 1\nxllcorner 0\nyllcorner -0.05\n"
                                       f"cellsize 0.1\nNODATA_value -9999\n{cells}\n")
    path = tmp_path / "step.toml"
    path.write_text('[case]\ndim = 1\nscene = "lake"\n[domain]\nx = [0.0, 10.0]\n[lake]\n'
                    'eta = 1.0\n[bed]\ndem = "step.asc"\n[particles]\nspacing = 0.05\n[run]\n'
                    't_end = 5.0\n' + (f'[numerics]\nmomentum = "{form}"\n' if form else ""))
    case = config.load(path)
    assert case.numerics.momentum == (form or "hybrid")
    sim = Simulation(case, comm=MPI.COMM_SELF).run()
    assert sim.well_balancing["state"] == "on"
    assert np.max(np.abs(sim.state.vx)) < BOUND_V
