"""Momentum equation: internal (depth-gradient) force and Monaghan-type artificial viscosity.

Two forms, selectable per case (physics.md section 3):

variational (Bonet & Rodriguez-Paz 2005), acceleration of owned particle i
    Dv_i/Dt = -(g d / 2) sum_j m_j [ (h_i/alpha_i) grad_i W(x_ij, l_i) + (h_j/alpha_j) grad_i W(x_ij, l_j) ]
              - sum_j m_j Pi_ij (grad_i W(x_ij, l_i) + grad_i W(x_ij, l_j)) / 2

Vila (1999) with renormalisation (the paper's eq. 9), with w = m / h
    Dv_i/Dt = -(1/h_i) sum_j w_j [ (g h_i^2/2 + P_ij/2) B_i grad W(x_ij, l_i) + (g h_j^2/2 + P_ij/2) B_j grad W(x_ij, l_j) ]
    P_ij = h_i h_j Pi_ij (so that both forms carry the same viscous acceleration on a regular lattice),
    B_i = [ sum_j w_j grad_i W_ij (x) (x_j - x_i) ]^-1, identity where ill conditioned.

Artificial viscosity, approaching pairs only (v_ij . x_ij < 0):
    mu_ij = l_ij v_ij.x_ij / (r_ij^2 + eps l_ij^2),  Pi_ij = (-alpha_pi c_ij mu_ij + beta mu_ij^2) / h_ij
with l_ij, c_ij = sqrt(g h) and h_ij pair means (the paper's constants: alpha_pi in [0.5, 2], eps = 0.01).

With the elliptic kernel (aniso) grad W(x_ij, l_i) is dW/dr(r'_i, l_i)/r'_i M_i^-1 x_ij with the
stretched distance r'_i = sqrt(x_ij^T M_i^-1 x_ij) (kernels/anisotropic.py); M = I is the circular
kernel, the same arithmetic.

Pairs interact where r_ij < 2 max(l_i, l_j) (stretched distances with the elliptic kernel). Each pair is visited once, from the particle with the
larger support (ties: the lower index), searching its own radius 2 l; every local particle (owned
and ghost) searches, and the antisymmetric pair force is added to whichever of the two is owned.
So smoothing lengths can differ widely between neighbours (fronts) without widening the cells.
"""
import numpy as np

from parsw.kernels import njit
from parsw.kernels.anisotropic import stretch
from parsw.kernels.neighbours import cell_of, rings
from parsw.kernels.smoothing import kernel_df, kernel_dwdr, kernel_sigma


@njit
def viscosity_pi(dx, dy, dvx, dvy, r2, hsml_ij, c_ij, depth_ij, visc_alpha, visc_beta, visc_eps):
    """Monaghan artificial viscosity Pi_ij (zero for receding pairs)."""
    vdotx = dvx * dx + dvy * dy
    if vdotx >= 0.0:
        return 0.0
    mu = hsml_ij * vdotx / (r2 + visc_eps * hsml_ij * hsml_ij)
    return (-visc_alpha * c_ij * mu + visc_beta * mu * mu) / depth_ij


@njit
def _owns_pair(i, j, li, lj):
    """True when the search from i handles pair (i, j): i has the larger reach, ties by index."""
    return li > lj or (li == lj and i < j)


