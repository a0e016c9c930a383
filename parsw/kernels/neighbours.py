"""Cell-list neighbour search (Hockney & Eastwood): a uniform grid of square cells of side `cell`,
particles bucketed by counting sort into a `Grid`. A particle searching the box |dx| < bx,
|dy| < by around itself looks at the cells that box overlaps (`box_cells`); the cells of one
column are contiguous in the sorted index, so the search is one loop per column:

    cx0, cx1, cy0, cy1 = box_cells(grid, x[i], y[i], bx, by)
    for cx in range(cx0, cx1 + 1):
        for kk in range(grid.start[cx * grid.ny + cy0], grid.start[cx * grid.ny + cy1 + 1]):
            j = grid.index[kk]

Every sweep of the solver iterates this way; the force and renormalisation sweeps through
momentum.pairs_of, which also applies their pair rules. The loop stays written out where it is
used: a Numba generator over the candidates, or a buffer that a helper fills with them, costs the
sweeps time that the three lines do not. Smoothing lengths may vary widely and supports may be
elliptic (a box per particle): the cell size is a speed knob, never a correctness condition."""
from collections import namedtuple
import math

import numpy as np

from parsw.kernels import njit

Grid = namedtuple("Grid", "x0 y0 cell nx ny start index")
Grid.__doc__ = """A binned particle set: origin, cell side, cell counts, and the counting sort
(start[nx*ny+1], index[n]: the particles of cell c = ix*ny + iy are index[start[c]:start[c+1]])."""


def make_grid(x, y, cell):
    """Bin points (x, y) into square cells of side `cell`: the Grid."""
    x0, y0, nx, ny = cell_grid(x, y, cell)
    start, index = bin_particles(x, y, x0, y0, cell, nx, ny)
    return Grid(float(x0), float(y0), float(cell), int(nx), int(ny), start, index)


@njit
def box_cells(grid, xi, yi, bx, by):
    """(cx0, cx1, cy0, cy1): the inclusive cell ranges that the box [xi - bx, xi + bx] x
    [yi - by, yi + by] overlaps, clipped to the grid (as the binning clips particles)."""
    inv = 1.0 / grid.cell
    cx0 = min(max(int(math.floor((xi - bx - grid.x0) * inv)), 0), grid.nx - 1)
    cx1 = min(max(int(math.floor((xi + bx - grid.x0) * inv)), 0), grid.nx - 1)
    cy0 = min(max(int(math.floor((yi - by - grid.y0) * inv)), 0), grid.ny - 1)
    cy1 = min(max(int(math.floor((yi + by - grid.y0) * inv)), 0), grid.ny - 1)
    return cx0, cx1, cy0, cy1


@njit
def support_boxes(hsml, minv, aniso, scale, out_bx, out_by):
    """Half-widths of the box around each particle's support r' < scale l: the ellipse
    x^T M^-1 x < (scale l)^2 reaches scale l sqrt(M_xx) along x and scale l sqrt(M_yy) along y
    (minv = adj(M) rows (M_yy, -M_xy, M_xx)); a circle reaches scale l both ways."""
    for i in range(out_bx.shape[0]):
        r = scale * hsml[i]
        if aniso:
            out_bx[i] = r * np.sqrt(minv[i, 2])
            out_by[i] = r * np.sqrt(minv[i, 0])
        else:
            out_bx[i] = r
            out_by[i] = r


MAX_CELLS_PER_POINT = 8


def fit_cell(cell, x, y, per_point=MAX_CELLS_PER_POINT):
    """`cell`, widened where the grid over the points' bounding box would hold more than
    `per_point` cells per point (+ 1024): water in a thin band across a wide box (a diagonal
    river, a ring round an island) must not cost a grid that grows with the dry area. The
    widening changes only which candidates are looked at, never the pairs found."""
    n = x.shape[0]
    if n == 0 or not cell > 0.0:
        return cell
    wx = float(x.max() - x.min())
    wy = float(y.max() - y.min())
    limit = per_point * n + 1024
    if (wx / cell + 1.0) * (wy / cell + 1.0) <= limit:
        return cell
    # the side s with (wx / s + 1)(wy / s + 1) = limit: the positive root of
    # (limit - 1) s^2 - (wx + wy) s - wx wy = 0
    a, b, c = limit - 1.0, wx + wy, wx * wy
    return max(cell, (b + np.sqrt(b * b + 4.0 * a * c)) / (2.0 * a))


def cell_grid(x, y, cell):
    """Grid geometry (x0, y0, nx, ny) covering all points with cells of side `cell`."""
    x0 = float(x.min()) if x.size else 0.0
    y0 = float(y.min()) if y.size else 0.0
    x1 = float(x.max()) if x.size else 0.0
    y1 = float(y.max()) if y.size else 0.0
    nx = int((x1 - x0) / cell) + 1
    ny = int((y1 - y0) / cell) + 1
    return x0, y0, nx, ny


@njit
def bin_particles(x, y, x0, y0, cell, nx, ny):
    """Counting sort of particles into cells. Returns (cell_start[nx*ny+1], cell_index[n]):
    the particles of cell c = ix*ny + iy are cell_index[cell_start[c]:cell_start[c+1]]."""
    n = x.shape[0]
    ncell = nx * ny
    which = np.empty(n, np.int64)
    count = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        ix = min(max(int((x[i] - x0) / cell), 0), nx - 1)
        iy = min(max(int((y[i] - y0) / cell), 0), ny - 1)
        c = ix * ny + iy
        which[i] = c
        count[c + 1] += 1
    for c in range(ncell):
        count[c + 1] += count[c]
    fill = count[:-1].copy()
    index = np.empty(n, np.int64)
    for i in range(n):
        c = which[i]
        index[fill[c]] = i
        fill[c] += 1
    return count, index


@njit
def count_pairs_brute(x, y, n_owned, radius):
    """Number of ordered pairs (i owned, j any, i != j) closer than radius: O(n^2) reference."""
    total = 0
    for i in range(n_owned):
        for j in range(x.shape[0]):
            if i != j:
                dx = x[i] - x[j]
                dy = y[i] - y[j]
                if dx * dx + dy * dy < radius * radius:
                    total += 1
    return total


@njit
def count_pairs_cells(x, y, n_owned, radius, grid):
    """Same count as count_pairs_brute through the cell list (any cell size), by the box search
    every sweep uses."""
    total = 0
    r2max = radius * radius
    for i in range(n_owned):
        cx0, cx1, cy0, cy1 = box_cells(grid, x[i], y[i], radius, radius)
        for cx in range(cx0, cx1 + 1):
            for kk in range(grid.start[cx * grid.ny + cy0], grid.start[cx * grid.ny + cy1 + 1]):
                j = grid.index[kk]
                if j != i:
                    dx = x[i] - x[j]
                    dy = y[i] - y[j]
                    if dx * dx + dy * dy < r2max:
                        total += 1
    return total


@njit
def count_candidates(x, y, bx, by, n_owned, grid):
    """Candidates a pairwise force sweep examines: for every local particle i, the particles of
    the cells its support box overlaps (for a ghost i, only the owned ones: ghost-ghost pairs are
    skipped at once)."""
    total = 0
    ny = grid.ny
    for i in range(x.shape[0]):
        cx0, cx1, cy0, cy1 = box_cells(grid, x[i], y[i], bx[i], by[i])
        for cx in range(cx0, cx1 + 1):
            a = grid.start[cx * ny + cy0]
            b = grid.start[cx * ny + cy1 + 1]
            if i < n_owned:
                total += b - a
            else:
                for kk in range(a, b):
                    if grid.index[kk] < n_owned:
                        total += 1
    return total
