"""Interior obstacles in a flow: an obstacle edge along a wall line acts exactly as the domain
wall, and a dam break against a rotated building (cases/building_2d.toml, coarse) never puts a
particle inside it (with and without redistribution), piles up to the stagnation head on its
upstream face and leaves a dry wake."""
import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.obstacles import Obstacles
from parsw.sampling import interpolate
from parsw.simulation import Simulation
from tests.conftest import CASES


def test_an_obstacle_edge_acts_as_the_domain_wall():
    # a column in a walled basin; then the x_hi wall replaced by a thick block whose face is
    # the same line (x = 1): the same ghosts, the same run to round-off
    raw = config.load(CASES / "column_2d.toml").as_dict()
    raw["particles"]["spacing"] = 0.05
    raw["domain"].update(x=[-3.0, 1.0], y=[-1.0, 1.0])
    wall = config.from_dict(raw, "wall.toml")
    raw["domain"].update(x=[-3.0, 1.5], x_hi="open")
    raw["obstacles"] = {"block": [[1.0, -5.0], [5.0, -5.0], [5.0, 5.0], [1.0, 5.0]]}
    block = config.from_dict(raw, "block.toml")
    a = Simulation(wall, comm=MPI.COMM_SELF.Dup())
    b = Simulation(block, comm=MPI.COMM_SELF.Dup())
    assert a.count() == b.count()
    for _ in range(150):
        a.advance(a.time_step())
        b.advance(b.time_step())
    ga, gb = a.gather(), b.gather()
    assert ga["x"].max() > 0.9                    # the water reached the wall
    for k in ("x", "y", "vx", "vy", "depth"):      # round-off (ghost order), grown over 150 steps
        assert np.max(np.abs(ga[k] - gb[k])) < 1e-9, k     # measured 3.6e-10


def run_building(*sets):
    case = config.with_overrides(config.load(CASES / "building_2d.toml"),
                                 ["particles.spacing=0.1", *sets])
    sim = Simulation(case, comm=MPI.COMM_SELF.Dup())
    ob = Obstacles(dict(case.obstacles))
    v0 = sim.total("volume")
    closest = np.inf
    while sim.t < 2.5:
        sim.advance(sim.time_step())
        p = sim.state
        _, dist, _ = ob.nearest_edge(p.x, p.y)
        closest = min(closest, float(np.min(np.where(ob.inside(p.x, p.y), -1.0, dist))))
    return case, sim, closest, sim.total("volume") / v0 - 1.0


@pytest.fixture(scope="module")
def building():
    # the plain scheme: circular kernel, no redistribution
    return run_building("numerics.kernel_shape=circular", "redistribution.every=0")


def test_no_particle_enters_the_building(building):
    case, sim, closest, dv = building
    assert closest >= 0.25 * case.particles.spacing - 1e-12      # measured 0.028 (gap 0.025)
    assert abs(dv) < 1e-14


def test_no_particle_enters_the_building_with_redistribution():
    # the case as shipped (elliptic kernel, redistributed every 20 steps): no lattice node of a
    # redistribution lies inside the building or within the wall gap of its slanted edges
    case, sim, closest, dv = run_building()
    assert sim.redistribution.count >= 8                         # 9 in 2.5 s
    assert closest >= 0.25 * case.particles.spacing - 1e-12      # measured 0.02503
    assert abs(dv) < 1e-14


def test_bow_wave_reaches_the_stagnation_head_and_the_wake_is_dry(building):
    case, sim, _, _ = building
    g = case.numerics.gravity
    px = np.array([10.0, 10.0, 11.5, 11.5])
    py = np.array([1.8, 0.3, 1.8, 0.6])                       # front face, beside; wake, beside
    h, u, v = interpolate(case, sim.state, px, py)
    head = h[1] + (u[1] ** 2 + v[1] ** 2) / (2 * g)
    assert h[0] == pytest.approx(head, rel=0.15)              # measured 0.277 vs head 0.293 m
    assert h[2] < 0.2 * h[3]                                  # measured 0.006 vs 0.095 m
