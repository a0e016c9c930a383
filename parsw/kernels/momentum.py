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
    mu_ij = l_ij v_ij.x_ij / (r_ij^2 + eps l_ij^2),  Pi_ij = (-alpha_ij c_ij mu_ij + beta s_ij a_ij^2) / h_ij
(a_ij = -v_ij.x_ij / r_ij the closing speed, s_ij its supersonic ramp: viscosity_pi)
with l_ij, c_ij = sqrt(g h) and h_ij pair means (the paper's constants: alpha_pi in [0.5, 2], eps = 0.01)
and alpha_ij = alpha_pi (s_i + s_j) / 2, s the per-particle viscosity switch in [0, 1] (vswitch;
physics.ShallowWater.switch: 1 everywhere without a switch).

With the elliptic kernel (aniso) grad W(x_ij, l_i) is dW/dr(r'_i, l_i)/r'_i M_i^-1 x_ij with the
stretched distance r'_i = sqrt(x_ij^T M_i^-1 x_ij) (kernels/anisotropic.py); M = I is the circular
kernel, the same arithmetic.

Pairs interact where r'_i < 2 l_i or r'_j < 2 l_j (stretched distances with the elliptic kernel).
Every local particle (owned and ghost) searches the box around its own support (Support.bx, by;
neighbours.box_cells); an interacting pair has j in i's box or i in j's box, and is handled once:
by i when j is in i's box, unless i is in j's box as well and j < i. The antisymmetric pair force
is added to whichever of the two is owned. So smoothing lengths and shapes can differ widely
between neighbours (fronts, stretched kernels) without widening the cells. The gather sweeps
(the renormalisation, the eta-gradient forms) visit, for each owned i, the j in its own support
r'_i < 2 l_i. Every sweep takes its pairs from pairs_of, which applies these rules.

Kernel arguments: the local arrays, then the records Support (supports), Grid (cell list) and Sph
(numerics) of kernels/records.py.

Every force sweep also returns the continuity rate of the owned particles (out_rate)
    rate_i = sum_j m_j (v_i - v_j) . grad_i W(x_ij, l_i),
so that d ln h_i / dt = d rate_i / alpha_i (Rodriguez-Paz & Bonet 2005; physics.md 2): the next
depth solve starts from h exp(dt d rate / alpha) and Newton-Raphson needs about one iteration less.
"""
import numpy as np

from parsw.kernels import njit
from parsw.kernels.anisotropic import metric_apply, stretch
from parsw.kernels.neighbours import box_cells
from parsw.kernels.smoothing import kernel_df, kernel_sigma


@njit
def viscosity_pi(dx, dy, dvx, dvy, r2, hsml_ij, c_ij, depth_ij, visc_alpha, visc_beta, visc_eps):
    """Artificial viscosity Pi_ij of an approaching pair (zero for receding pairs):

        Pi_ij = (-alpha c_ij mu_ij + beta s_ij a_ij^2) / h_ij,   mu_ij = l_ij v_ij.x_ij / (r^2 + eps l_ij^2)

    the linear term Monaghan's (the paper's), the quadratic one on the pair's closing speed
    a_ij = -v_ij.x_ij / r_ij (the w_ij^2 of Monaghan's signal-velocity viscosity, J. Comput. Phys.
    136, 1997) for supersonic pairs only: s_ij = min(1, max(0, a_ij / c_ij - 1)), 0 for a pair
    closing slower than the wave speed (bores, waves: the linear term alone), 1 from twice it (a
    thin fast sheet slamming into a wall or into water reflected from it, where the linear term,
    c small, lets the particles bounce through each other)."""
    vdotx = dvx * dx + dvy * dy
    if vdotx >= 0.0:
        return 0.0
    mu = hsml_ij * vdotx / (r2 + visc_eps * hsml_ij * hsml_ij)
    pi = -visc_alpha * c_ij * mu
    if visc_beta != 0.0:
        a = -vdotx / np.sqrt(r2)
        s = a / c_ij - 1.0 if c_ij > 0.0 else 1.0
        if s > 0.0:
            pi += visc_beta * min(s, 1.0) * a * a
    return pi / depth_ij


@njit
def pair_alpha(num, s_i, s_j, dx, dy, dvx, dvy, r2, c_ij):
    """alpha_ij of a pair: alpha (s_i + s_j) / 2 from the particles' switches, and at least
    alpha min(1, a_ij / (c_ij K_p)) from the pair's own approach speed a_ij = -v_ij . x_ij / r_ij
    when the switch is on (num.pair_scale = K_p > 0): two particles closing in on each other at a
    fair fraction of the wave speed always get the full viscosity, whatever the flow around them
    does (a thinning sheet slamming into a wall: without it they pair and the depth diverges)."""
    a = num.visc_alpha * 0.5 * (s_i + s_j)
    if num.pair_scale > 0.0:
        appr = -(dvx * dx + dvy * dy) / np.sqrt(r2)
        sp = appr / (c_ij * num.pair_scale + 1e-300)
        if sp > 1.0:
            sp = 1.0
        if num.visc_alpha * sp > a:
            a = num.visc_alpha * sp
    return a


@njit(inline="always")
def half_viscous_pressure(num, dx, dy, dvx, dvy, r2, l_i, l_j, c_i, c_j, h_i, h_j, s_i, s_j):
    """The viscous pressure term of a Vila pair, half of h_i h_j Pi_ij:

        V_ij = h_i h_j Pi_ij(l_ij, c_ij, h_ij, alpha_ij) / 2,  l_ij, c_ij, h_ij the pair's means

    (viscosity_pi, with alpha_ij from pair_alpha), added to both particles' pressures in the
    Vila and Vila-MUSCL sweeps."""
    c_ij = 0.5 * (c_i + c_j)
    return 0.5 * h_i * h_j * viscosity_pi(
        dx, dy, dvx, dvy, r2, 0.5 * (l_i + l_j), c_ij, 0.5 * (h_i + h_j),
        pair_alpha(num, s_i, s_j, dx, dy, dvx, dvy, r2, c_ij), num.visc_beta, num.visc_eps)


@njit
def _grad_factors(hsml, kind, dim, n):
    """Per-particle 1/l and sigma / l^(d+1): dW/dr(r, l) = sigma f'(r/l) / l^(d+1)."""
    sigma = kernel_sigma(kind, dim)
    inv_l = np.empty(n)
    dscale = np.empty(n)
    for i in range(n):
        inv_l[i] = 1.0 / hsml[i]
        dscale[i] = sigma * inv_l[i] ** (dim + 1)
    return inv_l, dscale


PAIR_GEOMETRY = 4      # columns of a pair's row in pairs_of's out_geo: dx, dy, r'_i, r'_j


@njit
def pair_buffers(grid):
    """(out_j, out_geo) for pairs_of, allocated once per sweep: as long as the binned set (a
    support box can hold every particle); only the rows of one particle's pairs are written."""
    n = grid.index.shape[0]
    return np.empty(n, np.int64), np.empty((n, PAIR_GEOMETRY))


@njit(inline="always")
def pairs_of(i, x, y, sup, grid, n_owned, mutual, out_j, out_geo):
    """The pairs that local particle i handles in a sweep, in the order of the cell list over
    i's support box (neighbours.box_cells, then the cells column by column): the partners j
    into out_j[:n] and each pair's geometry into out_geo[:n] (read it with pair_geometry);
    returns n. Row k holds x_ij = (dx, dy) = x_i - x_j and the stretched distances r'_i, r'_j
    (stretch: sqrt(x_ij^T M^-1 x_ij), |x_ij| with the circular kernel).

    mutual (the pairwise force sweeps, i any local particle): j != i, not both ghosts (index >=
    n_owned), j in i's box (|dx| < bx_i, |dy| < by_i), the pair i's unless i is in j's box as
    well and j < i (then j handles it: each pair once), r2 = |x_ij|^2 > 0 (coincident particles
    do not interact), and r'_i < 2 l_i or r'_j < 2 l_j.
    not mutual (the gather sweeps, i owned): j != i in i's box with 0 < r'_i < 2 l_i (r'_j is not
    written).

    Inlined into each sweep and called once per particle, so that the arrays come out of the
    records once per particle (a call per candidate pair would reference-count them every time)
    and the candidates are tested in one tight loop, cheapest test first; the sweep's own loop
    then runs over interacting pairs only."""
    bx, by, hsml, minv, aniso = sup.bx, sup.by, sup.hsml, sup.minv, sup.aniso
    ny, start, index = grid.ny, grid.start, grid.index
    xi = x[i]
    yi = y[i]
    bxi = bx[i]
    byi = by[i]
    li = hsml[i]
    ghost_i = i >= n_owned
    npair = 0
    cx0, cx1, cy0, cy1 = box_cells(grid, xi, yi, bxi, byi)
    for cx in range(cx0, cx1 + 1):
        for kk in range(start[cx * ny + cy0], start[cx * ny + cy1 + 1]):
            j = index[kk]
            if j == i or (ghost_i and j >= n_owned):
                continue
            dx = xi - x[j]
            adx = abs(dx)
            if adx >= bxi:
                continue
            dy = yi - y[j]
            ady = abs(dy)
            if ady >= byi:
                continue
            if mutual:
                if j < i and adx < bx[j] and ady < by[j]:
                    continue
                r2 = dx * dx + dy * dy
                if r2 == 0.0:
                    continue
                ri = stretch(dx, dy, minv, i, aniso)[0]
                rj = stretch(dx, dy, minv, j, aniso)[0]
                if ri >= 2.0 * li and rj >= 2.0 * hsml[j]:
                    continue
                out_geo[npair, 3] = rj
            else:
                ri = stretch(dx, dy, minv, i, aniso)[0]
                if ri >= 2.0 * li or ri == 0.0:
                    continue
            out_j[npair] = j
            out_geo[npair, 0] = dx
            out_geo[npair, 1] = dy
            out_geo[npair, 2] = ri
            npair += 1
    return npair


@njit
def pair_geometry(geo, k, i, j, minv, aniso):
    """(dx, dy, r'_i, e_ix, e_iy, r'_j, e_jx, e_jy) of the pair (i, j) in row k of pairs_of's
    out_geo, e_i = M_i^-1 x_ij and e_j = M_j^-1 x_ij as stretch gives them (metric_apply), so
    that grad_i W(x_ij, l_i) = dW/dr(r'_i, l_i) / r'_i e_i; with the circular kernel (not aniso)
    e_i = e_j = x_ij and r'_j = r'_i = |x_ij|. r'_j (and e_j) mean nothing in a gather sweep."""
    dx, dy, ri, rj = geo[k, 0], geo[k, 1], geo[k, 2], geo[k, 3]
    if aniso:
        eix, eiy = metric_apply(dx, dy, minv, i)
        ejx, ejy = metric_apply(dx, dy, minv, j)
        return dx, dy, ri, eix, eiy, rj, ejx, ejy
    return dx, dy, ri, dx, dy, ri, dx, dy


@njit
def accel_variational(x, y, vx, vy, vol, depth, alpha, vswitch, sup, grid, num, n_owned, out_ax,
                      out_ay, out_rate):
    """Variational SWE-SPH acceleration of the owned particles. Returns interacting pairs counted.
    Per-particle factors (h/alpha, sqrt(g h), 1/l, sigma/l^(d+1)) are computed once, not per pair."""
    kind, dim, g = num.kind, num.dim, num.g
    half_gd = 0.5 * g * dim
    npairs = 0
    out_ax[:n_owned] = 0.0
    out_ay[:n_owned] = 0.0
    out_rate[:n_owned] = 0.0
    visc = num.visc_alpha != 0.0 or num.visc_beta != 0.0
    n = x.shape[0]
    hsml = sup.hsml
    inv_l, dscale = _grad_factors(hsml, kind, dim, n)
    ratio = np.empty(n)
    cel = np.empty(n)
    for i in range(n):
        ratio[i] = depth[i] / alpha[i]
        cel[i] = np.sqrt(g * depth[i])
    pj, geo = pair_buffers(grid)
    minv, aniso = sup.minv, sup.aniso
    for i in range(n):
        # particle i's values, read once: the pair loop stores to arrays that the compiler cannot
        # tell apart from these, so it would load them again for every pair
        li, fi, ci, hi = hsml[i], ratio[i], cel[i], depth[i]
        vxi, vyi, voli, swi = vx[i], vy[i], vol[i], vswitch[i]
        dsi, ili = dscale[i], inv_l[i]
        owned_i = i < n_owned
        for k in range(pairs_of(i, x, y, sup, grid, n_owned, True, pj, geo)):
            j = pj[k]
            dx, dy, ri, eix, eiy, rj, ejx, ejy = pair_geometry(geo, k, i, j, minv, aniso)
            r2 = dx * dx + dy * dy
            lj = hsml[j]
            npairs += 1
            # grad_i W(l_i) = gi * e_i
            gi = dsi * kernel_df(kind, dim, ri * ili) / ri
            gj = dscale[j] * kernel_df(kind, dim, rj * inv_l[j]) / rj
            ci_ = half_gd * fi * gi
            cj_ = half_gd * ratio[j] * gj
            if visc:
                dvx = vxi - vx[j]
                dvy = vyi - vy[j]
                cij = 0.5 * (ci + cel[j])
                pij = 0.5 * viscosity_pi(
                    dx, dy, dvx, dvy, r2, 0.5 * (li + lj), cij, 0.5 * (hi + depth[j]),
                    pair_alpha(num, swi, vswitch[j], dx, dy, dvx, dvy, r2, cij),
                    num.visc_beta, num.visc_eps)
                ci_ += pij * gi
                cj_ += pij * gj
            fx = ci_ * eix + cj_ * ejx
            fy = ci_ * eiy + cj_ * ejy
            dvx = vxi - vx[j]
            dvy = vyi - vy[j]
            if owned_i:
                out_ax[i] -= vol[j] * fx
                out_ay[i] -= vol[j] * fy
                out_rate[i] += vol[j] * gi * (dvx * eix + dvy * eiy)
            if j < n_owned:
                out_ax[j] += voli * fx
                out_ay[j] += voli * fy
                out_rate[j] += voli * gj * (dvx * ejx + dvy * ejy)
    return npairs


@njit
def _invert(axx, axy, ayx, ayy, dim, out_b, i):
    """B_i = A^-1 into out_b[i] (row-major), identity where |det| < 1e-3 (trace/2)^2 (a particle
    with one or collinear neighbours) or, in 1D, where the entry is not positive."""
    if dim == 1:
        out_b[i, 0] = 1.0 / axx if axx > 1e-12 else 1.0
        out_b[i, 1] = 0.0
        out_b[i, 2] = 0.0
        out_b[i, 3] = 1.0
        return
    det = axx * ayy - axy * ayx
    tr = 0.5 * (axx + ayy)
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
def _renormalise(x, y, vx, vy, vol, depth, sup, grid, num, n_owned, want_grad, out_b, out_g,
                 out_dh):
    """One gather sweep over each owned particle's support for both

        B_i = [sum_j w_j grad_i W(x_ij, l_i) (x) (x_j - x_i)]^-1   (row-major bxx, bxy, byx, byy)
        G_i = sum_j w_j (v_j - v_i) (x) B_i grad_i W_ij = D_i B_i^T,  D_i = sum_j w_j (v_j - v_i) (x) grad_i W_ij

    (w_j = m_j / h_j; G_ab = dv_a/dx_b, rows gxx, gxy, gyx, gyy, only when want_grad). B makes
    sum_j w_j (f_j - f_i) B_i grad_i W_ij exact for linear f, so G is exact for linear v
    (physics.md 3 and 7). In 1D byy = 1; B falls back to I where ill conditioned (_invert).
    Where out_dh has rows, also the renormalised depth gradient
        dh_i = B_i sum_j w_j (h_j - h_i) grad_i W_ij   (rows dh/dx, dh/dy)."""
    want_dh = out_dh.shape[0] > 0
    kind, dim = num.kind, num.dim
    hsml = sup.hsml
    inv_l, dscale = _grad_factors(hsml, kind, dim, n_owned)
    pj, geo = pair_buffers(grid)
    minv, aniso = sup.minv, sup.aniso
    for i in range(n_owned):
        axx = 0.0
        axy = 0.0
        ayx = 0.0
        ayy = 0.0
        dxx = 0.0
        dxy = 0.0
        dyx = 0.0
        dyy = 0.0
        hx = 0.0
        hy = 0.0
        # particle i's values, read once: the pair loop stores to arrays that the compiler cannot
        # tell apart from these, so it would load them again for every pair
        vxi, vyi, hi, dsi, ili = vx[i], vy[i], depth[i], dscale[i], inv_l[i]
        for k in range(pairs_of(i, x, y, sup, grid, n_owned, False, pj, geo)):
            j = pj[k]
            dx, dy, r, ex, ey, _, _, _ = pair_geometry(geo, k, i, j, minv, aniso)
            gw = dsi * kernel_df(kind, dim, r * ili) / r * vol[j] / depth[j]
            gx = gw * ex
            gy = gw * ey
            # (x_j - x_i) = -(dx, dy)
            axx -= gx * dx
            axy -= gx * dy
            ayx -= gy * dx
            ayy -= gy * dy
            if want_grad:
                du = vx[j] - vxi
                dv = vy[j] - vyi
                dxx += du * gx
                dxy += du * gy
                dyx += dv * gx
                dyy += dv * gy
            if want_dh:
                dh = depth[j] - hi
                hx += dh * gx
                hy += dh * gy
        _invert(axx, axy, ayx, ayy, dim, out_b, i)
        if want_grad:
            b0, b1, b2, b3 = out_b[i, 0], out_b[i, 1], out_b[i, 2], out_b[i, 3]
            out_g[i, 0] = dxx * b0 + dxy * b1
            out_g[i, 1] = dxx * b2 + dxy * b3
            out_g[i, 2] = dyx * b0 + dyy * b1
            out_g[i, 3] = dyx * b2 + dyy * b3
        if want_dh:
            out_dh[i, 0] = out_b[i, 0] * hx + out_b[i, 1] * hy
            out_dh[i, 1] = out_b[i, 2] * hx + out_b[i, 3] * hy


@njit
def renormalise(x, y, vx, vy, vol, depth, sup, grid, num, n_owned, want_grad, out_b, out_g):
    """B and (when want_grad) the velocity gradient G of the owned particles in one sweep
    (_renormalise's formulas)."""
    _renormalise(x, y, vx, vy, vol, depth, sup, grid, num, n_owned, want_grad, out_b, out_g,
                 np.empty((0, 2)))


@njit
def accel_vila(x, y, vx, vy, vol, depth, bmat, vswitch, sup, grid, num, n_owned, active, out_ax,
               out_ay, out_rate):
    """Vila / renormalised SWE-SPH acceleration of the owned particles. Returns interacting pairs.
    Per-particle g h^2 / 2, sqrt(g h), w = m / h, 1/l and sigma/l^(d+1) are computed once.

    active (n_owned booleans): the owned particles whose acceleration is wanted; a pair is
    evaluated only where one of its particles is an active owned one, and the others' outputs
    stay 0 (the hybrid form asks for the few particles at shocks; all True: the whole form)."""
    kind, dim, g = num.kind, num.dim, num.g
    npairs = 0
    out_ax[:n_owned] = 0.0
    out_ay[:n_owned] = 0.0
    out_rate[:n_owned] = 0.0
    visc = num.visc_alpha != 0.0 or num.visc_beta != 0.0
    n = x.shape[0]
    hsml = sup.hsml
    inv_l, dscale = _grad_factors(hsml, kind, dim, n)
    press = np.empty(n)
    cel = np.empty(n)
    w = np.empty(n)
    for i in range(n):
        press[i] = 0.5 * g * depth[i] * depth[i]
        cel[i] = np.sqrt(g * depth[i])
        w[i] = vol[i] / depth[i]
    pj, geo = pair_buffers(grid)
    minv, aniso = sup.minv, sup.aniso
    for i in range(n):
        # particle i's values, read once: the pair loop stores to arrays that the compiler cannot
        # tell apart from these, so it would load them again for every pair
        li, hi, ci, pri, wi = hsml[i], depth[i], cel[i], press[i], w[i]
        vxi, vyi, voli, swi = vx[i], vy[i], vol[i], vswitch[i]
        dsi, ili = dscale[i], inv_l[i]
        bi0, bi1, bi2, bi3 = bmat[i, 0], bmat[i, 1], bmat[i, 2], bmat[i, 3]
        want_i = i < n_owned and active[i]
        for k in range(pairs_of(i, x, y, sup, grid, n_owned, True, pj, geo)):
            j = pj[k]
            dx, dy, ri, eix, eiy, rj, ejx, ejy = pair_geometry(geo, k, i, j, minv, aniso)
            r2 = dx * dx + dy * dy
            lj = hsml[j]
            want_j = j < n_owned and active[j]
            if not (want_i or want_j):
                continue
            npairs += 1
            hj = depth[j]
            gi = dsi * kernel_df(kind, dim, ri * ili) / ri
            gj = dscale[j] * kernel_df(kind, dim, rj * inv_l[j]) / rj
            visc_ij = 0.0          # half the viscous pressure term h_i h_j Pi_ij / 2
            if visc:
                visc_ij = half_viscous_pressure(num, dx, dy, vxi - vx[j], vyi - vy[j], r2, li,
                                                lj, ci, cel[j], hi, hj, swi, vswitch[j])
            si = (pri + visc_ij) * gi
            sj = (press[j] + visc_ij) * gj
            # F = (P_i + V) B_i grad W(l_i) + (P_j + V) B_j grad W(l_j), grad W = g e
            fx = si * (bi0 * eix + bi1 * eiy) + sj * (bmat[j, 0] * ejx + bmat[j, 1] * ejy)
            fy = si * (bi2 * eix + bi3 * eiy) + sj * (bmat[j, 2] * ejx + bmat[j, 3] * ejy)
            dvx = vxi - vx[j]
            dvy = vyi - vy[j]
            if want_i:
                out_ax[i] -= w[j] * fx / hi
                out_ay[i] -= w[j] * fy / hi
                out_rate[i] += vol[j] * gi * (dvx * eix + dvy * eiy)
            if want_j:
                out_ax[j] += wi * fx / hj
                out_ay[j] += wi * fy / hj
                out_rate[j] += voli * gj * (dvx * ejx + dvy * ejy)
    return npairs


@njit
def _eta_sweep(x, y, vx, vy, vol, depth, eta, bmat, vswitch, sup, grid, num, n_owned, mean,
               out_ax, out_ay, out_rate):
    """Well-balanced (surface-gradient) acceleration of the owned particles, bed slope included:

        Dv_i/Dt = -g sum_j w_j (eta_j - eta_i) B_i grad_i W(x_ij, l_i) - sum_j m_j Pi_ij grad_i W(x_ij, l_i)

    with eta = h + b, w_j = m_j / h_j and the renormalisation B_i (renormalise): exact
    (zero) for still water over any bed, first-order consistent for -g grad eta (physics.md 3, the
    lake-at-rest-exact alternative). Not pairwise antisymmetric: momentum is conserved only to the
    accuracy of the gradient. Gather form over each owned particle's own support. With `mean`,
    each term is weighted by h_ij / h_i, h_ij = (h_i + h_j) / 2 (accel_eta_mean). Returns pairs."""
    kind, dim, g = num.kind, num.dim, num.g
    npairs = 0
    visc = num.visc_alpha != 0.0 or num.visc_beta != 0.0
    hsml = sup.hsml
    inv_l, dscale = _grad_factors(hsml, kind, dim, n_owned)
    pj, geo = pair_buffers(grid)
    minv, aniso = sup.minv, sup.aniso
    for i in range(n_owned):
        li = hsml[i]
        ci = np.sqrt(g * depth[i])
        sx = 0.0
        sy = 0.0
        vxs = 0.0
        vys = 0.0
        rate = 0.0
        # particle i's values, read once: the pair loop stores to arrays that the compiler cannot
        # tell apart from these, so it would load them again for every pair
        vxi, vyi, hi, etai, swi = vx[i], vy[i], depth[i], eta[i], vswitch[i]
        dsi, ili = dscale[i], inv_l[i]
        for k in range(pairs_of(i, x, y, sup, grid, n_owned, False, pj, geo)):
            j = pj[k]
            dx, dy, r, ex, ey, _, _, _ = pair_geometry(geo, k, i, j, minv, aniso)
            npairs += 1
            gw = dsi * kernel_df(kind, dim, r * ili) / r
            gx = gw * ex
            gy = gw * ey
            de = (eta[j] - etai) * vol[j] / depth[j]
            if mean:               # h_ij / h_i
                de *= 0.5 + 0.5 * depth[j] / hi
            sx += de * gx
            sy += de * gy
            rate += vol[j] * ((vxi - vx[j]) * gx + (vyi - vy[j]) * gy)
            if visc:
                lj = hsml[j]
                dvx = vxi - vx[j]
                dvy = vyi - vy[j]
                r2 = dx * dx + dy * dy
                cij = 0.5 * (ci + np.sqrt(g * depth[j]))
                pij = viscosity_pi(dx, dy, dvx, dvy, r2, 0.5 * (li + lj), cij,
                                   0.5 * (hi + depth[j]),
                                   pair_alpha(num, swi, vswitch[j], dx, dy, dvx, dvy,
                                              r2, cij),
                                   num.visc_beta, num.visc_eps)
                vxs += vol[j] * pij * gx
                vys += vol[j] * pij * gy
        out_ax[i] = -g * (bmat[i, 0] * sx + bmat[i, 1] * sy) - vxs
        out_ay[i] = -g * (bmat[i, 2] * sx + bmat[i, 3] * sy) - vys
        out_rate[i] = rate
    return npairs


@njit
def accel_eta(x, y, vx, vy, vol, depth, eta, bmat, vswitch, sup, grid, num, n_owned, out_ax,
              out_ay, out_rate):
    """The eta-gradient form (_eta_sweep's formula). Returns pairs."""
    return _eta_sweep(x, y, vx, vy, vol, depth, eta, bmat, vswitch, sup, grid, num, n_owned,
                      False, out_ax, out_ay, out_rate)


@njit
def accel_eta_mean(x, y, vx, vy, vol, depth, eta, bmat, vswitch, sup, grid, num, n_owned,
                   out_ax, out_ay, out_rate):
    """The eta-gradient form with the pair's mean depth (_eta_sweep with mean: each pair's
    surface difference weighted by h_ij / h_i, h_ij = (h_i + h_j) / 2):

        Dv_i/Dt = -(g / h_i) sum_j w_j h_ij (eta_j - eta_i) B_i grad_i W(x_ij, l_i) - viscosity

    Zero for still water over any bed (eta_j = eta_i); on a flat bed g h_ij (h_j - h_i) =
    (g / 2) (h_j^2 - h_i^2), the difference of the hydrostatic force, so a jump has the momentum
    jump condition of g h^2 / 2 (the eta-gradient form's g h_i (h_j - h_i) differs from it by
    g (h_j - h_i)^2 / 2); over a bed the rest is the centred bed term g h_ij (b_j - b_i) (the
    hydrostatic balance of Audusse et al. 2004, written for particle pairs). Returns pairs."""
    return _eta_sweep(x, y, vx, vy, vol, depth, eta, bmat, vswitch, sup, grid, num, n_owned,
                      True, out_ax, out_ay, out_rate)


@njit
def renormalise_dh(x, y, vx, vy, vol, depth, sup, grid, num, n_owned, out_b, out_g, out_dh):
    """B, the velocity gradient G and the renormalised depth gradient dh of the owned particles
    in one sweep (_renormalise's formulas), for the MUSCL reconstruction of accel_vila_muscl."""
    _renormalise(x, y, vx, vy, vol, depth, sup, grid, num, n_owned, True, out_b, out_g, out_dh)


@njit
def van_leer(delta, half_jump):
    """Limited increment from a particle to its pair's midpoint: the extrapolation `delta`
    against half the pair difference `half_jump`, phi(r) = 2 r / (1 + r) with r = delta /
    half_jump (0 where they differ in sign): never beyond the neighbour's value, the full
    increment for a linear field (r = 1). van Leer 1974."""
    if delta * half_jump <= 0.0:
        return 0.0
    rr = delta / half_jump
    return half_jump * 2.0 * rr / (1.0 + rr)


@njit
def accel_vila_muscl(x, y, vx, vy, vol, depth, bmat, grad, dh, vswitch, sup, grid, num, n_owned,
                     out_ax, out_ay, out_rate):
    """Vila's renormalised form with the pressure of a Riemann problem between MUSCL-reconstructed
    states at the pair midpoint (Vila 1999; van Leer 1979; the reconstruction as in Vacondio et
    al.'s SWE-SPH). Per pair, n = (x_j - x_i) / r from i (left) to j (right), s = (x_j - x_i) / 2:
        h_L = h_i + vl(dh_i . s, (h_j - h_i) / 2),          h_R = h_j + vl(-dh_j . s, -(h_j - h_i) / 2)
        u_L = v_i.n + vl(n . G_i s, (v_j - v_i).n / 2),     u_R = v_j.n + vl(-n . G_j s, ...)
    (vl: van_leer; dh, G the renormalised depth and velocity gradients of renormalise_dh),
        p* = g (h_L^2 + h_R^2) / 4 - (1/2) S h_m (u_R - u_L),  h_m = (h_L + h_R) / 2, p* >= 0,
        S = max(c_L, c_R) + |u_R - u_L| / 2   (Rusanov in the frame of the pair's mean motion;
    the velocity jump is dropped where the reconstructed states crossed), and the pair force
        p* (B_i grad W(x_ij, l_i) + B_j grad W(x_ij, l_j)),
    with accel_vila's artificial viscosity added where [viscosity] alpha > 0 (it adds little:
    the Riemann pressure dissipates). Returns the interacting pairs."""
    kind, dim, g = num.kind, num.dim, num.g
    npairs = 0
    out_ax[:n_owned] = 0.0
    out_ay[:n_owned] = 0.0
    out_rate[:n_owned] = 0.0
    visc = num.visc_alpha != 0.0 or num.visc_beta != 0.0
    n = x.shape[0]
    hsml = sup.hsml
    inv_l, dscale = _grad_factors(hsml, kind, dim, n)
    cel = np.empty(n)
    w = np.empty(n)
    for i in range(n):
        cel[i] = np.sqrt(g * depth[i])
        w[i] = vol[i] / depth[i]
    pj, geo = pair_buffers(grid)
    minv, aniso = sup.minv, sup.aniso
    for i in range(n):
        # particle i's values, read once: the pair loop stores to arrays that the compiler cannot
        # tell apart from these, so it would load them again for every pair
        li, hi, ci, wi = hsml[i], depth[i], cel[i], w[i]
        vxi, vyi, voli, swi = vx[i], vy[i], vol[i], vswitch[i]
        dsi, ili = dscale[i], inv_l[i]
        bi0, bi1, bi2, bi3 = bmat[i, 0], bmat[i, 1], bmat[i, 2], bmat[i, 3]
        dhi0, dhi1 = dh[i, 0], dh[i, 1]
        gri0, gri1, gri2, gri3 = grad[i, 0], grad[i, 1], grad[i, 2], grad[i, 3]
        owned_i = i < n_owned
        for k in range(pairs_of(i, x, y, sup, grid, n_owned, True, pj, geo)):
            j = pj[k]
            dx, dy, ri, eix, eiy, rj, ejx, ejy = pair_geometry(geo, k, i, j, minv, aniso)
            r2 = dx * dx + dy * dy
            lj = hsml[j]
            npairs += 1
            hj = depth[j]
            gi = dsi * kernel_df(kind, dim, ri * ili) / ri
            gj = dscale[j] * kernel_df(kind, dim, rj * inv_l[j]) / rj
            # reconstruction: half separation s = (x_j - x_i) / 2, n = s / |s|
            sx = -0.5 * dx
            sy = -0.5 * dy
            rr = np.sqrt(r2)
            nx = -dx / rr
            ny_ = -dy / rr
            half_h = 0.5 * (hj - hi)
            h_l = hi + van_leer(dhi0 * sx + dhi1 * sy, half_h)
            h_r = hj + van_leer(-(dh[j, 0] * sx + dh[j, 1] * sy), -half_h)
            ui = vxi * nx + vyi * ny_
            uj = vx[j] * nx + vy[j] * ny_
            half_u = 0.5 * (uj - ui)
            # n . G s with G_ab = dv_a/dx_b
            gsi = nx * (gri0 * sx + gri1 * sy) + ny_ * (gri2 * sx + gri3 * sy)
            gsj = nx * (grad[j, 0] * sx + grad[j, 1] * sy) + ny_ * (grad[j, 2] * sx + grad[j, 3] * sy)
            u_l = ui + van_leer(gsi, half_u)
            u_r = uj + van_leer(-gsj, -half_u)
            if h_l < 0.0:
                h_l = 0.0
            if h_r < 0.0:
                h_r = 0.0
            pc = 0.25 * g * (h_l * h_l + h_r * h_r)
            du = u_r - u_l
            if du * (uj - ui) < 0.0:       # the states crossed (van Leer): no anti-dissipation
                du = 0.0
            s_ = max(np.sqrt(g * h_l), np.sqrt(g * h_r)) + 0.5 * abs(du)
            pstar = pc - 0.5 * s_ * 0.5 * (h_l + h_r) * du
            if pstar < 0.0:
                pstar = 0.0
            visc_ij = 0.0
            if visc:
                visc_ij = half_viscous_pressure(num, dx, dy, vxi - vx[j], vyi - vy[j], r2, li,
                                                lj, ci, cel[j], hi, hj, swi, vswitch[j])
            si = (pstar + visc_ij) * gi
            sj = (pstar + visc_ij) * gj
            fx = si * (bi0 * eix + bi1 * eiy) + sj * (bmat[j, 0] * ejx + bmat[j, 1] * ejy)
            fy = si * (bi2 * eix + bi3 * eiy) + sj * (bmat[j, 2] * ejx + bmat[j, 3] * ejy)
            dvx = vxi - vx[j]
            dvy = vyi - vy[j]
            if owned_i:
                out_ax[i] -= w[j] * fx / hi
                out_ay[i] -= w[j] * fy / hi
                out_rate[i] += vol[j] * gi * (dvx * eix + dvy * eiy)
            if j < n_owned:
                out_ax[j] += wi * fx / hj
                out_ay[j] += wi * fy / hj
                out_rate[j] += voli * gj * (dvx * ejx + dvy * ejy)
    return npairs
