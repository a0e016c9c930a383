"""Rebalancing under MPI: a constant number of collectives whatever the rank count (one histogram
of the work and count along the strips), strips widened where a ghost layer outgrows one, and
ranks beyond the strips the domain has room for holding empty strips; N ranks equal 1 rank."""
import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.parallel.domain import Domain
from parsw.parallel.strips import owner_of
from parsw.simulation import Simulation
from tests.mpi.test_parallel import on_root
from tests.unit.test_rebalance import Counting

pytestmark = pytest.mark.mpi(min_size=2)

def _lopsided(rank, n=400):
    """Points piled up on rank 0's side, with a lopsided work."""
    rng = np.random.default_rng(11 + rank)
    x = np.concatenate([rng.normal(2.0, 0.3, n), rng.uniform(0.0, 100.0, n // 4)])
    return x, 1.0 + 4.0 * (x > 50.0)


@pytest.mark.parametrize("by", ["count", "work"])
def test_rebalancing_takes_a_constant_number_of_collectives(by):
    """Three Allreduces (the range, the histogram of counts and work, the edges' sub-bins) and
    the alltoall of the particles, at every rank count, by count or by work (it was one quantile
    search per edge: 12 (P - 1) + 2 collectives by count, 19 (P - 1) + 4 by work)."""
    comm = MPI.COMM_WORLD
    size = comm.Get_size()
    counting = Counting(comm.Dup())
    dom = Domain(np.concatenate([[-np.inf], 90.0 + np.arange(size - 1), [np.inf]]), comm=counting)
    x, w = _lopsided(comm.Get_rank())
    counting.calls.clear()
    out = dom.rebalance({"x": x, "w": w}, x, weights=w if by == "work" else None)
    assert counting.calls == {"Allreduce": 3, "alltoall": 1}, counting.calls
    assert np.all(owner_of(out["x"], dom.edges) == dom.rank)
    # every strip holds its share to within a sub-bin's (the points are spread on 1e5 of them)
    mine = float(out["w"].sum() if by == "work" else out["x"].size)
    shares = np.array(comm.allgather(mine))
    assert shares.max() / shares.mean() < 1.02, shares


def test_rebalancing_with_more_ranks_than_strips_leaves_empty_strips():
    """A walled 10 m channel with a 4 m ghost layer has room for 2 strips: at 3 and more ranks
    the others hold empty strips, own nothing, send no ghosts, and the particles still migrate
    between the strips that hold them."""
    from parsw.boundaries import Boundaries, Wall
    comm = MPI.COMM_WORLD
    size = comm.Get_size()
    bnd = Boundaries(Wall(0, 0, 0.0), Wall(0, 1, 10.0))
    dom = Domain(np.linspace(0.0, 10.0, size + 1), bnd, comm=comm.Dup())
    rng = np.random.default_rng(3 + comm.Get_rank())
    x = rng.uniform(0.0, 10.0, 50)
    out = dom.rebalance({"x": x}, x, min_width=4.0)
    widths = dom.strip_widths(dom.chain_edges, at_sides=True)
    assert dom.active.size == min(size, 2) and np.all(widths >= 4.0 - 1e-12), dom.edges
    assert list(dom.active) == ([0, size - 1] if size > 1 else [0])
    if dom.empty:
        assert out["x"].size == 0 and dom.left is None and dom.right is None
    assert comm.allreduce(out["x"].size) == 50 * size
    # ghosts across the one edge of the chain, none to or from the empty strips
    y = np.zeros(out["x"].size)
    plan, xl, _ = dom.ghost_plan(out["x"], y, 1.0, 0.0)
    lo, hi = dom.bounds()
    if not dom.empty:
        got = xl[plan.n_owned:plan.n_owned + plan.n_halo]
        assert got.size and np.all((got < lo) | (got >= hi))
    else:
        assert plan.n_halo == 0
    # a particle stepping across the edge goes to the strip beside in the chain
    edge = dom.edges[dom.active[-1]]
    moved = np.where(out["x"] < edge, np.minimum(out["x"] + 0.5, 9.99), out["x"])
    back = dom.migrate({"x": moved}, moved)
    assert np.all(owner_of(back["x"], dom.edges) == dom.rank)
    assert comm.allreduce(back["x"].size) == 50 * size


def _patch_case():
    """A dry walled basin 24 m long with a source in one corner: its first particles sit in a
    patch of 2 m, their thin sheet's supports reach 20 m after the first redistribution (the
    strips cut through the patch are far narrower; today's 2 ranks stopped at step 21 with a
    DecompositionError)."""
    raw = {"case": {"dim": 2, "scene": "lake", "name": "patch"},
           "domain": {"x": [0.0, 24.0], "y": [0.0, 8.0], "x_lo": "wall", "x_hi": "wall",
                      "y_sides": "wall"},
           "lake": {"eta": -1.0},
           "sources": {"spring": {"center": [1.5, 4.0], "radius": 1.0, "discharge": 0.5}},
           "particles": {"spacing": 0.5, "hsml_min_factor": 0.1},
           "numerics": {"kernel_shape": "elliptic"},
           "redistribution": {"every": 10},
           "parallel": {"axis": "x"}, "run": {"t_end": 1.0}}
    return config.from_dict(raw, "/tmp/patch.toml")


def test_water_in_one_narrow_patch_runs_on_widened_or_empty_strips():
    """The strips widen where the sheet's ghost layer outgrows them (the step done again on the
    new strips), down to a single strip holding all the water when the basin has room for no
    more; the run equals the 1-rank run."""
    comm = MPI.COMM_WORLD
    case = _patch_case()
    steps = 26
    par = Simulation(case, comm=comm.Dup()).run(max_steps=steps)
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(max_steps=steps)
    assert par.step == ser.step == steps and par.rebalances >= 2
    gp, gs = par.gather(), ser.gather()

    def check():
        assert np.array_equal(gp["gid"], gs["gid"]) and gs["gid"].size > 20
        assert float(gs["hsml"].max()) > 10.0            # the sheet's supports span the basin
        for k in ("x", "y", "vx", "vy", "depth", "hsml", "volume"):
            scale = max(1.0, float(np.max(np.abs(gs[k]))))
            assert float(np.max(np.abs(gp[k] - gs[k]))) / scale < 1e-10, k
    on_root(comm, check)
