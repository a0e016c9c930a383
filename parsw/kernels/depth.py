"""Depth by summation with a variable smoothing length, solved per particle by Newton-Raphson.

    h_i = sum_j m_j W(x_i - x_j, l_i),     l_i = l_i0 (h_i0 / h_i)^(1/d) = C_i h_i^(-1/d)

Residual R(h) = h - sum_j m_j W(r_ij, l(h)); with alpha_i = -sum_j m_j r_ij dW/dr(r_ij, l_i),
dR/dh = (d R + alpha) / (d h) and the update h <- h [1 - d R / (d R + alpha)]
(Rodriguez-Paz & Bonet 2005; the paper's eq. 13-14; physics.md section 2).

The gather form makes each particle's solve independent of the others' depths: it needs only the
positions and volumes m_j of its neighbours (owned and ghost).
"""
import numpy as np

from parsw.kernels import njit
from parsw.kernels.anisotropic import metric_distance
from parsw.kernels.neighbours import box_cells
from parsw.kernels.smoothing import inv_pow_dim, kernel_f, kernel_f_df, kernel_sigma

TINY = 1e-300


@njit
def _sums(kind, dim, rbuf, mbuf, ncand, hsml):
    """S = sum m W(r, l) and alpha = -sum m r dW/dr(r, l) over a candidate list, as
    S = sigma / l^d sum m f(q) and alpha = -sigma / l^d sum m q f'(q), q = r / l (one division
    and one power per call, none per pair)."""
    s = 0.0
    a = 0.0
    inv = 1.0 / hsml
    for k in range(ncand):
        q = rbuf[k] * inv
        if q < 2.0:
            f, df = kernel_f_df(kind, dim, q)
            s += mbuf[k] * f
            a -= mbuf[k] * q * df
    scale = kernel_sigma(kind, dim) * (inv if dim == 1 else inv * inv)
    return s * scale, a * scale


@njit
def _collect(i, x, y, vol, radius, minv, aniso, grid, rbuf, mbuf):
    """Distances r_ij < radius and volumes m_j of the candidates of particle i (self included)
    into rbuf, mbuf (as long as the local arrays: never too small); with aniso, r_ij is the
    stretched distance sqrt(x^T M_i^-1 x) (kernels/anisotropic.py), searched over the box of
    that ellipse. Squared distances are compared first: one sqrt per neighbour, none per
    candidate. Returns the count. The buffers are allocated once per solve and never returned or
    reassigned (an array reassigned in the particle loop is reference-counted on every pass)."""
    xi = x[i]
    yi = y[i]
    r2max = radius * radius
    ny, start, index = grid.ny, grid.start, grid.index
    n = 0
    bx = by = radius
    ixx = ixy = iyy = 0.0
    if aniso:
        ixx, ixy, iyy = minv[i, 0], minv[i, 1], minv[i, 2]
        # the ellipse's box: M_xx = (M^-1)_yy and M_yy = (M^-1)_xx since det M = 1
        bx = radius * np.sqrt(iyy)
        by = radius * np.sqrt(ixx)
    cx0, cx1, cy0, cy1 = box_cells(grid, xi, yi, bx, by)
    for cx in range(cx0, cx1 + 1):
        for kk in range(start[cx * ny + cy0], start[cx * ny + cy1 + 1]):
            j = index[kk]
            dx = xi - x[j]
            dy = yi - y[j]
            if aniso:
                r2 = dx * dx * ixx + 2.0 * dx * dy * ixy + dy * dy * iyy
            else:
                r2 = dx * dx + dy * dy
            if r2 < r2max:
                rbuf[n] = np.sqrt(r2)
                mbuf[n] = vol[j]
                n += 1
    return n


