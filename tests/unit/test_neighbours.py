"""Cell list against brute force, through the box search every sweep uses: the pair count of
count_pairs_cells, and the pairs that momentum.pairs_of hands each force and gather sweep. A
mutation check recompiles those product functions from their own source with one bug each (an
off-by-one in a cell range, a wrong comparison or logical operator) and shows that the
brute-force comparison fails for every one, so these tests can fail."""
import inspect
import textwrap

import numba
import numpy as np
import pytest

from parsw.kernels import momentum, neighbours
from parsw.kernels.anisotropic import inverse_metric
from parsw.kernels.neighbours import (box_cells, count_pairs_brute, count_pairs_cells,
                                      fit_cell, make_grid, support_boxes)
from parsw.kernels.records import make_support


def cloud(dim, n=600, seed=3):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-5, 20, n)
    y = rng.uniform(0, 7, n) if dim == 2 else np.zeros(n)
    return x, y


@pytest.mark.parametrize("dim", [1, 2])
@pytest.mark.parametrize("cell_over_radius", [0.3, 1.0, 2.5])
def test_pair_count_matches_brute_force(dim, cell_over_radius):
    x, y = cloud(dim)
    radius = 1.1
    grid = make_grid(x, y, cell_over_radius * radius)
    assert sorted(grid.index) == list(range(x.size))
    n_owned = 400
    assert count_pairs_cells(x, y, n_owned, radius, grid) == count_pairs_brute(x, y, n_owned, radius)


def recompiled(fn, mutation=None, **replace):
    """The product kernel `fn` compiled afresh (Numba, no cache) from its own source, with the
    text substitution `mutation` = (old, new) applied (old must occur exactly once) and the
    module globals in `replace` swapped in (a mutated helper that fn calls)."""
    src = textwrap.dedent(inspect.getsource(fn.py_func))
    if mutation is not None:
        old, new = mutation
        assert src.count(old) == 1, f"{old!r} is not in {fn.py_func.__name__}'s source once"
        src = src.replace(old, new)
    src = src[src.index("def "):]                    # the decorator (project flags, cache) off
    module = inspect.getmodule(fn.py_func)
    names = dict(vars(module), **replace)
    exec(compile(src, module.__file__, "exec"), names)
    inline = "always" if "inline=" in inspect.getsource(fn.py_func).split("def ")[0] else "never"
    return numba.njit(inline=inline)(names[fn.py_func.__name__])


def pair_collector(pairs_of):
    """A compiled loop over every particle a sweep visits, collecting (i, j) from `pairs_of`
    (the product's or a mutated one) as the sweeps call it."""
    @numba.njit
    def collect(x, y, sup, grid, n_owned, mutual):
        n = x.shape[0]
        pj, geo = momentum.pair_buffers(grid)
        out = np.empty((n * n, 2), np.int64)
        m = 0
        for i in range(n if mutual else n_owned):
            for k in range(pairs_of(i, x, y, sup, grid, n_owned, mutual, pj, geo)):
                out[m, 0] = i
                out[m, 1] = pj[k]
                m += 1
        return out[:m]
    return collect


