"""Parallel contract tests, run under `mpirun -n 2` (and 3): every ghost is right, migration keeps
each particle exactly once, and an N-rank run equals the 1-rank run."""
import copy

import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.images import Shift, Wall
from parsw.scenes import initial_particles
from parsw.simulation import Simulation, make_domain
from parsw.parallel.strips import balanced_edges, owner_of
from tests.conftest import CASES

pytestmark = pytest.mark.mpi(min_size=2)


def on_root(comm, check):
    """Run check() on rank 0 only and fail on every rank if it fails: no rank goes on alone into
    the collectives after it (that would hang the stage instead of failing one test)."""
    message = None
    if comm.Get_rank() == 0:
        try:
            check()
        except Exception as e:          # noqa: BLE001 - any failure, reported on every rank
            message = f"{type(e).__name__}: {e}"
    message = comm.bcast(message, root=0)
    assert message is None, message


SHAPE_FIELDS = ("x", "y", "vx", "vy", "depth", "hsml", "mxx", "mxy", "myy")


def same_particles(comm, gp, gs, tol, keys=SHAPE_FIELDS):
    """Collective: the gathered runs gp (N ranks) and gs (1 rank) hold the same ids and every
    field in keys equal to tol relative to max(1, its largest value) (checked on rank 0, failing
    on every rank)."""
    def check():
        assert np.array_equal(gp["gid"], gs["gid"])
        for k in keys:
            scale = max(1.0, float(np.max(np.abs(gs[k]))))
            err = float(np.max(np.abs(gp[k] - gs[k]))) / scale
            assert err < tol, (k, err)
    on_root(comm, check)


def small(name, **changes):
    case = config.load(CASES / name)
    for section, values in changes.items():
        case = case.replace(section, **values)
    return case


def test_every_ghost_is_right():
    comm = MPI.COMM_WORLD
    case = small("dambreak_2d.toml", particles=dict(spacing=10.0))
    allp = initial_particles(case)
    dom = make_domain(case, comm.Dup(), balanced_edges(allp.x, comm.Get_size()))
    mine = owner_of(allp.x, dom.edges) == dom.rank
    x, y, gid = allp.x[mine], allp.y[mine], allp.gid[mine]
    width = 40.0
    tag = np.full(x.size, dom.rank + 1.0)
    rng = np.random.default_rng(dom.rank)
    vx, vy = rng.normal(size=x.size), rng.normal(size=x.size)
    t = rng.normal(size=(x.size, 4))
    m = rng.normal(size=(x.size, 3))
    plan, xl, yl, tl, gl, ul, wl, tt, mm = dom.ghost_plan(
        x, y, width, 0.0, (tag, "s"), (gid.astype(float), "s"), (vx, "vx"), (vy, "vy"),
        (t, "t"), (m, "m"))
    n, nh = plan.n_owned, plan.n_halo
    assert n == x.size and np.all(tl[:n] == dom.rank + 1)
    halo = slice(n, n + nh)
    ghost_gid = gl[halo].astype(np.int64)
    # each halo ghost carries its owner's rank + 1 and its owner's position
    assert np.array_equal(tl[halo], owner_of(allp.x[ghost_gid], dom.edges) + 1.0)
    assert np.array_equal(xl[halo], allp.x[ghost_gid]) and np.array_equal(yl[halo], allp.y[ghost_gid])
    # and the halo is exactly the neighbours' particles within `width` of this strip (brute force)
    lo, hi = dom.edges[dom.rank], dom.edges[dom.rank + 1]
    owner = owner_of(allp.x, dom.edges)
    want = ((owner == dom.rank - 1) & (allp.x >= lo - width)) | ((owner == dom.rank + 1) & (allp.x < hi + width))
    assert sorted(ghost_gid) == sorted(allp.gid[want])
    # images: mirrored at the x walls (x -> 2 at - x, the normal velocity and the off-diagonals of
    # t and m reversed), shifted by the period across y (every field as its source); each image
    # a transformed local particle, written out here apart from parsw.images
    x0, x1 = case.domain.x
    y0, y1 = case.domain.y
    k = n + nh
    walls = 0
    for image, src in plan.images:
        i = np.arange(k, k + src.size)
        assert np.array_equal(gl[i], gl[src]) and np.array_equal(tl[i], tl[src])
        if isinstance(image, Wall):
            walls += 1
            at = x0 if xl[src].mean() < 0.5 * (x0 + x1) else x1
            assert np.array_equal(xl[i], 2 * at - xl[src]) and np.array_equal(yl[i], yl[src])
            assert np.array_equal(ul[i], -ul[src]) and np.array_equal(wl[i], wl[src])
            flip = np.array([1.0, -1.0, -1.0, 1.0])
            assert np.array_equal(tt[i], tt[src] * flip)
            assert np.array_equal(mm[i], mm[src] * flip[[0, 1, 3]])
        else:
            assert isinstance(image, Shift)
            shift = yl[i] - yl[src]
            assert np.allclose(np.abs(shift), y1 - y0, rtol=0, atol=1e-9)
            assert np.array_equal(xl[i], xl[src])
            for a in (ul, wl, tt, mm):
                assert np.array_equal(a[i], a[src])
        k += src.size
    assert k == plan.n_local
    # the x walls image only on the end strips
    assert walls == (dom.rank == 0) + (dom.rank == dom.size - 1)


