"""Anisotropic (elliptic) kernel support (Owen et al. 1998 ASPH; the paper's section 3.5;
physics.md section 7).

The smoothing tensor is L = l A with det A = 1: the size l comes from the depth solve exactly as
for the circular kernel, the shape is the metric M = A A^T (symmetric, det M = 1), stored as
(mxx, mxy, myy). With q = |A^-1 x| / l = sqrt(x^T M^-1 x) / l:

    W(x, L) = sigma_2 f(q) / l^2,    grad W = sigma_2 f'(q) / (q l^3) ... = dW/dr(r', l) / r' M^-1 x

with r' = sqrt(x^T M^-1 x) (the stretched distance) and M^-1 = adj(M) since det M = 1. M = I is the
circular kernel exactly. The support is the ellipse r' < 2 l, whose longest semi-axis is 2 l a_max,
a_max = sqrt(largest eigenvalue of M).

Shape evolution: dM/dt = G M + M G^T with G = grad v (renormalised; momentum.renormalise), renormalised to det M = 1,
with the axis ratio a_max / a_min = a_max^2 limited to kappa."""
import numpy as np

from parsw.kernels import njit


@njit
def metric_distance(dx, dy, ixx, ixy, iyy):
    """r' = sqrt(x^T M^-1 x) for M^-1 = [[ixx, ixy], [ixy, iyy]]."""
    return np.sqrt(dx * dx * ixx + 2.0 * dx * dy * ixy + dy * dy * iyy)


@njit
def metric_apply(dx, dy, minv, i):
    """e = M_i^-1 x for x = (dx, dy), M_i^-1 = [[ixx, ixy], [ixy, iyy]] the row i of minv."""
    return minv[i, 0] * dx + minv[i, 1] * dy, minv[i, 1] * dx + minv[i, 2] * dy


@njit
def stretch(dx, dy, minv, i, aniso):
    """(r', e) for pair offset x_ij = (dx, dy) seen by particle i: r' = sqrt(x^T M_i^-1 x) and
    e = M_i^-1 x_ij (metric_apply), so that grad_i W = dW/dr(r', l_i) / r' e; with aniso False,
    (|x|, x)."""
    if aniso:
        ex, ey = metric_apply(dx, dy, minv, i)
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
