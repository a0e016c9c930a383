"""SPH interpolation of depth and velocity at arbitrary points (scatter form):

    S(p) = sum_j w_j W(|p - x_j|, l_j)  (w_j = m_j / h_j),   H(p) = sum_j m_j W(|p - x_j|, l_j)
    h(p) = H / S where S >= 1/2 (Shepard: exact for still water, free of the lattice aliasing of H),
           H     where S < 1/2 (the fading edge of the wet area; 0 on dry ground)
    v(p) = sum_j m_j v_j W / H  (depth-weighted mean)

The sums are additive over particles, so each rank can add its own particles' share
(point_sums) and a sum over ranks followed by finish_points gives the same answer wherever the
point lies."""
import numpy as np

from parsw.kernels import njit
from parsw.kernels.anisotropic import metric_distance
from parsw.kernels.neighbours import box_cells
from parsw.kernels.smoothing import kernel_w


@njit
def point_sums(px, py, x, y, vx, vy, vol, depth, hsml, minv, aniso, kind, dim, grid, out, extra):
    """Adds (H, S, H vx, H vy, sum_j w_j f_j W) at points (px, py) to out (npts, 5), f = extra
    (e.g. the surface elevation: Shepard-interpolated as F / S), from particles binned with
    cell >= 2 max l a_max (the box of one cell around each point searched). With aniso, W is each
    particle's elliptic kernel (stretched distance with its M_j^-1, kernels/anisotropic.py)."""
    x0, y0, cell, nx, ny = grid.x0, grid.y0, grid.cell, grid.nx, grid.ny
    start, index = grid.start, grid.index
    for p in range(px.shape[0]):
        # points outside the grid by more than one cell see no particle
        if (px[p] < x0 - cell or px[p] > x0 + (nx + 1) * cell
                or py[p] < y0 - cell or py[p] > y0 + (ny + 1) * cell):
            continue
        cx0, cx1, cy0, cy1 = box_cells(grid, px[p], py[p], cell, cell)
        for cx in range(cx0, cx1 + 1):
            for k in range(start[cx * ny + cy0], start[cx * ny + cy1 + 1]):
                j = index[k]
                dx = px[p] - x[j]
                dy = py[p] - y[j]
                if aniso:
                    r = metric_distance(dx, dy, minv[j, 0], minv[j, 1], minv[j, 2])
                else:
                    r = np.sqrt(dx * dx + dy * dy)
                if r < 2.0 * hsml[j]:
                    wk = kernel_w(kind, dim, r, hsml[j])
                    w = vol[j] * wk
                    out[p, 0] += w
                    out[p, 1] += vol[j] / depth[j] * wk
                    out[p, 2] += w * vx[j]
                    out[p, 3] += w * vy[j]
                    out[p, 4] += vol[j] / depth[j] * wk * extra[j]


@njit
def finish_points(sums, out_depth, out_vx, out_vy):
    """Depth and velocity from the summed (H, S, H vx, H vy); 0 where no particle reaches."""
    for p in range(sums.shape[0]):
        h, s = sums[p, 0], sums[p, 1]
        out_depth[p] = h / s if s >= 0.5 else h
        out_vx[p] = sums[p, 2] / h if h > 0.0 else 0.0
        out_vy[p] = sums[p, 3] / h if h > 0.0 else 0.0