def solve_depth(x, y, vol, hsml_coef, depth_guess, n_owned, kind, dim, tol, maxiter, hsml_max,
                hsml_reach, minv, amax, aniso, grid, out_depth, out_hsml, out_alpha, hsml_min=0.0,
                out_held=None, out_cost=None):
    """Newton-Raphson depth solve for the owned particles 0..n_owned-1.

    hsml_reach: one value for all, or one per owned particle (an array of n_owned); a scalar is
    broadcast here, and the compiled solve (_solve_depth) always gets an array. out_held: None,
    or a bool array of n_owned set where that particle was held by its reach (see below).
    out_cost: None, or an int64 array (n_owned, 2) set to each particle's work: [i, 0] the kernel
    terms summed for it (candidates times sums, every iteration, bisection included), [i, 1] its
    neighbour candidates at the final l (within 2 x 1.02 l: what a force sweep visits for it), the
    per-particle cost that work-balanced strips weigh (physics.ShallowWater.work).

    hsml_coef C_i = l_i0 h_i0^(1/d). The smoothing length of particle i is capped at
    min(hsml_max, hsml_reach_i), 2 hsml_reach_i being the distance from particle i within which
    the local (owned and ghost) particles are all there are, and within which i's support must
    stay for the ghost plan to hold (physics.solve, GhostLayer.halo_limits); at the cap the depth
    is the plain summation value (a fixed point of the capped equation). A particle without neighbours (alpha = 0) is
    isolated: l = cap, h = its self term. The smoothing length is floored at hsml_min (0: none)
    the same way (the depth there the plain summation at hsml_min): a small particle pressed on a
    larger one has a spurious self-consistent root at l ~ r_ij / 2 where its depth diverges (a
    thin front slamming into a wall, a shoreline particle meeting the run-up); the floor cuts that
    branch off. A step is limited to a factor 2 either way. Converged
    where |R|/h <= tol, checked with a last sum so that alpha belongs to the final l (a step
    accepted unchecked would leave alpha off by |dh|/h, which unbalances a lake at rest against
    its rest-state raster).

    Returns (iterations of the slowest particle, number not converged within maxiter, number whose
    smoothing length was held by hsml_reach_i below hsml_max: the caller must widen the ghost
    layer and solve again, total iterations: kernel sums over the candidates, all particles).

    Elliptic kernel (aniso): the shape M_i (inverse minv, longest axis factor amax) is held, the
    size l_i is solved as above with stretched distances; the caps apply to the longest semi-axis
    l_i amax_i (the paper's section 3.5: Newton-Raphson at fixed shape), so the support stays
    within 2 hsml_reach_i of the particle in every direction.
    """
    if np.ndim(hsml_reach) == 0:
        reach = np.full(n_owned, float(hsml_reach))
    else:
        reach = np.ascontiguousarray(hsml_reach, dtype=np.float64)
        if reach.shape[0] < n_owned:
            raise ValueError(f"hsml_reach has {reach.shape[0]} values for {n_owned} owned particles")
    held = np.zeros(n_owned, np.bool_) if out_held is None else out_held
    cost = np.empty((n_owned, 2), np.int64) if out_cost is None else out_cost
    return _solve_depth(x, y, vol, hsml_coef, depth_guess, n_owned, kind, dim, tol, maxiter,
                        float(hsml_max), reach, minv, amax, aniso, grid, out_depth, out_hsml,
                        out_alpha, float(hsml_min), held, cost)


