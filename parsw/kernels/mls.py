"""Moving least squares (Dilts 1999) with a linear basis, for remapping particle fields onto
new points (periodic redistribution, physics.md 8 step 3):

    p_j = [1, (x_j - x_k)/D, (y_j - y_k)/D]      (1D: the first two; D scales the basis)
    M_k = sum_j w_j W_kj p_j p_j^T,   b_k = sum_j w_j W_kj p_j phi_j,   w_j = m_j / h_j
    phi(x_k) = first entry of M_k^-1 b_k

which reproduces every linear field exactly. W_kj is particle j's own kernel (scatter form,
smoothing length l_j, and its elliptic shape with aniso). Where M_k is ill conditioned
(det M_k / prod diag M_k < rcond: one-sided or collinear neighbours at a front) the Shepard value
sum_j w_j W_kj phi_j / S_k is used instead, S_k = M_k[0, 0] being the Shepard sum. Source:
Dilts, Int. J. Numer. Meth. Engng 44 (1999) 1115; the shallow-water use: Vacondio et al. 2013."""
import numpy as np

from parsw.kernels import njit
from parsw.kernels.anisotropic import metric_distance
from parsw.kernels.neighbours import box_cells
from parsw.kernels.smoothing import kernel_w


@njit
def mls_points(px, py, x, y, f, vol, depth, hsml, minv, aniso, kind, dim, scale, rcond, grid,
               out, out_s, out_mls, out_t):
    """MLS values out (npts, nf) of the particle fields f (n, nf) at points (px, py); out_s the
    Shepard sums S_k, out_mls 1 where the linear MLS was used, 0 where Shepard (or no particle:
    out = 0, S = 0); out_t (npts, 3) the second moments (M_11, M_12, M_22) of the offsets, the
    spread of the neighbours around the point. Particles binned with cell >= 2 max l a_max (the box
    of one cell around each point searched)."""
    x0, y0, cell, nx, ny = grid.x0, grid.y0, grid.cell, grid.nx, grid.ny
    start, index = grid.start, grid.index
    nf = f.shape[1]
    nb = dim + 1
    m = np.zeros((3, 3))
    b = np.zeros((3, nf))
    pv = np.zeros(3)
    for k in range(px.shape[0]):
        m[:, :] = 0.0
        b[:, :] = 0.0
        out_s[k] = 0.0
        out_mls[k] = 0
        for q in range(nf):
            out[k, q] = 0.0
        if (px[k] < x0 - cell or px[k] > x0 + (nx + 1) * cell
                or py[k] < y0 - cell or py[k] > y0 + (ny + 1) * cell):
            continue
        cx0, cx1, cy0, cy1 = box_cells(grid, px[k], py[k], cell, cell)
        for cx in range(cx0, cx1 + 1):
            for s in range(start[cx * ny + cy0], start[cx * ny + cy1 + 1]):
                j = index[s]
                dx = x[j] - px[k]
                dy = y[j] - py[k]
                if aniso:
                    r = metric_distance(dx, dy, minv[j, 0], minv[j, 1], minv[j, 2])
                else:
                    r = np.sqrt(dx * dx + dy * dy)
                if r >= 2.0 * hsml[j]:
                    continue
                wk = vol[j] / depth[j] * kernel_w(kind, dim, r, hsml[j])
                pv[0] = 1.0
                pv[1] = dx / scale
                pv[2] = dy / scale
                for a in range(nb):
                    for c2 in range(nb):
                        m[a, c2] += wk * pv[a] * pv[c2]
                    for q in range(nf):
                        b[a, q] += wk * pv[a] * f[j, q]
        s0 = m[0, 0]
        out_s[k] = s0
        out_t[k, 0] = m[1, 1]
        out_t[k, 1] = m[1, 2]
        out_t[k, 2] = m[2, 2]
        if s0 <= 0.0:
            continue
        if dim == 1:
            det = m[0, 0] * m[1, 1] - m[0, 1] * m[0, 1]
            diag = m[0, 0] * m[1, 1]
            if diag > 0.0 and det > rcond * diag:
                out_mls[k] = 1
                for q in range(nf):          # first row of M^-1 times b
                    out[k, q] = (m[1, 1] * b[0, q] - m[0, 1] * b[1, q]) / det
        else:
            c00 = m[1, 1] * m[2, 2] - m[1, 2] * m[1, 2]
            c01 = m[0, 2] * m[1, 2] - m[0, 1] * m[2, 2]
            c02 = m[0, 1] * m[1, 2] - m[0, 2] * m[1, 1]
            det = m[0, 0] * c00 + m[0, 1] * c01 + m[0, 2] * c02
            diag = m[0, 0] * m[1, 1] * m[2, 2]
            if diag > 0.0 and det > rcond * diag:
                out_mls[k] = 1
                for q in range(nf):          # first row of M^-1 = cofactors / det (M symmetric)
                    out[k, q] = (c00 * b[0, q] + c01 * b[1, q] + c02 * b[2, q]) / det
        if out_mls[k] == 0:
            for q in range(nf):
                out[k, q] = b[0, q] / s0