def support_cloud(aniso, n=500, seed=5):
    """Local particles of very different sizes (l from 0.25 to 1.1, so that many pairs have one
    particle inside the other's support only), 60 of them ghosts, circular or stretched."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, 14.0, n)
    y = rng.uniform(0.0, 9.0, n)
    hsml = rng.uniform(0.25, 1.1, n)
    if aniso:
        th = rng.uniform(0.0, np.pi, n)
        lam = rng.uniform(1.0, 3.0, n)
        c, s = np.cos(th), np.sin(th)
        metric = np.column_stack([lam * c * c + s * s / lam, (lam - 1 / lam) * c * s,
                                  lam * s * s + c * c / lam])
        minv, amax = np.empty((n, 3)), np.empty(n)
        inverse_metric(metric, minv, amax)
    else:
        minv = np.empty((0, 3))
    return x, y, make_support(hsml, minv, aniso), n - 60


def brute_pairs(x, y, sup, n_owned, mutual):
    """The pair rules of pairs_of by brute force: mutual, every unordered pair {i, j} (not both
    ghosts, not coincident) with r'_i < 2 l_i or r'_j < 2 l_j; else the ordered (i owned, j) with
    0 < r'_i < 2 l_i. Stretched distances r'_i = sqrt(x_ij^T M_i^-1 x_ij)."""
    n = x.size
    dx = x[:, None] - x[None, :]
    dy = y[:, None] - y[None, :]
    if sup.aniso:
        m = sup.minv
        q = dx * dx * m[:, 0, None] + 2.0 * dx * dy * m[:, 1, None] + dy * dy * m[:, 2, None]
    else:
        q = dx * dx + dy * dy
    inside = np.sqrt(q) < 2.0 * sup.hsml[:, None]        # [i, j]: j in i's support
    idx = np.arange(n)
    if mutual:
        ok = (inside | inside.T) & (dx * dx + dy * dy > 0.0)
        ok &= (idx[:, None] < n_owned) | (idx[None, :] < n_owned)
        i, j = np.nonzero(np.triu(ok, 1))
    else:
        ok = inside & (q > 0.0) & (idx[:, None] < n_owned)
        i, j = np.nonzero(ok)
    return sorted(zip(i.tolist(), j.tolist()))


def found_pairs(collect, x, y, sup, grid, n_owned, mutual):
    """The pairs collect finds, as brute_pairs lists them (None where one is handled twice)."""
    got = [tuple(p) for p in collect(x, y, sup, grid, n_owned, mutual).tolist()]
    if mutual:
        got = [(min(i, j), max(i, j)) for i, j in got]
    return sorted(got) if len(set(got)) == len(got) else None


CLOUDS = [(aniso, cell) for aniso in (False, True) for cell in (0.3, 1.7)]


@pytest.fixture(scope="module")
def product_collector():
    return pair_collector(momentum.pairs_of)


@pytest.mark.parametrize("aniso,cell", CLOUDS)
@pytest.mark.parametrize("mutual", [True, False])
def test_pairs_of_hands_each_sweep_exactly_the_interacting_pairs(product_collector, aniso, cell,
                                                                 mutual):
    # cells much smaller than the supports (a box spans many columns) and as wide as most boxes
    x, y, sup, n_owned = support_cloud(aniso)
    grid = make_grid(x, y, cell)
    want = brute_pairs(x, y, sup, n_owned, mutual)
    assert len(want) > 2000
    assert found_pairs(product_collector, x, y, sup, grid, n_owned, mutual) == want


def test_pairs_of_geometry_rows():
    # what pair_geometry reads back for each pair: x_ij, r'_i, M_i^-1 x_ij and the same for j
    for aniso in (False, True):
        x, y, sup, n_owned = support_cloud(aniso)
        grid = make_grid(x, y, 0.7)
        pj, geo = momentum.pair_buffers(grid)
        i = 7
        for k in range(momentum.pairs_of.py_func(i, x, y, sup, grid, n_owned, True, pj, geo)):
            j = pj[k]
            row = momentum.pair_geometry(geo, k, i, j, sup.minv, aniso)
            dx, dy = x[i] - x[j], y[i] - y[j]
            m = sup.minv if aniso else np.array([[1.0, 0.0, 1.0]] * x.size)
            ei = (m[i, 0] * dx + m[i, 1] * dy, m[i, 1] * dx + m[i, 2] * dy)
            ej = (m[j, 0] * dx + m[j, 1] * dy, m[j, 1] * dx + m[j, 2] * dy)
            ri = np.sqrt(dx * ei[0] + dy * ei[1])
            rj = np.sqrt(dx * ej[0] + dy * ej[1])
            assert row == pytest.approx((dx, dy, ri, *ei, rj, *ej), rel=1e-12, abs=1e-14)


# one bug each in the product source: (what, (old text, new text)); a mutated box_cells is
# compiled into pairs_of and count_pairs_cells, which call it
PAIRS_OF_MUTATIONS = [
    ("last column of the box", ("range(cx0, cx1 + 1)", "range(cx0, cx1)")),
    ("first column of the box", ("range(cx0, cx1 + 1)", "range(cx0 + 1, cx1 + 1)")),
    ("last row of the box", ("start[cx * ny + cy1 + 1]", "start[cx * ny + cy1]")),
    ("x offset against the y half-width", ("if adx >= bxi:", "if adx >= byi:")),
    ("both supports required", ("if ri >= 2.0 * li and rj >= 2.0 * hsml[j]:",
                                "if ri >= 2.0 * li or rj >= 2.0 * hsml[j]:")),
    ("once-per-pair rule on one axis", ("j < i and adx < bx[j] and ady < by[j]",
                                        "j < i and (adx < bx[j] or ady < by[j])")),
    ("owned-ghost pairs dropped", ("(ghost_i and j >= n_owned)", "(ghost_i or j >= n_owned)")),
    ("gather sweep on j's length", ("if ri >= 2.0 * li or ri == 0.0:",
                                    "if ri >= 2.0 * hsml[j] or ri == 0.0:")),
]
BOX_CELLS_MUTATIONS = [
    ("last grid column never searched",
     ("cx1 = min(max(int(math.floor((xi + bx - grid.x0) * inv)), 0), grid.nx - 1)",
      "cx1 = min(max(int(math.floor((xi + bx - grid.x0) * inv)), 0), grid.nx - 2)")),
    ("upper row rounded down a cell",
     ("cy1 = min(max(int(math.floor((yi + by - grid.y0) * inv)), 0), grid.ny - 1)",
      "cy1 = min(max(int(math.floor((yi + by - grid.y0) * inv)) - 1, 0), grid.ny - 1)")),
]


def pairs_of_misses(collect):
    """Whether collect's pairs differ from brute force on some cloud, cell size and sweep kind."""
    for aniso, cell in CLOUDS:
        x, y, sup, n_owned = support_cloud(aniso)
        grid = make_grid(x, y, cell)
        for mutual in (True, False):
            if found_pairs(collect, x, y, sup, grid, n_owned, mutual) != brute_pairs(
                    x, y, sup, n_owned, mutual):
                return True
    return False