@njit
def accel_variational(x, y, vx, vy, mass, depth, hsml, alpha, minv, amax, aniso, n_owned, kind,
                      dim, g, visc_alpha, visc_beta, visc_eps,
                      x0, y0, cell, nx, ny, cell_start, cell_index, out_ax, out_ay):
    """Variational SWE-SPH acceleration of the owned particles. Returns interacting pairs counted.
    Per-particle factors (h/alpha, sqrt(g h), 1/l, sigma/l^(d+1)) are computed once, not per pair:
    dW/dr(r, l) = sigma f'(r/l) / l^(d+1)."""
    half_gd = 0.5 * g * dim
    npairs = 0
    out_ax[:n_owned] = 0.0
    out_ay[:n_owned] = 0.0
    visc = visc_alpha != 0.0 or visc_beta != 0.0
    n = x.shape[0]
    sigma = kernel_sigma(kind, dim)
    inv_l = np.empty(n)
    dscale = np.empty(n)
    ratio = np.empty(n)
    cel = np.empty(n)
    for i in range(n):
        inv_l[i] = 1.0 / hsml[i]
        dscale[i] = sigma * inv_l[i] ** (dim + 1)
        ratio[i] = depth[i] / alpha[i]
        cel[i] = np.sqrt(g * depth[i])
    for i in range(n):
        li = hsml[i]
        reach_i = li * amax[i]
        ix, iy = cell_of(x[i], y[i], x0, y0, cell, nx, ny)
        k = rings(2.0 * reach_i, cell)
        fi = ratio[i]
        ci = cel[i]
        lim2 = 4.0 * reach_i * reach_i
        for cx in range(max(ix - k, 0), min(ix + k + 1, nx)):
            for cy in range(max(iy - k, 0), min(iy + k + 1, ny)):
                c = cx * ny + cy
                for kk in range(cell_start[c], cell_start[c + 1]):
                    j = cell_index[kk]
                    if i >= n_owned and j >= n_owned:
                        continue
                    lj = hsml[j]
                    if not _owns_pair(i, j, reach_i, lj * amax[j]):
                        continue
                    dx = x[i] - x[j]
                    dy = y[i] - y[j]
                    r2 = dx * dx + dy * dy
                    if r2 >= lim2 or r2 == 0.0:
                        continue
                    ri, eix, eiy = stretch(dx, dy, minv, i, aniso)
                    rj, ejx, ejy = stretch(dx, dy, minv, j, aniso)
                    if ri >= 2.0 * li and rj >= 2.0 * lj:
                        continue
                    npairs += 1
                    # grad_i W(l_i) = gi * e_i
                    gi = dscale[i] * kernel_df(kind, dim, ri * inv_l[i]) / ri
                    gj = dscale[j] * kernel_df(kind, dim, rj * inv_l[j]) / rj
                    ci_ = half_gd * fi * gi
                    cj_ = half_gd * ratio[j] * gj
                    if visc:
                        pij = 0.5 * viscosity_pi(
                            dx, dy, vx[i] - vx[j], vy[i] - vy[j], r2, 0.5 * (li + lj),
                            0.5 * (ci + cel[j]), 0.5 * (depth[i] + depth[j]),
                            visc_alpha, visc_beta, visc_eps)
                        ci_ += pij * gi
                        cj_ += pij * gj
                    fx = ci_ * eix + cj_ * ejx
                    fy = ci_ * eiy + cj_ * ejy
                    if i < n_owned:
                        out_ax[i] -= mass[j] * fx
                        out_ay[i] -= mass[j] * fy
                    if j < n_owned:
                        out_ax[j] += mass[i] * fx
                        out_ay[j] += mass[i] * fy
    return npairs


@njit
def renormalisation_matrix(x, y, mass, depth, hsml, minv, amax, aniso, n_owned, kind, dim,
                           x0, y0, cell, nx, ny, cell_start, cell_index, out_b):
    """B_i = [sum_j w_j grad_i W(x_ij, l_i) (x) (x_j - x_i)]^-1 (row-major bxx, bxy, byx, byy),
    so that sum_j w_j (f_j - f_i) B_i grad_i W_ij is exact for linear f. In 1D byy = 1.
    Falls back to the identity where |det| < 1e-3 (trace/2)^2 or the 1D entry is not positive."""
    for i in range(n_owned):
        ix, iy = cell_of(x[i], y[i], x0, y0, cell, nx, ny)
        li = hsml[i]
        k = rings(2.0 * li * amax[i], cell)
        axx = 0.0
        axy = 0.0
        ayx = 0.0
        ayy = 0.0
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
                    gw = kernel_dwdr(kind, dim, r, li) / r
                    wj = mass[j] / depth[j]
                    gx = gw * ex
                    gy = gw * ey
                    # (x_j - x_i) = -(dx, dy)
                    axx -= wj * gx * dx
                    axy -= wj * gx * dy
                    ayx -= wj * gy * dx
                    ayy -= wj * gy * dy
        if dim == 1:
            out_b[i, 0] = 1.0 / axx if axx > 1e-12 else 1.0
            out_b[i, 1] = 0.0
            out_b[i, 2] = 0.0
            out_b[i, 3] = 1.0
            continue
        det = axx * ayy - axy * ayx
        tr = 0.5 * (axx + ayy)
        # ill-conditioned (a particle with one or collinear neighbours): fall back to I
        if tr <= 0.0 or abs(det) < 1e-3 * tr * tr:
            out_b[i, 0] = 1.0
            out_b[i, 1] = 0.0
            out_b[i, 2] = 0.0
            out_b[i, 3] = 1.0
        else:
            out_b[i, 0] = ayy / det
            out_b[i, 1] = -axy / det
            out_b[i, 2] = -ayx / det
            out_b[i, 3] = axx / det


