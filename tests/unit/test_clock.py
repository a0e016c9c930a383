"""The per-phase clock: exclusive time (a phase opened inside another is not booked twice), and
a run's phases accounting for its wall time."""
import time

from parsw import config
from parsw.clock import PhaseClock
from parsw.simulation import Simulation
from tests.conftest import CASES


def test_time_goes_to_the_innermost_phase_once():
    c = PhaseClock()
    t0 = time.perf_counter()
    with c("outer"):
        time.sleep(0.02)
        with c("inner"):
            time.sleep(0.03)
        with c("inner"):
            time.sleep(0.01)
    wall = time.perf_counter() - t0
    assert c.calls == {"outer": 1, "inner": 2}
    assert 0.035 < c.totals["inner"] < 0.035 + 0.03
    assert 0.015 < c.totals["outer"] < 0.015 + 0.03
    assert abs(c.total() - wall) < 1e-3          # nothing booked twice, nothing lost
    before = c.snapshot()
    with c("inner"):
        time.sleep(0.005)
    assert set(c.since(before)) == {"inner"}


def test_a_runs_phases_add_up_to_its_wall_time():
    case = config.load(CASES / "dambreak_2d.toml").replace("particles", spacing=4.0)
    sim = Simulation(case)
    sim.run(max_steps=2)                           # (compiles)
    before, w0 = sim.domain.clock.snapshot(), sim.wall
    sim.run(max_steps=8)
    d, wall = sim.domain.clock.since(before), sim.wall - w0
    assert {"depth", "forces", "ghosts", "integrator", "time_step"} <= set(d)
    assert abs(sum(d.values()) - wall) < 0.05 * wall
    assert d.get("other", 0.0) < 0.2 * wall       # the phases name where the time goes
