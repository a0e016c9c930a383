"""Per-cell maxima of particle values on a regular raster (the flood map)."""
import numpy as np

from parsw.kernels import njit


@njit
def raster_max(x, y, value_a, value_b, radius, n, x0, y0, cell, nx, ny, out_a, out_b):
    """out_a[c] = max(out_a[c], value_a[i]) (same for b) over the cells c whose centre lies within
    radius[i] of particle i, and the cell holding particle i.

    radius is the particle's footprint (half its spacing, sqrt(m/h)/2 in 2D), so that a wet area
    sampled by particles sparser than the raster still maps without holes. Raster cell (ix, iy)
    covers [x0 + ix cell, x0 + (ix + 1) cell) x [y0 + iy cell, ...); out arrays are (nx, ny)."""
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
                    if value_a[i] > out_a[ix, iy]:
                        out_a[ix, iy] = value_a[i]
                    if value_b[i] > out_b[ix, iy]:
                        out_b[ix, iy] = value_b[i]