@njit
def accel_vila(x, y, vx, vy, mass, depth, hsml, bmat, minv, amax, aniso, n_owned, kind, dim, g,
               visc_alpha, visc_beta, visc_eps,
               x0, y0, cell, nx, ny, cell_start, cell_index, out_ax, out_ay):
    """Vila / renormalised SWE-SPH acceleration of the owned particles. Returns interacting pairs."""
    npairs = 0
    out_ax[:n_owned] = 0.0
    out_ay[:n_owned] = 0.0
    visc = visc_alpha != 0.0 or visc_beta != 0.0
    for i in range(x.shape[0]):
        li = hsml[i]
        reach_i = li * amax[i]
        ix, iy = cell_of(x[i], y[i], x0, y0, cell, nx, ny)
        k = rings(2.0 * reach_i, cell)
        hi = depth[i]
        pi_ = 0.5 * g * hi * hi
        ci = np.sqrt(g * hi)
        lim2 = 4.0 * reach_i * reach_i
        for cx in range(max(ix - k, 0), min(ix + k + 1, nx)):
            for cy in range(max(iy - k, 0), min(iy + k + 1, ny)):
                c = cx * ny + cy
                for kk in range(cell_start[c], cell_start[c + 1]):
                    j = cell_index[kk]
                    if i >= n_owned and j >= n_owned:
                        continue
                    lj = hsml[j]
                    if not _owns_pair(i, j, reach_i, lj * amax[j]):
                        continue
                    dx = x[i] - x[j]
                    dy = y[i] - y[j]
                    r2 = dx * dx + dy * dy
                    if r2 >= lim2 or r2 == 0.0:
                        continue
                    ri, eix, eiy = stretch(dx, dy, minv, i, aniso)
                    rj, ejx, ejy = stretch(dx, dy, minv, j, aniso)
                    if ri >= 2.0 * li and rj >= 2.0 * lj:
                        continue
                    npairs += 1
                    hj = depth[j]
                    gi = kernel_dwdr(kind, dim, ri, li) / ri
                    gj = kernel_dwdr(kind, dim, rj, lj) / rj
                    pj = 0.5 * g * hj * hj
                    half_visc = 0.0
                    if visc:
                        half_visc = 0.5 * hi * hj * viscosity_pi(
                            dx, dy, vx[i] - vx[j], vy[i] - vy[j], r2, 0.5 * (li + lj),
                            0.5 * (ci + np.sqrt(g * hj)), 0.5 * (hi + hj), visc_alpha, visc_beta, visc_eps)
                    si = (pi_ + half_visc) * gi
                    sj = (pj + half_visc) * gj
                    # F = (P_i + V) B_i grad W(l_i) + (P_j + V) B_j grad W(l_j), grad W = g e
                    fx = si * (bmat[i, 0] * eix + bmat[i, 1] * eiy) + sj * (bmat[j, 0] * ejx + bmat[j, 1] * ejy)
                    fy = si * (bmat[i, 2] * eix + bmat[i, 3] * eiy) + sj * (bmat[j, 2] * ejx + bmat[j, 3] * ejy)
                    if i < n_owned:
                        out_ax[i] -= mass[j] / hj * fx / hi
                        out_ay[i] -= mass[j] / hj * fy / hi
                    if j < n_owned:
                        out_ax[j] += mass[i] / hi * fx / hj
                        out_ay[j] += mass[i] / hi * fy / hj
    return npairs


@njit
def accel_eta(x, y, vx, vy, mass, depth, hsml, eta, bmat, minv, amax, aniso, n_owned, kind, dim, g,
              visc_alpha, visc_beta, visc_eps,
              x0, y0, cell, nx, ny, cell_start, cell_index, out_ax, out_ay):
    """Well-balanced (surface-gradient) acceleration of the owned particles, bed slope included:

        Dv_i/Dt = -g sum_j w_j (eta_j - eta_i) B_i grad_i W(x_ij, l_i) - sum_j m_j Pi_ij grad_i W(x_ij, l_i)

    with eta = h + b, w_j = m_j / h_j and the renormalisation B_i (renormalisation_matrix): exact
    (zero) for still water over any bed, first-order consistent for -g grad eta (physics.md 3, the
    lake-at-rest-exact alternative). Not pairwise antisymmetric: momentum is conserved only to the
    accuracy of the gradient. Gather form over each owned particle's own support. Returns pairs."""
    npairs = 0
    visc = visc_alpha != 0.0 or visc_beta != 0.0
    for i in range(n_owned):
        li = hsml[i]
        ix, iy = cell_of(x[i], y[i], x0, y0, cell, nx, ny)
        k = rings(2.0 * li * amax[i], cell)
        ci = np.sqrt(g * depth[i])
        sx = 0.0
        sy = 0.0
        vxs = 0.0
        vys = 0.0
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
                    npairs += 1
                    gw = kernel_dwdr(kind, dim, r, li) / r
                    gx = gw * ex
                    gy = gw * ey
                    de = (eta[j] - eta[i]) * mass[j] / depth[j]
                    sx += de * gx
                    sy += de * gy
                    if visc:
                        lj = hsml[j]
                        pij = viscosity_pi(dx, dy, vx[i] - vx[j], vy[i] - vy[j], dx * dx + dy * dy,
                                           0.5 * (li + lj), 0.5 * (ci + np.sqrt(g * depth[j])),
                                           0.5 * (depth[i] + depth[j]), visc_alpha, visc_beta,
                                           visc_eps)
                        vxs += mass[j] * pij * gx
                        vys += mass[j] * pij * gy
        out_ax[i] = -g * (bmat[i, 0] * sx + bmat[i, 1] * sy) - vxs
        out_ay[i] = -g * (bmat[i, 2] * sx + bmat[i, 3] * sy) - vys
    return npairs
