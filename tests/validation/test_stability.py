"""Hard cases that break fragile time steps, kernels and viscosities: a thin front slamming into
walls. The exact solutions bound the speed by the dry-bed front speed 2 sqrt(g h0) (the Riemann
invariant u + 2c never exceeds 2 c0); SPH particles at a thin front overshoot it a little, and a
particle pair clumping at a wall (the failure these tests catch) runs at 10-1000 times it with a
diverging depth. With the defaults (leapfrog at CFL 0.5, cubic spline, compression switch) the
bounds below hold with headroom; CFL 0.7 or the Wendland kernel fail the first or the second case."""
import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.simulation import Simulation
from tests.conftest import CASES


def run_extremes(case, t_end):
    sim = Simulation(case, comm=MPI.COMM_SELF.Dup())
    vmax = hmax = 0.0
    while sim.t < t_end * (1 - 1e-12) and sim.step < 5000:
        sim.advance(min(sim.time_step(), t_end - sim.t))
        vmax = max(vmax, float(np.hypot(sim.state.vx, sim.state.vy).max()))
        hmax = max(hmax, float(sim.state.depth.max()))
    return sim, vmax, hmax


@pytest.mark.parametrize("dx", [0.04, 0.025])
def test_column_slamming_into_the_corners_of_a_box(dx):
    # the 1 m column of cases/column_2d.toml released in a closed 4 m x 2 m box, 3 s: the front
    # hits the near walls and corners as a thin sheet, then sloshes
    raw = config.load(CASES / "column_2d.toml").as_dict()
    raw["particles"]["spacing"] = dx
    raw["domain"].update(x=[-3.0, 1.0], y=[-1.0, 1.0])
    sim, vmax, hmax = run_extremes(config.from_dict(raw, "box.toml"), 3.0)
    assert sim.t == pytest.approx(3.0)
    front = 2.0 * np.sqrt(9.81 * 1.0)
    assert vmax < front, vmax
    assert hmax < 1.2, hmax


def test_dam_break_front_hitting_the_end_wall():
    # cases/dambreak_2d.toml at dx 10 run to 150 s: the front reaches the wall at x = 2000 m near
    # t = 50 s and reflects as a bore
    case = config.with_overrides(config.load(CASES / "dambreak_2d.toml"), ["particles.spacing=10.0"])
    sim, vmax, hmax = run_extremes(case, 150.0)
    front = 2.0 * np.sqrt(9.81 * 10.0)
    assert vmax < 1.25 * front, vmax
    assert hmax < 10.5, hmax             # the reservoir, never higher
