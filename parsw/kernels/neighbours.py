"""Cell-list neighbour search (Hockney & Eastwood): a uniform grid of square cells of side `cell`,
particles bucketed by counting sort. A particle searching a radius R looks at the cells within
k = ceil(R / cell) rings around its own ((2k+1)^2 cells in 2D, 2k+1 in 1D), so smoothing lengths
may vary widely: the cell size is a speed knob, never a correctness condition."""
import numpy as np

from parsw.kernels import njit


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
def cell_of(xi, yi, x0, y0, cell, nx, ny):
    """(ix, iy) of the cell holding point (xi, yi), clipped to the grid."""
    ix = min(max(int((xi - x0) / cell), 0), nx - 1)
    iy = min(max(int((yi - y0) / cell), 0), ny - 1)
    return ix, iy


@njit
def rings(radius, cell):
    """Rings of cells k = ceil(radius / cell) that cover a search radius."""
    k = int(radius / cell)
    return k + 1 if k * cell < radius else k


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
def count_pairs_cells(x, y, n_owned, radius, x0, y0, cell, nx, ny, cell_start, cell_index):
    """Same count as count_pairs_brute through the cell list (any cell size)."""
    total = 0
    k = rings(radius, cell)
    for i in range(n_owned):
        ix, iy = cell_of(x[i], y[i], x0, y0, cell, nx, ny)
        for cx in range(max(ix - k, 0), min(ix + k + 1, nx)):
            for cy in range(max(iy - k, 0), min(iy + k + 1, ny)):
                c = cx * ny + cy
                for k in range(cell_start[c], cell_start[c + 1]):
                    j = cell_index[k]
                    if j != i:
                        dx = x[i] - x[j]
                        dy = y[i] - y[j]
                        if dx * dx + dy * dy < radius * radius:
                            total += 1
    return total


@njit
def count_candidates(x, y, hsml, n_owned, x0, y0, cell, nx, ny, cell_start, cell_index):
    """Candidate pairs the force sweep examines: for every local particle i, the particles of the
    cells within rings(2 l_i) (the ghost-ghost pairs it skips at once are not counted)."""
    total = 0
    for i in range(x.shape[0]):
        ix, iy = cell_of(x[i], y[i], x0, y0, cell, nx, ny)
        k = rings(2.0 * hsml[i], cell)
        for cx in range(max(ix - k, 0), min(ix + k + 1, nx)):
            for cy in range(max(iy - k, 0), min(iy + k + 1, ny)):
                c = cx * ny + cy
                if i < n_owned:
                    total += cell_start[c + 1] - cell_start[c]
                else:
                    for kk in range(cell_start[c], cell_start[c + 1]):
                        if cell_index[kk] < n_owned:
                            total += 1
    return total