def test_migration_keeps_each_particle_once():
    comm = MPI.COMM_WORLD
    case = small("dambreak_2d.toml", particles=dict(spacing=10.0))
    allp = initial_particles(case)
    dom = make_domain(case, comm.Dup(), balanced_edges(allp.x, comm.Get_size()))
    mine = np.flatnonzero(owner_of(allp.x, dom.edges) == dom.rank)
    fields = {k: v[mine].copy() for k, v in allp.as_dict().items()}
    rng = np.random.default_rng(7 + dom.rank)
    for _ in range(3):   # random moves up to 80 m, a quarter of the narrowest strip
        fields["x"] = fields["x"] + rng.uniform(-80, 80, fields["x"].size)
        fields["vx"] = fields["x"] * 2.0 + fields["gid"]          # a field that must travel along
        fields = dom.migrate(fields, fields["x"])
        assert np.all(owner_of(fields["x"], dom.edges) == dom.rank)
        assert np.array_equal(fields["vx"], fields["x"] * 2.0 + fields["gid"])
        assert fields["gid"].dtype == np.int64
        gids = np.concatenate(comm.allgather(fields["gid"]))
        assert gids.size == allp.n and np.array_equal(np.sort(gids), np.arange(allp.n))


def _edges(size, first, last):
    """Strip edges spread over [first, last], where the flow crosses them."""
    return np.concatenate([[-np.inf], np.linspace(first, last, size + 1)[1:-1], [np.inf]])


def _compare(case, t_end, first, last):
    comm = MPI.COMM_WORLD
    par = Simulation(case, comm=comm.Dup(), edges=_edges(comm.Get_size(), first, last))
    start_owner = par.state.gid.copy()
    par.run(t_end=t_end)
    moved = par.domain.sum(int(np.setdiff1d(par.state.gid, start_owner).size))
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(t_end=t_end)   # the 1-rank run
    assert par.step == ser.step and par.t == pytest.approx(ser.t, rel=1e-12)
    assert par.count() == ser.state.n
    gp, gs = par.gather(), ser.gather()
    # round-off of the summation order, grown over the run (measured up to 3e-10)
    same_particles(comm, gp, gs, tol=1e-9)
    if comm.rank == 0:
        assert gp["volume"].sum() == pytest.approx(gs["volume"].sum(), rel=1e-15)
    # the decomposition was really exercised: particles crossed strips, ghosts were exchanged
    assert moved > 0
    assert par.domain.sum(par.physics.stats["halo"]) > 0


def test_dam_break_2d_equals_one_rank():
    # the circular kernel without redistribution (each has its own test)
    case = small("dambreak_2d.toml", particles=dict(spacing=10.0),
                 numerics=dict(kernel_shape="circular"), redistribution=dict(every=0))
    _compare(case, t_end=10.0, first=800, last=1200)


def test_dam_break_2d_elliptic_equals_one_rank():
    # the kernel shapes cross strips with their particles and reach the ghosts every stage
    case = small("dambreak_2d.toml", particles=dict(spacing=10.0),
                 numerics=dict(kernel_shape="elliptic"), redistribution=dict(every=0))
    # stretched kernels reach twice as far: wider strips (the front still crosses the edges)
    if MPI.COMM_WORLD.size > 3:
        pytest.skip("4 strips of 600 m are narrower than the stretched kernels' ghost layer")
    _compare(case, t_end=15.0, first=700, last=1300)


def test_dam_break_1d_vila_equals_one_rank():
    _compare(small("dambreak_1d.toml", particles=dict(spacing=5.0), numerics=dict(momentum="vila")),
             t_end=15.0, first=600, last=1500)


def test_dam_break_2d_muscl_vila_equals_one_rank():
    # the reconstruction's depth and velocity gradients reach the ghosts (walls flip them)
    case = small("dambreak_2d.toml", particles=dict(spacing=10.0),
                 numerics=dict(momentum="vila_muscl", kernel_shape="circular"),
                 redistribution=dict(every=0))
    _compare(case, t_end=10.0, first=800, last=1200)


def test_stoker_1d_equals_one_rank():
    _compare(small("stoker_1d.toml", particles=dict(spacing=10.0)), t_end=10.0, first=800, last=1200)


def test_thacker_2d_over_a_bed_equals_one_rank():
    # bed terms, eta-gradient momentum, moving shorelines crossing the strips
    case = small("thacker_2d.toml", particles=dict(spacing=300.0))
    _compare(case, t_end=300.0, first=-2200, last=2200)


def test_island_lake_balance_raster_equals_one_rank():
    # the well-balancing raster is assembled from every rank's rest-state particles
    comm = MPI.COMM_WORLD
    case = small("island_lake.toml", particles=dict(spacing=0.5))
    par = Simulation(case, comm=comm.Dup(), edges=_edges(comm.Get_size(), 9.5, 16.5))
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup())
    a, b = par._strip_rasters[0][0].span               # this rank's window of the raster
    assert np.allclose(par.physics.bed.correction.z, ser.physics.bed.correction.z[a:b], rtol=0,
                       atol=1e-13)
    par.run(max_steps=50)
    vmax = par.domain.max(float(np.max(np.hypot(par.state.vx, par.state.vy))))
    assert vmax < 1e-10


