"""Interior obstacles in a flow: an obstacle edge along a wall line acts exactly as the domain
wall, and a dam break against a rotated building (cases/building_2d.toml, coarse) is kept out of
it by the building's mirror images (the push-out after each step is a backstop, measured before it
acts: rarely needed, shallow where it is), piles up to the stagnation head on its upstream face
and leaves a dry wake."""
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
        assert np.max(np.abs(ga[k] - gb[k])) < 1e-9, k


def run_building(*sets):
    """Run the building case to t = 2.5 s. Besides the volume change and the closest any particle
    came to the building after a step (push-out included), it records what the push-out found,
    through a spy on Obstacles.push_out: how often it ran, the smallest signed distance to the
    building before it acted (negative: inside), and how many particles it moved."""
    case = config.with_overrides(config.load(CASES / "building_2d.toml"),
                                 ["particles.spacing=0.1", *sets])
    seen = dict(calls=0, deepest=np.inf, moved=0)
    push_out = Obstacles.push_out

    def spy(self, x, y, vx, vy, gap):
        _, dist, _ = self.nearest_edge(x, y)
        if x.size:
            signed = np.where(self.inside(x, y), -dist, dist)
            seen["deepest"] = min(seen["deepest"], float(np.min(signed)))
        seen["calls"] += 1
        moved = push_out(self, x, y, vx, vy, gap)
        seen["moved"] += moved
        return moved

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Obstacles, "push_out", spy)
        sim = Simulation(case, comm=MPI.COMM_SELF.Dup())
        ob = Obstacles(dict(case.obstacles))
        v0 = sim.total("volume")
        closest = np.inf
        while sim.t < 2.5:
            sim.advance(sim.time_step())
            p = sim.state
            _, dist, _ = ob.nearest_edge(p.x, p.y)
            closest = min(closest, float(np.min(np.where(ob.inside(p.x, p.y), -1.0, dist))))
    assert seen["calls"] == sim.step              # the spy saw every step's push-out
    return case, sim, closest, sim.total("volume") / v0 - 1.0, seen


@pytest.fixture(scope="module")
def building():
    # the plain scheme: circular kernel, no redistribution
    return run_building("numerics.kernel_shape=circular", "redistribution.every=0")


def test_no_particle_enters_the_building(building):
    # The building's mirror images hold the water off: over the 92 steps the push-out had to move
    # 3 of the 3060 particles (measured; bound 4, ~30 % over), and the deepest any particle got
    # by itself was 0.014 m inside (0.14 dx; bound 0.018 m, ~30 % over). Then, after the
    # push-out, none is inside or closer than the gap (measured 0.0277 m, gap 0.025 m).
    case, sim, closest, dv, seen = building
    assert seen["moved"] <= 4, seen
    assert seen["deepest"] > -0.018, seen
    assert closest >= 0.25 * case.particles.spacing - 1e-12
    assert abs(dv) < 1e-14


def test_no_particle_enters_the_building_with_redistribution():
    # the case as shipped (elliptic kernel, redistributed every 20 steps): no particle ever ends
    # a step inside the building, before any push-out, and the push-out moves few particles
    # (bound 65), all from within the gap; no lattice node of a redistribution lies inside the
    # building or within the wall gap of its slanted edges (after the push-out)
    case, sim, closest, dv, seen = run_building()
    assert sim.redistribution.count >= 8
    assert seen["deepest"] > 0.0, seen
    assert seen["moved"] <= 65, seen
    assert closest >= 0.25 * case.particles.spacing - 1e-12
    assert abs(dv) < 1e-14


def test_bow_wave_reaches_the_stagnation_head_and_the_wake_is_dry(building):
    case, sim, _, _, _ = building
    g = case.numerics.gravity
    px = np.array([10.0, 10.0, 11.5, 11.5])
    py = np.array([1.8, 0.3, 1.8, 0.6])                       # front face, beside; wake, beside
    h, u, v = interpolate(case, sim.state, px, py)
    head = h[1] + (u[1] ** 2 + v[1] ** 2) / (2 * g)
    assert h[0] == pytest.approx(head, rel=0.15)
    assert h[2] < 0.2 * h[3]
