"""Anisotropic (elliptic) kernel support (Owen et al. 1998 ASPH; the paper's section 3.5;
physics.md section 7).

The smoothing tensor is L = l A with det A = 1: the size l comes from the depth solve exactly as
for the circular kernel, the shape is the metric M = A A^T (symmetric, det M = 1), stored as
(mxx, mxy, myy). With q = |A^-1 x| / l = sqrt(x^T M^-1 x) / l:

    W(x, L) = sigma_2 f(q) / l^2,    grad W = sigma_2 f'(q) / (q l^3) ... = dW/dr(r', l) / r' M^-1 x

with r' = sqrt(x^T M^-1 x) (the stretched distance) and M^-1 = adj(M) since det M = 1. M = I is the
circular kernel exactly. The support is the ellipse r' < 2 l, whose longest semi-axis is 2 l a_max,
a_max = sqrt(largest eigenvalue of M).

Shape evolution: dM/dt = G M + M G^T with G = grad v (renormalised), renormalised to det M = 1,
with the axis ratio a_max / a_min = a_max^2 limited to kappa."""
import numpy as np

from parsw.kernels import njit
from parsw.kernels.neighbours import cell_of, rings
from parsw.kernels.smoothing import kernel_dwdr


@njit
def metric_distance(dx, dy, ixx, ixy, iyy):
    """r' = sqrt(x^T M^-1 x) for M^-1 = [[ixx, ixy], [ixy, iyy]]."""
    return np.sqrt(dx * dx * ixx + 2.0 * dx * dy * ixy + dy * dy * iyy)


@njit
def stretch(dx, dy, minv, i, aniso):
    """(r', e) for pair offset x_ij = (dx, dy) seen by particle i: r' = sqrt(x^T M_i^-1 x) and
    e = M_i^-1 x_ij, so that grad_i W = dW/dr(r', l_i) / r' e; with aniso False, (|x|, x)."""
    if aniso:
        ex = minv[i, 0] * dx + minv[i, 1] * dy
        ey = minv[i, 1] * dx + minv[i, 2] * dy
        return metric_distance(dx, dy, minv[i, 0], minv[i, 1], minv[i, 2]), ex, ey
    return np.sqrt(dx * dx + dy * dy), dx, dy


@njit
def inverse_metric(m, out_inv, out_amax):
    """M^-1 = adj(M) (det M = 1) rows (ixx, ixy, iyy), and a_max = sqrt(lambda_max(M))."""
    for i in range(m.shape[0]):
        a, b, c = m[i, 0], m[i, 1], m[i, 2]
        out_inv[i, 0] = c
        out_inv[i, 1] = -b
        out_inv[i, 2] = a
        half_tr = 0.5 * (a + c)
        lam = half_tr + np.sqrt(max(half_tr * half_tr - (a * c - b * b), 0.0))
        out_amax[i] = np.sqrt(lam)


@njit
def velocity_gradient(x, y, vx, vy, mass, depth, hsml, bmat, minv, amax, n_owned, kind, aniso,
                      x0, y0, cell, nx, ny, cell_start, cell_index, out_g):
    """G_i = sum_j w_j (v_j - v_i) (x) B_i grad_i W_ij, rows (gxx, gxy, gyx, gyy), G_ab = dv_a/dx_b;
    exact for linear v (with the renormalisation B of momentum.renormalisation_matrix)."""
    for i in range(n_owned):
        ix, iy = cell_of(x[i], y[i], x0, y0, cell, nx, ny)
        li = hsml[i]
        k = rings(2.0 * li * amax[i], cell)
        gxx = 0.0
        gxy = 0.0
        gyx = 0.0
        gyy = 0.0
        for cx in range(max(ix - k, 0), min(ix + k + 1, nx)):
            for cy in range(max(iy - k, 0), min(iy + k + 1, ny)):
                c = cx * ny + cy
                for kk in range(cell_start[c], cell_start[c + 1]):
                    j = cell_index[kk]
                    if j == i:
                        continue
                    dx = x[i] - x[j]
                    dy = y[i] - y[j]
                    r, ex, ey = stretch(dx, dy, minv, i, aniso)
                    if r >= 2.0 * li or r == 0.0:
                        continue
                    gw = kernel_dwdr(kind, 2, r, li) / r
                    wx = gw * (bmat[i, 0] * ex + bmat[i, 1] * ey)
                    wy = gw * (bmat[i, 2] * ex + bmat[i, 3] * ey)
                    wj = mass[j] / depth[j]
                    du = vx[j] - vx[i]
                    dv = vy[j] - vy[i]
                    gxx += wj * du * wx
                    gxy += wj * du * wy
                    gyx += wj * dv * wx
                    gyy += wj * dv * wy
        out_g[i, 0] = gxx
        out_g[i, 1] = gxy
        out_g[i, 2] = gyx
        out_g[i, 3] = gyy


@njit
def evolve_metric(m, grad, n, dt, kappa):
    """M <- (I + dt G) M (I + dt G)^T, scaled to det M = 1, axis ratio limited to kappa
    (eigenvalues of M at most kappa and at least 1/kappa, eigenvectors kept)."""
    for i in range(n):
        a, b, c = m[i, 0], m[i, 1], m[i, 2]
        f00 = 1.0 + dt * grad[i, 0]
        f01 = dt * grad[i, 1]
        f10 = dt * grad[i, 2]
        f11 = 1.0 + dt * grad[i, 3]
        # F M F^T for symmetric M = [[a, b], [b, c]]
        p00 = f00 * a + f01 * b
        p01 = f00 * b + f01 * c
        p10 = f10 * a + f11 * b
        p11 = f10 * b + f11 * c
        a2 = p00 * f00 + p01 * f01
        b2 = p00 * f10 + p01 * f11
        c2 = p10 * f10 + p11 * f11
        det = a2 * c2 - b2 * b2
        if not det > 0.0:
            m[i, 0] = 1.0
            m[i, 1] = 0.0
            m[i, 2] = 1.0
            continue
        s = 1.0 / np.sqrt(det)
        a2 *= s
        b2 *= s
        c2 *= s
        half_tr = 0.5 * (a2 + c2)
        lam = half_tr + np.sqrt(max(half_tr * half_tr - 1.0, 0.0))   # largest eigenvalue, det 1
        if lam > kappa:
            # M = lam e e^T + (1/lam) (I - e e^T) -> kappa e e^T + (1/kappa)(I - e e^T)
            # eigenvector of lam: (lam - c, b) or (b, lam - a), whichever is not round-off
            if a2 >= c2:
                ex, ey = lam - c2, b2
            else:
                ex, ey = b2, lam - a2
            nrm = np.sqrt(ex * ex + ey * ey)
            ex /= nrm
            ey /= nrm
            lo = 1.0 / kappa
            a2 = lo + (kappa - lo) * ex * ex
            b2 = (kappa - lo) * ex * ey
            c2 = lo + (kappa - lo) * ey * ey
        m[i, 0] = a2
        m[i, 1] = b2
        m[i, 2] = c2
