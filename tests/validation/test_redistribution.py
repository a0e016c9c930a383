"""Periodic redistribution (parsw/redistribution.py, physics.md 8): still water stays still
through it, volume is exact to round-off and momentum is kept, and a dam break redistributed
mid-run stays close to Ritter's solution (closer than without, in 2D with the circular kernel).
Bounds: this resolution's own errors with headroom."""
import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.scenes.dam_break import l1 as dam_break_l1
from parsw.simulation import Simulation
from tests.conftest import CASES


def load(name, **sets):
    return config.with_overrides(config.load(CASES / name), [f"{k}={v}" for k, v in sets.items()])


@pytest.mark.parametrize("name,sets", [
    ("lake_bump_1d.toml", {"particles.spacing": 0.02}),
    ("lake_bump_2d.toml", {"particles.spacing": 0.1}),
    ("island_lake.toml", {"particles.spacing": 0.5}),
])
def test_still_lake_stays_still_through_redistribution(name, sets):
    case = load(name, **sets, **{"redistribution.every": 10})
    sim = Simulation(case, comm=MPI.COMM_SELF.Dup())
    v0, n0 = sim.total("volume"), sim.count()
    vmax = 0.0
    for _ in range(1000):
        sim.advance(sim.time_step())
        vmax = max(vmax, float(np.max(np.hypot(sim.state.vx, sim.state.vy))))
    p = sim.state
    eta = p.depth + sim.physics.bed_at(p.x, p.y)
    assert sim.redistribution.count == 100
    assert sim.count() == n0                          # the same wet nodes, shoreline included
    assert vmax < 1e-10
    assert np.max(np.abs(eta - case.lake.eta)) < 1e-11
    assert abs(sim.total("volume") / v0 - 1.0) < 1e-14


def ritter(name, spacing, **sets):
    case = load(name, **{"particles.spacing": spacing}, **sets)
    sim = Simulation(case, comm=MPI.COMM_SELF.Dup())
    v0 = sim.total("volume")
    sim.run()
    l1h, _, _ = dam_break_l1(case, sim.gather(), sim.t)
    return sim, l1h, sim.total("volume") / v0 - 1.0


CIRCULAR = {"numerics.kernel_shape": "circular"}


def test_dam_break_2d_redistributed_mid_run_is_near_ritter():
    # circular kernel, dx 10: the particle columns part at the thin front without redistribution
    _, plain, _ = ritter("dambreak_2d.toml", 10.0, **CIRCULAR, **{"redistribution.every": 0})
    sim, redist, dv = ritter("dambreak_2d.toml", 10.0, **CIRCULAR, **{"redistribution.every": 20})
    assert sim.redistribution.count >= 2
    assert redist < 0.007
    assert redist < 0.5 * plain
    assert abs(dv) < 1e-14                # volume exact to round-off


def test_dam_break_1d_redistributed_mid_run_is_near_ritter():
    sim, redist, dv = ritter("dambreak_1d.toml", 4.0, **{"redistribution.every": 50})
    assert sim.redistribution.count >= 2
    assert redist < 0.0024
    assert abs(dv) < 1e-14


def test_disorder_trigger_redistributes_the_parting_cloud():
    case = load("dambreak_2d.toml", **{"particles.spacing": 10.0}, **CIRCULAR,
                **{"redistribution.every": 0})
    sim = Simulation(case, comm=MPI.COMM_SELF.Dup())
    d0 = sim.redistribution.disorder(sim.state)
    sim.run(t_end=20.0)
    d1 = sim.redistribution.disorder(sim.state)
    assert d0 < 0.01 and d1 > 0.04          # ordered on the lattice, disordered by t = 20 s
    sim2, l1h, _ = ritter("dambreak_2d.toml", 10.0, **CIRCULAR, **{"redistribution.every": 0,
                                                                   "redistribution.disorder": 0.02})
    assert sim2.redistribution.count >= 1
    assert l1h < 0.008


def test_redistribution_keeps_volume_and_momentum_exactly():
    case = load("dambreak_2d.toml", **{"particles.spacing": 10.0, "redistribution.every": 0})
    sim = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(t_end=10.0)
    p = sim.state
    new = sim.redistribution(p)
    assert new.n > p.n                       # the spread water gets more lattice nodes
    assert abs(new.volume.sum() / p.volume.sum() - 1.0) < 1e-14
    for a, b in ((new.vx, p.vx), (new.vy, p.vy)):
        assert abs((new.volume * a).sum() - (p.volume * b).sum()) < 1e-12 * (p.volume * np.abs(p.vx)).sum()
    assert np.array_equal(new.gid, np.arange(new.n))
    assert np.all(new.mxx == 1.0) and np.all(new.mxy == 0.0)


def test_water_that_left_through_an_open_side_is_not_put_back():
    """Ritter's front runs out through an open x_hi; redistribution remaps the water inside the
    domain only (before, all of it went back onto the domain's lattice: 5.9 m^2 stayed out of
    the 100 m^2 that left)."""
    from tests.conftest import CASES
    case = config.with_overrides(config.load(CASES / "dambreak_1d.toml"),
                                 ["domain.x_hi=\"open\"", "particles.spacing=10.0",
                                  "redistribution.every=10", "run.t_end=80.0"])
    sim = Simulation(case)
    x1 = case.domain.x[1]
    v0 = sim.total("volume")
    outside = []
    sim.run(hooks=[lambda s, dt: outside.append(float(s.state.volume[s.state.x > x1].sum()))])
    assert sim.redistribution.count >= 10
    assert outside[-1] > 0.01 * v0                       # water did leave
    assert np.all(np.diff(outside) >= -1e-9 * v0)        # and none came back
    assert sim.total("volume") == pytest.approx(v0, rel=1e-13)