def test_well_balancing_rasters_held_in_strips_equal_the_whole_raster():
    """parallel/strip_raster.py: each rank makes the rest state of its strip only and holds a
    window of the correction raster, not the whole; the window equals the whole raster (made by a
    1-rank run) there, also after the strips moved, and points asked alike on every rank
    (gauges, probe lines) get the whole raster's values."""
    from parsw.lattice import axes
    from parsw.particles import Particles
    comm = MPI.COMM_WORLD
    case = small("island_lake.toml", particles=dict(spacing=0.1, hsml_max_factor=2.0))
    par = Simulation(case, comm=comm.Dup())
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup())       # every rank its own whole raster
    ncol = axes(case)[0].size
    rng = np.random.default_rng(5)
    px, py = rng.uniform(7.9, 18.0, 40), rng.uniform(8.8, 18.8, 40)

    def check():
        a, b = par._strip_rasters[0][0].span
        assert b - a < ncol                         # a window, not the whole raster
        np.testing.assert_allclose(par.physics.bed.correction.z,
                                   ser.physics.bed.correction.z[a:b], rtol=0, atol=1e-13)
        np.testing.assert_allclose(par.bed_points(px, py), ser.physics.bed_at(px, py), rtol=0,
                                   atol=1e-13)
        b_par = par.physics.bed_at(par.state.x, par.state.y)
        np.testing.assert_allclose(b_par, ser.physics.bed_at(par.state.x, par.state.y), rtol=0,
                                   atol=1e-13)
    check()
    p = par.state
    d = par.domain.rebalance(p.as_dict(), p.x, weights=1.0 + 5.0 * (p.x > 14.0))   # lopsided
    par.state = Particles.from_dict(d)
    par._refresh_windows()
    check()


def test_no_particle_crosses_a_wall_also_across_strip_edges():
    # a column released in a small walled basin: the water hits all four walls, and the y walls
    # cross every strip edge; N ranks equal 1 rank, and every particle stays inside at every step
    comm = MPI.COMM_WORLD
    if comm.Get_size() > 2:
        pytest.skip("a 2 m basin has room for 2 strips only (thin films grow l, so the ghosts)")
    case = small("column_2d.toml", particles=dict(spacing=0.05),
                 domain=dict(x=[-1.0, 1.0], y=[-1.0, 1.0]))
    gap = 0.25 * 0.05
    par = Simulation(case, comm=comm.Dup(), edges=_edges(comm.Get_size(), -0.8, 0.8))
    while par.t < 0.6:
        par.advance(par.time_step())
        p = par.state
        inside = np.minimum.reduce([p.x + 1.0, 1.0 - p.x, p.y + 1.0, 1.0 - p.y]) if p.n else np.array([1.0])
        assert par.domain.max(float(-(inside.min() - gap))) <= 1e-12
    g = par.gather()

    def walls_hit():
        assert np.max(np.abs(g["x"])) > 0.9 and np.max(np.abs(g["y"])) > 0.9, "no wall was hit"
    on_root(comm, walls_hit)
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(t_end=par.t)
    gs = ser.gather()
    if comm.rank == 0:
        assert ser.step == par.step
        assert np.max(np.abs(g["x"] - gs["x"])) < 1e-10 and np.max(np.abs(g["vy"] - gs["vy"])) < 1e-10


@pytest.mark.parametrize("balance", ["count", "work"])
def test_rebalancing_a_lopsided_dam_break(balance):
    # all the water starts on rank 0 (every edge beyond the dam): rebalancing every 5 steps moves
    # the edges so each rank owns its share of the particles or of the work, particles travel
    # however far, result = 1 rank
    comm = MPI.COMM_WORLD
    size = comm.Get_size()
    case = small("dambreak_1d.toml", particles=dict(spacing=5.0),
                 parallel=dict(rebalance_every=5, balance=balance))
    edges = np.concatenate([[-np.inf], np.linspace(1900.0, 1990.0, size - 1), [np.inf]])
    par = Simulation(case, comm=comm.Dup(), edges=edges)
    assert par.imbalance() == pytest.approx(size)          # lopsided: one rank has everything
    par.run(t_end=10.0)
    assert par.rebalances >= 1
    if balance == "count":
        assert par.imbalance() <= 1.10
    else:
        # the work of the step before the last rebalancing is shared to one particle's share;
        # one step on it has hardly moved
        assert par.work_imbalance() <= 1.05
        assert par.imbalance() > 1.0 + 1e-9 or size == 1
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(t_end=10.0)
    gp, gs = par.gather(), ser.gather()
    if comm.rank == 0:
        assert par.step == ser.step and np.array_equal(gp["gid"], gs["gid"])
        for k in ("x", "vx", "depth", "hsml"):
            assert np.max(np.abs(gp[k] - gs[k])) < 1e-10 * max(1.0, np.max(np.abs(gs[k]))), k


