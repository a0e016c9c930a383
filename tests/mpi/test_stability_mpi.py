"""The stability suite's hard cases at 2 and 3 ranks: every case of tests/stability runs through
on strips with the volume kept, the step within a factor 100 of the first and its own physical
check; the fronts colliding across strip edges and the wave breaking on the beach also end as the
1-rank run does."""
import numpy as np
import pytest
from mpi4py import MPI

from parsw.simulation import Simulation
from tests.stability.test_hard_cases import (COLLIDE, HARD, SOLITARY_BEACH, run, run_hard,
                                             text_case)

pytestmark = pytest.mark.mpi(min_size=2)


@pytest.mark.parametrize("name", [pytest.param(n, marks=m) for n, (_, m) in HARD.items()])
def test_every_hard_case_runs_through_on_strips(name, tmp_path):
    # the strips the run chooses (balanced by work, widened as the supports grow); tmp_path is
    # each rank's own (the DEM cases write their file on every rank)
    run_hard(name, tmp_path, MPI.COMM_WORLD)


@pytest.mark.parametrize("text", [COLLIDE, SOLITARY_BEACH], ids=["colliding_fronts", "beach"])
def test_hard_cases_run_through_on_strips(text):
    comm = MPI.COMM_WORLD
    case = text_case(text)
    # equal-width strips: the count-balanced ones would split the 100 m reservoir into strips
    # narrower than its ghost layer (refused, rightly, at this resolution)
    x0, x1 = case.domain.x
    sim = run(case, comm, edges=np.linspace(x0, x1, comm.Get_size() + 1))
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run()
    assert sim.step == ser.step
    x_par = sim.domain.max(float(sim.state.x.max()) if sim.state.n else -np.inf)
    assert x_par == pytest.approx(float(ser.state.x.max()), abs=1e-6)


def test_strips_widen_before_a_spreading_film_outgrows_them():
    # the colliding fronts from the count-balanced set-up: the reservoir's strips (50 m at 2
    # ranks) are outgrown by the ghost layer of the thin film as it spreads (52 m at t = 4.2 s):
    # the strips widen when the layer comes within 1/1.2 of one,
    # and the run ends as the 1-rank run does
    comm = MPI.COMM_WORLD
    if comm.Get_size() > 2:
        pytest.skip("a 400 m ring has room for two strips of this film's ghost layer")
    case = text_case(COLLIDE)
    sim = Simulation(case, comm=comm.Dup())
    first = sim.domain.strip_widths(sim.domain.edges).min()
    v0 = sim.total("volume")
    sim.run()
    assert abs(sim.total("volume") / v0 - 1.0) < 1e-13
    assert sim.rebalances >= 2
    assert sim.domain.strip_widths(sim.domain.edges).min() > first
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run()
    assert sim.step == ser.step
    x_par = sim.domain.max(float(sim.state.x.max()) if sim.state.n else -np.inf)
    assert x_par == pytest.approx(float(ser.state.x.max()), abs=1e-6)
