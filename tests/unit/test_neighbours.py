"""Cell list against brute force, through the box search every sweep uses; and a mutation check:
a search box cut by a fraction of a cell must miss pairs (the test can fail)."""
import numpy as np
import pytest

from parsw.kernels.neighbours import (box_cells, count_pairs_brute, count_pairs_cells,
                                      fit_cell, make_grid, support_boxes)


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


@pytest.mark.parametrize("cell_over_radius", [0.3, 1.0])
def test_a_cut_search_box_misses_pairs(cell_over_radius):
    # the same search with the box shrunk by 40 % of a cell (what an off-by-one ring count does)
    # must find fewer pairs: the brute-force comparison above can fail
    x, y = cloud(2)
    radius = 1.1
    cell = cell_over_radius * radius
    grid = make_grid(x, y, cell)
    full = 0
    cut = 0
    for i in range(400):
        for b, acc in ((radius, 0), (radius - 0.4 * cell, 1)):
            cx0, cx1, cy0, cy1 = box_cells(grid, x[i], y[i], b, b)
            n = 0
            for cx in range(cx0, cx1 + 1):
                for kk in range(grid.start[cx * grid.ny + cy0], grid.start[cx * grid.ny + cy1 + 1]):
                    j = grid.index[kk]
                    if j != i and (x[i] - x[j]) ** 2 + (y[i] - y[j]) ** 2 < radius ** 2:
                        n += 1
            if acc == 0:
                full += n
            else:
                cut += n
    assert full == count_pairs_brute(x, y, 400, radius)
    assert cut < full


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