@njit
def remap_shares(x, y, vol, vx, vy, hsml, minv, aniso, kind, dim, ox, oy, dx, dy, nx, ny, per_x,
                 per_y, admit, i0, j0, out_m, out_mx, out_my):
    """Each particle's volume and momentum shared among the lattice nodes in its support, by
    its own kernel normalised over them (a partition of unity per particle, so the remap is
    locally conservative; the remeshing of vortex methods, Cottet & Koumoutsakos 2000):

        phi_jk = W(x_k - x_j, l_j) / sum_k' W(x_k' - x_j, l_j),
        m_k = sum_j m_j phi_jk,   (m v)_k = sum_j m_j v_j phi_jk

    over the nodes (ox + i dx, oy + j dy) of an nx by ny lattice (indices wrap along a periodic
    axis, per_x / per_y). admit[i - i0, j - j0]: 0 where node (i, j) cannot hold water (an
    obstacle), its index + 1 into out_* where it is one of this rank's nodes, -1 otherwise; a
    node outside the admit window is admissible and not this rank's. The shares are added into
    out_m, out_mx, out_my."""
    ni, nj = admit.shape
    for p in range(x.shape[0]):
        l = hsml[p]
        if aniso:
            a, b, c = minv[p, 0], minv[p, 1], minv[p, 2]
            det = a * c - b * b
            ex = 2.0 * l * np.sqrt(c / det)
            ey = 2.0 * l * np.sqrt(a / det)
        else:
            ex = 2.0 * l
            ey = 2.0 * l
        ia = int(np.ceil((x[p] - ex - ox) / dx))
        ib = int(np.floor((x[p] + ex - ox) / dx))
        ja, jb = 0, 0
        if dim == 2:
            ja = int(np.ceil((y[p] - ey - oy) / dy))
            jb = int(np.floor((y[p] + ey - oy) / dy))
        s = 0.0
        for rnd in range(2):
            for i in range(ia, ib + 1):
                if i < 0 or i >= nx:
                    if not per_x:
                        continue
                for j in range(ja, jb + 1):
                    if j < 0 or j >= ny:
                        if not per_y:
                            continue
                    iw = i % nx
                    jw = j % ny
                    li = iw - i0
                    lj = jw - j0
                    code = -1
                    if 0 <= li < ni and 0 <= lj < nj:
                        code = admit[li, lj]
                        if code == 0:
                            continue
                    ddx = ox + i * dx - x[p]
                    ddy = (oy + j * dy - y[p]) if dim == 2 else 0.0
                    if aniso:
                        r = metric_distance(ddx, ddy, minv[p, 0], minv[p, 1], minv[p, 2])
                    else:
                        r = np.sqrt(ddx * ddx + ddy * ddy)
                    if r >= 2.0 * l:
                        continue
                    w = kernel_w(kind, dim, r, l)
                    if rnd == 0:
                        s += w
                    elif code > 0:
                        k = code - 1
                        share = vol[p] * w / s
                        out_m[k] += share
                        out_mx[k] += share * vx[p]
                        out_my[k] += share * vy[p]
            if s <= 0.0:
                break
