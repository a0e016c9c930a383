"""SPH interpolation of depth and velocity at arbitrary points (scatter form):

    S(p) = sum_j w_j W(|p - x_j|, l_j)  (w_j = m_j / h_j),   H(p) = sum_j m_j W(|p - x_j|, l_j)
    h(p) = H / S where S >= 1/2 (Shepard: exact for still water, free of the lattice aliasing of H),
           H     where S < 1/2 (the fading edge of the wet area; 0 on dry ground)
    v(p) = sum_j m_j v_j W / H  (depth-weighted mean)"""
import numpy as np

from parsw.kernels import njit
from parsw.kernels.neighbours import cell_of
from parsw.kernels.smoothing import kernel_w


@njit
def interpolate_points(px, py, x, y, vx, vy, mass, depth, hsml, kind, dim,
                       x0, y0, cell, nx, ny, cell_start, cell_index, out_depth, out_vx, out_vy):
    """Depth and velocity at points (px, py) from particles binned with cell >= 2 max l."""
    for p in range(px.shape[0]):
        ix, iy = cell_of(px[p], py[p], x0, y0, cell, nx, ny)
        # points outside the grid by more than one cell see no particle
        if (px[p] < x0 - cell or px[p] > x0 + (nx + 1) * cell
                or py[p] < y0 - cell or py[p] > y0 + (ny + 1) * cell):
            out_depth[p] = 0.0
            out_vx[p] = 0.0
            out_vy[p] = 0.0
            continue
        h = 0.0
        sw = 0.0
        qx = 0.0
        qy = 0.0
        for cx in range(max(ix - 1, 0), min(ix + 2, nx)):
            for cy in range(max(iy - 1, 0), min(iy + 2, ny)):
                c = cx * ny + cy
                for k in range(cell_start[c], cell_start[c + 1]):
                    j = cell_index[k]
                    dx = px[p] - x[j]
                    dy = py[p] - y[j]
                    r = np.sqrt(dx * dx + dy * dy)
                    if r < 2.0 * hsml[j]:
                        wk = kernel_w(kind, dim, r, hsml[j])
                        w = mass[j] * wk
                        sw += mass[j] / depth[j] * wk
                        h += w
                        qx += w * vx[j]
                        qy += w * vy[j]
        out_depth[p] = h / sw if sw >= 0.5 else h
        out_vx[p] = qx / h if h > 0.0 else 0.0
        out_vy[p] = qy / h if h > 0.0 else 0.0