@pytest.mark.parametrize("name,spacing", [("dambreak_1d.toml", 5.0), ("dambreak_2d.toml", 10.0)])
def test_redistribution_rebalances_a_lopsided_dam_break(name, spacing):
    # all the water starts on rank 0; every redistribution (each 10 steps) rebalances the strips:
    # the largest rank's share ends within 10 % of the mean, and the run equals the 1-rank run
    comm = MPI.COMM_WORLD
    size = comm.Get_size()
    # (circular kernel: the lopsided strips of 90 m are narrower than an elliptic ghost layer)
    # (by count: one rebalancing per redistribution; by work each has one more, the step after)
    case = small(name, particles=dict(spacing=spacing), redistribution=dict(every=10),
                 numerics=dict(kernel_shape="circular"), parallel=dict(balance="count"))
    edges = np.concatenate([[-np.inf], np.linspace(1900.0, 1990.0, size - 1), [np.inf]])
    par = Simulation(case, comm=comm.Dup(), edges=edges)
    assert par.imbalance() == pytest.approx(size)
    par.run(t_end=10.0)
    assert par.redistribution.count >= 1 and par.rebalances == par.redistribution.count
    assert par.imbalance() <= 1.10
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(t_end=10.0)
    gp, gs = par.gather(), ser.gather()
    if comm.rank == 0:
        assert par.step == ser.step and np.array_equal(gp["gid"], gs["gid"])
        for k in ("x", "y", "vx", "vy", "depth", "volume"):
            assert np.max(np.abs(gp[k] - gs[k])) < 1e-10 * max(1.0, np.max(np.abs(gs[k]))), k


def test_building_across_a_strip_edge_equals_one_rank():
    # the dam break hits a rotated building that a strip edge cuts (2 ranks) or that lies
    # in the middle strip (3 ranks: edges at 8 and 12.5 m, wider than the front's ghost layer): no particle enters it, and N ranks equal 1 rank
    from parsw.obstacles import Obstacles
    comm = MPI.COMM_WORLD
    if comm.size > 3:
        pytest.skip("the building case's strips at 4 ranks are narrower than the ghost layer")
    # by count: strips moved by work one step after a redistribution change the summation order
    # there, and a later redistribution then keeps one lattice node more in one run than in the
    # other (1165 against 1164 particles: a node at its wet threshold within round-off); the
    # strips that count gives keep the 1-rank order
    case = small("building_2d.toml", particles=dict(spacing=0.2), parallel=dict(balance="count"))
    ob = Obstacles(dict(case.obstacles))
    size = comm.Get_size()
    edges = np.concatenate([[-np.inf], [10.5] if size == 2 else np.linspace(8.0, 12.5, size - 1),
                            [np.inf]])
    par = Simulation(case, comm=comm.Dup(), edges=edges)
    while par.t < 2.0:
        par.advance(par.time_step())
        p = par.state
        assert not par.domain.any(ob.inside(p.x, p.y).any())
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(t_end=par.t)
    gp, gs = par.gather(), ser.gather()
    if comm.rank == 0:
        assert par.step == ser.step and np.array_equal(gp["gid"], gs["gid"])
        assert gp["x"].max() > 11.0                     # the water went past the building
        for k in ("x", "y", "vx", "vy", "depth"):
            assert np.max(np.abs(gp[k] - gs[k])) < 1e-10 * max(1.0, np.max(np.abs(gs[k]))), k


def _periodic_solitary(dim, spacing):
    raw = config.load(CASES / "solitary_1d.toml").as_dict()
    raw["domain"].update(x=[0.0, 80.0], x_lo="periodic", x_hi="periodic")
    if dim == 2:
        raw["case"]["dim"] = 2
        raw["domain"].update(y=[0.0, 4.0], y_sides="periodic")
    raw["solitary"]["x0"] = 60.0
    raw["particles"]["spacing"] = spacing
    raw["run"]["t_end"] = 8.0
    return config.from_dict(raw, "periodic.toml")


@pytest.mark.parametrize("dim,spacing", [(1, 0.5), (2, 1.0)])
def test_periodic_x_ring_equals_one_rank(dim, spacing):
    # a solitary wave crosses the periodic seam at x = 80 -> 0 (the strips form a ring: the last
    # strip's ghosts go to strip 0 shifted by the period, particles migrate across the seam)
    comm = MPI.COMM_WORLD
    case = _periodic_solitary(dim, spacing)
    par = Simulation(case, comm=comm.Dup(), edges=_edges(comm.Get_size(), 20.0, 60.0))
    v0 = par.total("volume")
    par.run()
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run()
    gp, gs = par.gather(), ser.gather()
    assert abs(par.total("volume") / v0 - 1.0) < 1e-14
    if comm.rank == 0:
        assert par.step == ser.step and np.array_equal(gp["gid"], gs["gid"])
        crest = gp["x"][np.argmax(gp["depth"])]
        assert crest < 20.0                     # the crest went over the seam (60 + 8 c - 80)
        assert gp["x"].min() >= 0.0 and gp["x"].max() < 80.0
        for k in ("x", "y", "vx", "vy", "depth"):
            assert np.max(np.abs(gp[k] - gs[k])) < 1e-10 * max(1.0, np.max(np.abs(gs[k]))), k


