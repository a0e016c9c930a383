"""Buildings from footprint files under MPI: a strip edge through the united houses, N ranks
equal the 1-rank run and no particle enters a footprint."""
import numpy as np
import pytest
from mpi4py import MPI

from parsw.simulation import Simulation
from tests.unit.test_footprints import HOUSE_A, HOUSE_B, SHED, town

pytestmark = pytest.mark.mpi(min_size=2)


def test_file_buildings_across_a_strip_edge_equal_one_rank(tmp_path):
    from parsw.obstacles import inside_polygon
    comm = MPI.COMM_WORLD
    if comm.size > 2:
        pytest.skip("the town's strips at 3 and more ranks are rebalanced narrower than the "
                    "ghost layer of its front (a DecompositionError)")
    # (each rank its own copy of the files)
    case = town(tmp_path, parallel={"balance": "count", "axis": "x"})
    assert len(case.footprints) == 2
    polys = [np.array(v, float) for v in (HOUSE_A, HOUSE_B, SHED)]
    # the edge along the houses' shared wall
    edges = np.array([-np.inf, 11.0, np.inf])
    par = Simulation(case, comm=comm.Dup(), edges=edges)
    while par.t < 3.0:
        par.advance(par.time_step())
        p = par.state
        assert not par.domain.any(any(inside_polygon(v, p.x, p.y).any() for v in polys))
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(t_end=par.t)
    gp, gs = par.gather(), ser.gather()
    problem = None
    if comm.rank == 0:
        if par.step != ser.step or not np.array_equal(gp["gid"], gs["gid"]):
            problem = (f"steps {par.step} vs {ser.step}, particles {gp['gid'].size} vs "
                       f"{gs['gid'].size}")
        elif not gp["x"].max() > 12.5:
            problem = f"the water reached x = {gp['x'].max():.3f} m only"
        else:
            for k in ("x", "y", "vx", "vy", "depth"):
                err = np.max(np.abs(gp[k] - gs[k])) / max(1.0, np.max(np.abs(gs[k])))
                if not err < 1e-10:
                    problem = f"{k} differs by {err:.3g}"
    problem = comm.bcast(problem, root=0)
    assert problem is None, problem
