"""The stability suite's hard cases at 2 and 3 ranks: the fronts colliding across strip edges and
the wave breaking on the beach run through with the volume kept and the step within a factor 100
of the first, and end as the 1-rank run does (the same physical checks)."""
import numpy as np
import pytest
from mpi4py import MPI

from parsw.simulation import Simulation
from tests.stability.test_hard_cases import COLLIDE, SOLITARY_BEACH, text_case

pytestmark = pytest.mark.mpi(min_size=2)


@pytest.mark.parametrize("text", [COLLIDE, SOLITARY_BEACH], ids=["colliding_fronts", "beach"])
def test_hard_cases_run_through_on_strips(text):
    comm = MPI.COMM_WORLD
    case = text_case(text)
    # equal-width strips: the count-balanced ones would split the 100 m reservoir into strips
    # narrower than its ghost layer (refused, rightly, at this resolution)
    x0, x1 = case.domain.x
    sim = Simulation(case, comm=comm.Dup(), edges=np.linspace(x0, x1, comm.Get_size() + 1))
    v0 = sim.total("volume")
    steps = []
    sim.run(hooks=[lambda s, dt: steps.append(s.time_step())])
    assert abs(sim.total("volume") / v0 - 1.0) < 1e-13
    assert min(steps) > 0.01 * steps[0]
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run()
    assert sim.step == ser.step
    x_par = sim.domain.max(float(sim.state.x.max()) if sim.state.n else -np.inf)
    assert x_par == pytest.approx(float(ser.state.x.max()), abs=1e-6)