def test_the_recompiled_product_passes():
    # the harness itself: pairs_of and count_pairs_cells recompiled from their source unmutated
    # find the brute-force pairs, so a failure below is the mutation's
    assert not pairs_of_misses(pair_collector(recompiled(momentum.pairs_of)))
    x, y = cloud(2)
    grid = make_grid(x, y, 0.33)
    counted = recompiled(count_pairs_cells)(x, y, 400, 1.1, grid)
    assert counted == count_pairs_brute(x, y, 400, 1.1)


@pytest.mark.parametrize("what,mutation", PAIRS_OF_MUTATIONS,
                         ids=[m[0] for m in PAIRS_OF_MUTATIONS])
def test_a_bug_in_pairs_of_is_caught(what, mutation):
    assert pairs_of_misses(pair_collector(recompiled(momentum.pairs_of, mutation)))


@pytest.mark.parametrize("what,mutation", BOX_CELLS_MUTATIONS,
                         ids=[m[0] for m in BOX_CELLS_MUTATIONS])
def test_a_bug_in_box_cells_is_caught(what, mutation):
    bad = recompiled(neighbours.box_cells, mutation)
    assert pairs_of_misses(pair_collector(recompiled(momentum.pairs_of, box_cells=bad)))
    x, y = cloud(2)
    caught = False
    for cell in (0.33, 1.1, 2.75):
        grid = make_grid(x, y, cell)
        counted = recompiled(count_pairs_cells, box_cells=bad)(x, y, 400, 1.1, grid)
        caught |= counted != count_pairs_brute(x, y, 400, 1.1)
    assert caught


def test_box_cells_cover_the_box_and_no_more():
    x, y = cloud(2)
    grid = make_grid(x, y, 0.7)
    for xi, yi, bx, by in ((3.0, 2.0, 1.0, 0.3), (-5.0, 0.0, 2.0, 2.0), (25.0, 9.0, 0.1, 0.1)):
        cx0, cx1, cy0, cy1 = box_cells(grid, xi, yi, bx, by)
        assert cx0 == min(max(int(np.floor((xi - bx - grid.x0) / grid.cell)), 0), grid.nx - 1)
        assert cx1 == min(max(int(np.floor((xi + bx - grid.x0) / grid.cell)), 0), grid.nx - 1)
        assert cy1 == min(max(int(np.floor((yi + by - grid.y0) / grid.cell)), 0), grid.ny - 1)


def test_support_box_bounds_the_ellipse():
    # points on the ellipse x^T M^-1 x = (2 l)^2 reach exactly the box half-widths
    m = np.array([[3.0, 1.2, (1.0 + 1.2 ** 2) / 3.0]])          # det M = 1
    minv = np.array([[m[0, 2], -m[0, 1], m[0, 0]]])
    bx, by = np.empty(1), np.empty(1)
    support_boxes(np.array([0.5]), minv, True, 2.0, bx, by)
    t = np.linspace(0, 2 * np.pi, 20001)
    w, v = np.linalg.eigh(np.array([[m[0, 0], m[0, 1]], [m[0, 1], m[0, 2]]]))
    pts = v @ (np.sqrt(w)[:, None] * np.array([np.cos(t), np.sin(t)])) * 1.0   # M^(1/2) (unit circle) * 2 l
    q = np.einsum("in,ij,jn->n", pts, np.array([[minv[0, 0], minv[0, 1]], [minv[0, 1], minv[0, 2]]]), pts)
    assert np.allclose(q, 1.0)
    assert np.abs(pts[0]).max() == pytest.approx(bx[0], rel=1e-6)
    assert np.abs(pts[1]).max() == pytest.approx(by[0], rel=1e-6)


def test_a_sparse_band_in_a_wide_box_gets_a_bounded_grid_and_the_same_pairs():
    # water along the diagonal of a 1 km box at 1 m spacing: 0.3 m cells would be 1e7 cells
    t = np.arange(0.0, 1000.0, 1.0)
    x = np.concatenate([t, t + 0.5])
    y = np.concatenate([t, t])
    radius = 1.6
    cell = fit_cell(0.3, x, y)
    grid = make_grid(x, y, cell)
    assert grid.nx * grid.ny <= 8 * x.size + 1024
    assert cell > 0.3
    assert count_pairs_cells(x, y, x.size, radius, grid) == count_pairs_brute(x, y, x.size, radius)
    # a filled box keeps the cell asked for
    xx, yy = np.meshgrid(np.arange(0.0, 30.0), np.arange(0.0, 30.0))
    assert fit_cell(0.8, xx.ravel(), yy.ravel()) == 0.8
