"""Per-cell maxima of particle values on a regular raster (the flood map), and point samples of
cell-centred grids: bilinear (the DEM) or the holding cell's value (friction maps)."""
import numpy as np

from parsw.kernels import njit


@njit
def raster_max(x, y, values, radius, n, x0, y0, cell, nx, ny, out):
    """out[k, c] = max(out[k, c], values[k, i]) for every layer k over the cells c whose centre
    lies within radius[i] of particle i, and the cell holding particle i.

    radius is the particle's footprint (half its spacing, sqrt(m/h)/2 in 2D), so that a wet area
    sampled by particles sparser than the raster still maps without holes. Raster cell (ix, iy)
    covers [x0 + ix cell, x0 + (ix + 1) cell) x [y0 + iy cell, ...); out is (K, nx, ny)."""
    nk = values.shape[0]
    for i in range(n):
        fx = (x[i] - x0) / cell
        fy = (y[i] - y0) / cell
        r = radius[i] / cell
        ix0 = max(int(np.floor(fx - r - 0.5)), 0)
        ix1 = min(int(np.floor(fx + r + 0.5)), nx - 1)
        iy0 = max(int(np.floor(fy - r - 0.5)), 0)
        iy1 = min(int(np.floor(fy + r + 0.5)), ny - 1)
        cx = int(np.floor(fx))
        cy = int(np.floor(fy))
        for ix in range(ix0, ix1 + 1):
            for iy in range(iy0, iy1 + 1):
                dx = ix + 0.5 - fx
                dy = iy + 0.5 - fy
                if dx * dx + dy * dy <= r * r or (ix == cx and iy == cy):
                    for k in range(nk):
                        if values[k, i] > out[k, ix, iy]:
                            out[k, ix, iy] = values[k, i]


@njit
def _cell(x, y, x0, y0, cx, cy, nx, ny):
    """Bilinear stencil of a point on a node grid, clamped: (i, j, i + 1, j + 1, tx, ty)."""
    fx = min(max((x - x0) / cx, 0.0), nx - 1.0)
    fy = min(max((y - y0) / cy, 0.0), ny - 1.0)
    i = min(int(fx), max(nx - 2, 0))
    j = min(int(fy), max(ny - 2, 0))
    return i, j, min(i + 1, nx - 1), min(j + 1, ny - 1), fx - i, fy - j


@njit
def bilinear_bed(z, gx, gy, x0, y0, cx, cy, x, y, out):
    """Adds a raster bed at points to out (6, n) = (b, bx, by, bxx, bxy, byy).

    z, gx, gy are (nx, ny) grids of cell-centred values (gx, gy: central-difference gradients),
    node (i, j) at (x0 + i cx, y0 + j cy), points clamped to the grid. b is bilinear in z, the
    gradient bilinear in (gx, gy) (continuous), the Hessian the exact derivative of that bilinear
    gradient (piecewise linear, bxy from d(bx)/dy)."""
    nx, ny = z.shape
    for k in range(x.shape[0]):
        i, j, i1, j1, tx, ty = _cell(x[k], y[k], x0, y0, cx, cy, nx, ny)
        w00 = (1 - tx) * (1 - ty)
        w10 = tx * (1 - ty)
        w01 = (1 - tx) * ty
        w11 = tx * ty
        out[0, k] += w00 * z[i, j] + w10 * z[i1, j] + w01 * z[i, j1] + w11 * z[i1, j1]
        out[1, k] += w00 * gx[i, j] + w10 * gx[i1, j] + w01 * gx[i, j1] + w11 * gx[i1, j1]
        out[2, k] += w00 * gy[i, j] + w10 * gy[i1, j] + w01 * gy[i, j1] + w11 * gy[i1, j1]
        if nx > 1:
            out[3, k] += ((1 - ty) * (gx[i1, j] - gx[i, j]) + ty * (gx[i1, j1] - gx[i, j1])) / cx
        if ny > 1:
            out[4, k] += ((1 - tx) * (gx[i, j1] - gx[i, j]) + tx * (gx[i1, j1] - gx[i1, j])) / cy
            out[5, k] += ((1 - tx) * (gy[i, j1] - gy[i, j]) + tx * (gy[i1, j1] - gy[i1, j])) / cy


@njit
def bilinear(z, x0, y0, cx, cy, x, y, out):
    """out[k] = bilinear interpolation of the cell-centred grid z (node (i, j) at
    (x0 + i cx, y0 + j cy)) at (x[k], y[k]), points clamped to the grid."""
    nx, ny = z.shape
    for k in range(x.shape[0]):
        i, j, i1, j1, tx, ty = _cell(x[k], y[k], x0, y0, cx, cy, nx, ny)
        out[k] = ((1 - tx) * (1 - ty) * z[i, j] + tx * (1 - ty) * z[i1, j]
                  + (1 - tx) * ty * z[i, j1] + tx * ty * z[i1, j1])


@njit
def nearest(z, x0, y0, cx, cy, x, y, out):
    """out[k] = z[i, j] of the cell holding (x[k], y[k]): cell (i, j) of the cell-centred grid z
    (centre (x0 + i cx, y0 + j cy)) spans [x0 + (i - 1/2) cx, x0 + (i + 1/2) cx) along x (and
    likewise along y), i = floor((x - x0) / cx + 1/2); points clamped to the grid."""
    nx, ny = z.shape
    for k in range(x.shape[0]):
        i = min(max(int(np.floor((x[k] - x0) / cx + 0.5)), 0), nx - 1)
        j = min(max(int(np.floor((y[k] - y0) / cy + 0.5)), 0), ny - 1)
        out[k] = z[i, j]