def test_rebalancing_edges_from_reductions_equal_the_gathered_quantiles():
    # random, clustered and tied values spread unevenly over the ranks: the histogram refinement
    # gives exactly the edges of sorting all of them (strips.balanced_edges), gathering no x
    from parsw.parallel.domain import Domain
    from parsw.parallel.strips import balanced_edges
    comm = MPI.COMM_WORLD
    dom = Domain(np.linspace(0.0, 1.0, comm.Get_size() + 1), comm=comm.Dup())
    rng = np.random.default_rng(7 + comm.rank)
    for x in (rng.uniform(0, 1, 1000 * (comm.rank + 1)),
              np.concatenate([rng.normal(0.5, 1e-9, 300), rng.uniform(0, 100, 50 * comm.rank)]),
              np.repeat(np.arange(5.0), 40 + comm.rank),
              np.empty(0) if comm.rank == 0 else rng.uniform(-5, 5, 77)):
        everything = np.concatenate(comm.allgather(x))
        assert np.array_equal(dom.balanced_edges(x), balanced_edges(everything, comm.Get_size()))


@pytest.mark.parametrize("kind", ["random", "clustered", "tied"])
def test_work_balanced_edges_split_the_weight_evenly(kind):
    """weighted_edges: every strip gets the same total weight to within one particle's weight,
    as a sort of all the weighted points would place the edges."""
    from parsw.parallel.domain import Domain
    comm = MPI.COMM_WORLD
    rng = np.random.default_rng(7 + comm.Get_rank())
    n = 500 + 37 * comm.Get_rank()
    x = {"random": rng.uniform(0, 100, n), "clustered": np.concatenate(
        [rng.normal(10, 1, n // 2), rng.normal(80, 5, n - n // 2)]),
         "tied": np.round(rng.uniform(0, 10, n))}[kind]
    w = rng.uniform(0.5, 3.0, n) * (1.0 + (x > 50))          # the work is lopsided
    dom = Domain(np.linspace(0, 1, comm.Get_size() + 1), comm=comm.Dup())
    edges = dom.weighted_edges(x, w)
    allx = np.concatenate(comm.allgather(x))
    allw = np.concatenate(comm.allgather(w))
    size = comm.Get_size()
    target = allw.sum() / size
    for r in range(size):
        share = allw[(allx >= edges[r]) & (allx < edges[r + 1])].sum()
        if kind != "tied":
            assert abs(share - target) <= allw.max() + 1e-9, (r, share, target)
    assert np.all(np.diff(edges) >= 0)


@pytest.mark.parametrize("axis", ["x", "y"])
@pytest.mark.parametrize("name", ["dambreak_1d.toml", "dambreak_2d.toml", "building_2d.toml",
                                  "conical_island.toml", "thacker_2d.toml"])
def test_each_rank_makes_only_its_strip_and_the_strips_are_the_whole_set(name, axis, monkeypatch):
    """parallel/initial.py: the strips made rank by rank (a count per lattice column and row,
    reduced; then each rank its own columns, or rows for strips along y) are the whole initial
    set cut at strips.balanced_edges of the coordinate along the strips, numbered line by line:
    the same ids, positions and volumes; no rank makes more than its strip plus a counting
    chunk."""
    from parsw import lattice
    from parsw.parallel import initial
    comm = MPI.COMM_WORLD
    case = config.with_overrides(config.load(CASES / name), [])
    if case.case.dim == 1 and axis == "y":
        pytest.skip("a 1D channel is cut along x")
    case = config.with_overrides(case, [f'parallel.axis="{axis}"'])
    if case.case.dim == 2:
        case = config.with_overrides(case, [f"particles.spacing={case.particles.spacing * 2!r}"])
    whole = initial_particles(case)
    a = "xy".index(axis)
    if a == 1:                 # numbered row by row, each row by x
        whole = whole.subset(np.lexsort((whole.x, lattice.row_index(case, whole.y))))
    made = []
    real = lattice.wet

    def counting(case, x, *a, **k):        # how many nodes each call of the scene makes
        made.append(x.size)
        return real(case, x, *a, **k)
    for mod in list(__import__("sys").modules.values()):
        if getattr(mod, "wet", None) is real and mod.__name__.startswith("parsw.scenes"):
            monkeypatch.setattr(mod, "wet", counting)
    monkeypatch.setattr(initial, "CHUNK", 4096)
    mine, edges, n, got = initial.strip_particles(case, comm.Dup())
    assert got == a
    along = (lambda p: p.x) if a == 0 else (lambda p: p.y)
    assert n == whole.n
    assert np.array_equal(edges, balanced_edges(along(whole), comm.Get_size()))
    assert np.all(owner_of(along(mine), edges) == comm.rank)
    ids = np.concatenate(comm.allgather(mine.gid))
    assert np.array_equal(np.sort(ids), np.arange(whole.n))
    ref = whole.subset(mine.gid)
    for k in ("x", "y", "volume", "depth", "hsml", "vx", "vy", "hsml_coef"):
        assert np.array_equal(getattr(mine, k), getattr(ref, k)), k
    xs, ys, _, _ = lattice.axes(case)
    lines, other = (xs, ys) if a == 0 else (ys, xs)
    strip_nodes = np.sum((lines >= edges[comm.rank]) & (lines < edges[comm.rank + 1])) * other.size
    assert made and max(made) <= max(strip_nodes, 4096 + ys.size), (max(made), strip_nodes)


def _local_support_check(physics, solve):
    """physics.solve wrapped: after each solve, every owned particle's support (all particles of
    all ranks at metric distance < 2 l_i, periodic y copies included) and every force pair
    (r'_i < 2 l_i or r'_j < 2 l_j) is among its rank's local particles (owned, ghosts,
    images), checked by brute force over the gathered positions. Counts the checks."""
    from parsw.kernels.anisotropic import inverse_metric
    comm = physics.domain.comm
    y0, y1 = physics.case.domain.y
    shifts = [0.0, y1 - y0, y0 - y1] if physics.case.domain.y_sides == "periodic" else [0.0]
    done = {"solves": 0, "pairs": 0}

    def metric_inv(p):
        minv = np.empty((p.n, 3))
        inverse_metric(p.metric(), minv, np.empty(p.n))
        return minv if physics.aniso else np.tile([1.0, 0.0, 1.0], (p.n, 1))

    def checked(p, dt=0.0):
        out = solve(p, dt)
        plan = out[0]
        xl, yl = out[1], out[2]
        (gl,) = plan.gather((p.gid.astype(float), "s", "gid"))
        parts = comm.allgather((p.x, p.y, p.hsml, metric_inv(p), p.gid))
        ax, ay, al, am, ag = (np.concatenate([q[k] for q in parts]) for k in range(5))
        # ghosts and periodic images are exact copies (a shift by the period: the same sum here)
        have = set(zip(gl.astype(np.int64).tolist(), xl.tolist(), yl.tolist()))
        mi = metric_inv(p)
        missing = []
        for s in shifts:
            dx = p.x[:, None] - ax[None, :]
            dy = p.y[:, None] - (ay[None, :] + s)
            ri = dx * dx * mi[:, 0:1] + 2 * dx * dy * mi[:, 1:2] + dy * dy * mi[:, 2:3]
            rj = dx * dx * am[None, :, 0] + 2 * dx * dy * am[None, :, 1] + dy * dy * am[None, :, 2]
            pair = (ri < (2.0 * p.hsml[:, None]) ** 2) | (rj < (2.0 * al[None, :]) ** 2)
            ii, jj = np.nonzero(pair)
            done["pairs"] += ii.size
            for i, j in zip(ii.tolist(), jj.tolist()):
                if (int(ag[j]), float(ax[j]), float(ay[j] + s)) not in have:
                    missing.append((int(p.gid[i]), int(ag[j]), s))
        assert comm.allreduce(len(missing)) == 0, missing[:5]
        done["solves"] += 1
        return out
    return checked, done


@pytest.mark.parametrize("shape", ["circular", "elliptic"])
def test_every_support_is_local_after_the_depth_solve(shape):
    # the front of a dam break crosses the strip edges (large and growing l there), deep water
    # beside them: after every depth solve each owned particle's support and every pair of the
    # force sweep is among its rank's owned + ghost particles, and the run equals 1 rank
    comm = MPI.COMM_WORLD
    case = small("dambreak_2d.toml", particles=dict(spacing=10.0),
                 numerics=dict(kernel_shape=shape), redistribution=dict(every=0))
    par = Simulation(case, comm=comm.Dup(), edges=_edges(comm.Get_size(), 700.0, 1300.0))
    ph = par.physics
    ph.solve, done = _local_support_check(ph, ph.solve)
    par.run(t_end=10.0)
    assert done["solves"] >= par.step and par.domain.sum(done["pairs"]) > 0
    assert par.domain.sum(ph.stats["halo"]) > 0
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(t_end=10.0)
    gp, gs = par.gather(), ser.gather()

    def check():
        assert par.step == ser.step and np.array_equal(gp["gid"], gs["gid"])
        for k in ("x", "y", "vx", "vy", "depth", "hsml"):
            err = np.max(np.abs(gp[k] - gs[k])) / max(1.0, np.max(np.abs(gs[k])))
            # as _compare: round-off grown over the run (circular: vx 3e-10, the same bits
            # with the full-width halos)
            assert err < 1e-9, (k, err)
    on_root(comm, check)


@pytest.mark.parametrize("ring", [False, True])
def test_halo_limits_keep_every_pair_local(ring):
    """GhostLayer.near_widths / plan(near=...) / halo_limits, geometry alone: random points
    with random reaches r_i (some owned points outside their strip by up to drift) and every
    support then as large as its limit allows, l_i a_i = min(halo_limits, the rank's largest
    r): every pair within 2 max(l_i a_i, l_j a_j) of each other (across the periodic seam on a
    ring) is local on both ranks, and the halos are narrower than the strips' full widths."""
    from parsw.boundaries import Boundaries, Open, Periodic
    from parsw.parallel.domain import Domain
    comm = MPI.COMM_WORLD
    size, rank = comm.Get_size(), comm.Get_rank()
    x0, x1, drift = 0.0, 30.0 * size, 0.3
    sides = (Periodic(0, 0, x0, x1), Periodic(0, 1, x0, x1)) if ring else \
        (Open(0, 0, -np.inf), Open(0, 1, np.inf))
    edges = np.concatenate([[-np.inf], np.linspace(x0, x1, size + 1)[1:-1], [np.inf]])
    dom = Domain(edges, Boundaries(*sides), comm=comm.Dup())
    rng = np.random.default_rng(11 + rank)
    lo, hi = max(edges[rank], x0), min(edges[rank + 1], x1)
    n = 400
    x = rng.uniform(lo - drift, hi + drift, n)
    if ring:
        x = np.clip(x, x0 - drift, x1 + drift)
    y = rng.uniform(0.0, 5.0, n)
    r = 0.5 * np.exp(rng.normal(0.0, 0.4, n))
    r[0] = 3.0 if rank == size - 1 else 1.5        # one large support (a front) mid-strip
    x[0] = 0.5 * (lo + hi)
    gid = rank * n + np.arange(n)
    near = dom.ghosts.near_widths(x, r, drift)
    plan, xl, yl, gl = dom.ghost_plan(x, y, 2.0 * r.max(), drift, (gid.astype(float), "s"),
                                      near=near)
    halo, full = dom.ghosts.edge_widths(2.0 * r.max(), drift, near)
    assert np.all(halo <= full) and halo.sum() < 0.8 * full.sum()
    left, right = dom.ghosts.halo_limits(plan, x, drift)
    lim = np.minimum(np.minimum(left, right), r.max())
    assert np.all(lim >= r * (1.0 - 1e-12))             # every support keeps its own reach
    have = set(zip(gl.astype(np.int64).tolist(), xl.tolist(), yl.tolist()))
    ax, ay, al, ag = (np.concatenate(comm.allgather(a)) for a in (x, y, lim, gid))
    period = x1 - x0
    missing = 0
    for s in ([0.0, period, -period] if ring else [0.0]):
        dx = x[:, None] - (ax[None, :] + s)
        dy = y[:, None] - ay[None, :]
        pair = dx * dx + dy * dy < (2.0 * np.maximum(lim[:, None], al[None, :])) ** 2
        for j in np.unique(np.nonzero(pair)[1]).tolist():
            missing += (int(ag[j]), float(ax[j] + s), float(ay[j])) not in have
    assert comm.allreduce(missing) == 0


@pytest.mark.parametrize("stretch,where", [(1.0, "all"), (1.0, "edges"), (2.0, "all"),
                                           (2.0, "edges")])
def test_holds_widen_the_halo_until_every_support_is_local(stretch, where):
    # the initial dam break with l halved, everywhere or within 3 l0 of the strip edges (the
    # solve's l_max and the halos at the edges come from the last l: then half what the solve
    # needs; near the edges only: particles just beyond a narrowed halo grow across its edge
    # while l_max is not short): particles are held by their edge's limit (and by l_max), the
    # halos (and l_max) widen until none is, every support and force pair is then local (brute
    # force), and the depths equal a 1-rank solve. stretch: the elliptic kernel with shapes
    # stretched along x (semi-axes stretch l along x, l / stretch along y)
    comm = MPI.COMM_WORLD
    case = small("dambreak_2d.toml", particles=dict(spacing=10.0),
                 numerics=dict(kernel_shape="elliptic" if stretch > 1.0 else "circular"))
    edges = _edges(comm.Get_size(), 300.0, 800.0)
    sims = [Simulation(case, comm=comm.Dup(), edges=edges),
            Simulation(case, comm=MPI.COMM_SELF.Dup())]
    for sim in sims:
        p = sim.state
        l0 = float(p.hsml.max())
        near = np.min(np.abs(p.x[:, None] - edges[None, 1:-1]), axis=1) < 3.0 * l0 * stretch
        p.hsml = np.where(near if where == "edges" else True, 0.5, 1.0) * p.hsml
        p.set_metric(np.column_stack([np.full(p.n, stretch ** 2), np.zeros(p.n),
                                      np.full(p.n, stretch ** -2)]))
    par, ser = sims
    ph = par.physics
    before = dict(ph.stats)
    ph.solve, done = _local_support_check(ph, ph.solve)
    ph.solve(par.state)
    ser.physics.solve(ser.state)
    assert done["solves"] == 1 and par.domain.sum(done["pairs"]) > 0
    assert par.domain.sum(ph.stats["edge_holds"] - before["edge_holds"]) > 0
    assert ph.stats["rebuilds"] > before["rebuilds"]
    gp, gs = par.gather(), ser.gather()

    def check():
        assert np.array_equal(gp["gid"], gs["gid"])
        for k in ("depth", "hsml", "alpha"):
            err = np.max(np.abs(gp[k] - gs[k])) / np.max(np.abs(gs[k]))
            assert err < 1e-12, (k, err)
    on_root(comm, check)


def test_halo_from_the_particles_near_each_edge():
    # a dam break with the strip edges in the deep reservoir and the front (l up to ~3 l0) in
    # the last strip: the halo at an edge is set by the deep particles beside it, not by the
    # front, so far fewer ghosts per owned particle than with the strips' whole l_max
    # (narrow_halo off, as before); both runs equal the 1-rank run
    comm = MPI.COMM_WORLD
    case = small("dambreak_2d.toml", particles=dict(spacing=10.0),
                 numerics=dict(kernel_shape="elliptic"), redistribution=dict(every=0))
    edges = _edges(comm.Get_size(), 300.0, 800.0)
    runs = {}
    for narrow in (True, False):
        par = Simulation(case, comm=comm.Dup(), edges=edges)
        par.physics.narrow_halo = narrow
        halo = owned = 0
        while par.t < 10.0 - 1e-12:
            par.advance(min(par.time_step(), 10.0 - par.t))
            halo += par.domain.sum(par.physics.stats["halo"])
            owned += par.count()
        runs[narrow] = (halo / owned, par)
    ratio = runs[True][0] / runs[False][0]
    par = runs[True][1]
    # the front is in the last strip and much larger than the deep water at the edges
    l_last = par.domain.max(float(par.state.hsml.max()) if comm.rank == comm.size - 1 else 0.0)
    l_edge = par.domain.max(float(par.state.hsml[par.state.x < edges[-2] + 50.0].max())
                            if comm.rank == comm.size - 1 else 0.0)
    assert l_last > 2.0 * l_edge
    # measured 0.30 at 2 ranks, 0.47 at 3 (the first edge has deep water on both sides: its
    # full width was small already)
    assert ratio < (0.40 if comm.size == 2 else 0.55), ratio
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(t_end=10.0)
    gs = ser.gather()
    got = {narrow: (run.step, run.gather()) for narrow, (_, run) in runs.items()}

    def check():
        for narrow, (step, gp) in got.items():
            assert step == ser.step and np.array_equal(gp["gid"], gs["gid"])
            for k in ("x", "y", "vx", "vy", "depth", "hsml"):
                err = np.max(np.abs(gp[k] - gs[k])) / max(1.0, np.max(np.abs(gs[k])))
                assert err < 1e-10, (narrow, k, err)
    on_root(comm, check)


def test_a_strip_by_a_wall_narrower_than_the_supports_beside_it_is_refused():
    """Only the end strip images its wall: a strip of 6 m by the upstream wall of the 1D dam
    break, with supports of the next strip reaching 12.8 m into it, would miss the wall's images
    there (the run went on silently 0.44 m off the 1-rank depths). Every rank refuses it."""
    from parsw.parallel.domain import DecompositionError
    comm = MPI.COMM_WORLD
    case = small("dambreak_1d.toml", particles=dict(spacing=5.0), parallel=dict(balance="count"))
    edges = np.concatenate([[-np.inf], 6.0 + 600.0 * np.arange(comm.Get_size() - 1), [np.inf]])
    with pytest.raises(DecompositionError, match="into the strip by the low x side"):
        Simulation(case, comm=comm.Dup(), edges=edges)


def test_a_bore_redistributed_with_conservative_shares_equals_one_rank():
    # Stoker on thin water in 2D: the bore's nodes take the remap's conservative shares, whose
    # particles reach across the strip edges (redistribution every 5 steps)
    raw = copy.deepcopy(config.load(CASES / "stoker_1d.toml").source)
    raw["case"]["dim"] = 2
    raw["domain"].update(y=[0.0, 100.0], y_sides="periodic")
    raw["particles"]["spacing"] = 20.0
    raw["dam_break"]["depth_downstream"] = 0.1
    raw["numerics"].update(kernel_shape="elliptic", momentum="vila")
    raw["redistribution"] = {"every": 5}
    case = config.from_dict(raw, str(CASES / "stoker_1d.toml"))
    _compare(case, t_end=12.0, first=900, last=1300)


def test_a_hydraulic_jump_with_the_lake_default_equals_one_rank():
    # SWASHES' bump with a jump under the lake default (hybrid), the strips' edge across the
    # bump's lee where the jump forms, water in and out through buffer sides
    raw = {"case": {"dim": 1, "scene": "lake", "name": "jump"},
           "domain": {"x": [0.0, 25.0], "x_lo": "inflow", "x_hi": "outflow"},
           "boundary": {"x_lo": {"discharge": 0.18}, "x_hi": {"stage": 0.33}},
           "lake": {"eta": 0.33},
           "bed": {"shapes": [{"type": "cap", "center": 10.0, "radius": 2.0, "height": 0.2}]},
           "particles": {"spacing": 0.1}, "run": {"t_end": 8.0}}
    case = config.from_dict(raw, "/tmp/jump.toml")
    assert case.numerics.momentum == "hybrid"
    _compare(case, t_end=8.0, first=9.0, last=14.0)


def test_macdonalds_bore_into_a_lake_with_friction_equals_one_rank(tmp_path):
    # MacDonald's short channel (SWASHES 1 2 2 2) under the lake default: the bore the inflow
    # sends into the lake is where the hybrid form's Vila share acts, Manning friction split
    # about each step; the strips' edges across the bore's path. The bore amplifies round-off
    # (the 2- and 1-rank states 1e-13 apart at 4 s, 2e-10 at 8 s, two steps apart by 12 s):
    # compared at 6 s, the bore formed and crossing the first edge
    from tests.validation.test_macdonald import channel_case
    case, _ = channel_case(tmp_path, 2, 2, 6.0, particles=100)     # each rank its own DEM copy
    assert case.numerics.momentum == "hybrid" and case.friction.manning > 0.0
    _compare(case, t_end=6.0, first=20.0, last=60.0)