@njit
def _solve_depth(x, y, vol, hsml_coef, depth_guess, n_owned, kind, dim, tol, maxiter, hsml_max,
                 hsml_reach, minv, amax, aniso, grid, out_depth, out_hsml, out_alpha, hsml_min,
                 out_held, out_cost):
    """solve_depth's compiled loop: hsml_reach is one value per owned particle, out_held is
    set (True) for the particles held by their reach below hsml_max, out_cost[i] to particle
    i's (kernel terms summed, final neighbour candidates)."""
    rbuf = np.empty(x.shape[0])      # a particle's candidates: at most all local particles
    mbuf = np.empty(x.shape[0])
    worst = 0
    n_fail = 0
    n_held = 0
    total = 0
    grow = 1.02          # candidate radius 2 grow l: a rebuild only when l grows 2 %
    for i in range(n_owned):
        lim = min(hsml_max, hsml_reach[i]) / amax[i]
        held_by_reach = hsml_reach[i] < hsml_max
        out_held[i] = False
        terms = 0
        h = depth_guess[i]
        if not h > 0.0:
            ncand = _collect(i, x, y, vol, 2.0 * lim, minv, aniso, grid, rbuf, mbuf)
            s, a = _sums(kind, dim, rbuf, mbuf, ncand, lim)
            terms += ncand
            h = s
        l = min(hsml_coef[i] * inv_pow_dim(h, dim), lim)
        reach = min(2.0 * grow * l, 2.0 * lim)
        ncand = _collect(i, x, y, vol, reach, minv, aniso, grid, rbuf, mbuf)
        a = 0.0
        done = False
        it = 0
        while it < maxiter:
            it += 1
            l = hsml_coef[i] * inv_pow_dim(h, dim)
            capped = l >= lim
            floored = (not capped) and l <= hsml_min
            if capped:
                l = lim
            if floored:
                l = hsml_min
            if 2.0 * l > reach:      # the support outgrew the candidates: collect again
                reach = min(2.0 * grow * l, 2.0 * lim)
                ncand = _collect(i, x, y, vol, reach, minv, aniso, grid, rbuf, mbuf)
            s, a = _sums(kind, dim, rbuf, mbuf, ncand, l)
            terms += ncand
            if capped:
                if hsml_coef[i] * inv_pow_dim(s, dim) >= lim:   # still at the cap: fixed point h = S(cap)
                    h = s
                    done = True
                    if held_by_reach:
                        n_held += 1
                        out_held[i] = True
                    break
                h = s
                continue
            if floored:
                if hsml_coef[i] * inv_pow_dim(s, dim) <= hsml_min:   # still at the floor: h = S(floor)
                    h = s
                    done = True
                    break
                h = s
                continue
            res = h - s
            if abs(res) <= tol * h:
                done = True
                break
            if a <= TINY:          # isolated particle: only its self term
                l = lim
                s, a = _sums(kind, dim, rbuf, mbuf, ncand, l)
                terms += ncand
                h = s
                done = True
                break
            # Newton step, kept within [h/2, 2h] so that a poor guess cannot jump to the far
            # (capped, nearly dry) branch; near the root the step is small and convergence quadratic
            den = dim * res + a
            hn = h * (1.0 - dim * res / den) if den > 0.0 else s
            h = min(max(hn, 0.5 * h), 2.0 * h)
        if not done:
            # Newton cycles (two depths both near-consistent, e.g. a particle pressed on its wall
            # image): bisection on R(h) = h - S(l(h)), which is < 0 where l is capped and > 0
            # for large h (self term ~ h m sigma / C^d < h)
            ncand = _collect(i, x, y, vol, 2.0 * lim, minv, aniso, grid, rbuf, mbuf)
            s_cap, a = _sums(kind, dim, rbuf, mbuf, ncand, lim)
            terms += ncand
            lo = 0.5 * min(s_cap, (hsml_coef[i] / lim) ** dim)
            hi = max(h, s_cap)
            for _ in range(200):
                l = max(min(hsml_coef[i] * inv_pow_dim(hi, dim), lim), hsml_min)
                s, a = _sums(kind, dim, rbuf, mbuf, ncand, l)
                terms += ncand
                if hi - s > 0.0:
                    break
                hi *= 2.0
            for _ in range(200):
                h = 0.5 * (lo + hi)
                l = max(min(hsml_coef[i] * inv_pow_dim(h, dim), lim), hsml_min)
                s, a = _sums(kind, dim, rbuf, mbuf, ncand, l)
                terms += ncand
                res = h - s
                if abs(res) <= tol * h or hi - lo <= 4e-16 * h:
                    done = True
                    break
                if res > 0.0:
                    hi = h
                else:
                    lo = h
            if not done:
                n_fail += 1
            l = max(min(hsml_coef[i] * inv_pow_dim(h, dim), lim), hsml_min)
        worst = max(worst, it)
        total += it
        out_cost[i, 0] = terms
        out_cost[i, 1] = ncand
        out_depth[i] = h
        out_hsml[i] = l
        # isolated particle (only its self term): alpha = 0; use the lattice value d h so that
        # the force's h / alpha stays finite (it has no neighbour to act on anyway)
        out_alpha[i] = a if a > 1e-12 * h else dim * h
    return worst, n_fail, n_held, total


@njit
def sum_depth(x, y, vol, hsml, n_owned, kind, dim, grid, out_depth):
    """Plain summation h_i = sum_j m_j W(r_ij, l_i) at fixed l over the box of 2 l (the depth
    sweep of the benchmark, the C reference's loop). Returns the number of candidates examined."""
    cand = 0
    sigma = kernel_sigma(kind, dim)
    ny = grid.ny
    for i in range(n_owned):
        li = hsml[i]
        inv = 1.0 / li
        lim2 = 4.0 * li * li
        cx0, cx1, cy0, cy1 = box_cells(grid, x[i], y[i], 2.0 * li, 2.0 * li)
        s = 0.0
        for cx in range(cx0, cx1 + 1):
            for kk in range(grid.start[cx * ny + cy0], grid.start[cx * ny + cy1 + 1]):
                j = grid.index[kk]
                dx = x[i] - x[j]
                dy = y[i] - y[j]
                r2 = dx * dx + dy * dy
                cand += 1
                if r2 < lim2:
                    s += vol[j] * kernel_f(kind, dim, np.sqrt(r2) * inv)
        out_depth[i] = s * sigma * inv ** dim
    return cand
