"""A fine 1D finite-volume reference for the cylindrical dam break (axisymmetric shallow water):

    h_t + (h u)_r = -h u / r,    (h u)_t + (h u^2 + g h^2 / 2)_r = -h u^2 / r

HLL fluxes with dry-state wave speeds (Toro, Shock-capturing methods for free-surface shallow
flows, 2001, ch. 10), first order in space, SSP-RK2 in time, a reflecting centre. An independent method to compare the
SPH particles with (the column test, the work-precision study)."""
import numpy as np


def _flux(hl, ul, hr, ur, g, dry):
    cl, cr = np.sqrt(g * hl), np.sqrt(g * hr)
    sl = np.where(hl > dry, np.minimum(ul - cl, ur - cr), ur - 2 * cr)
    sr = np.where(hr > dry, np.maximum(ul + cl, ur + cr), ul + 2 * cl)
    sl = np.where((hl > dry) & (hr <= dry), ul - cl, sl)
    sr = np.where((hl <= dry) & (hr > dry), ur + cr, sr)
    fl = np.array([hl * ul, hl * ul * ul + 0.5 * g * hl * hl])
    fr = np.array([hr * ur, hr * ur * ur + 0.5 * g * hr * hr])
    ql = np.array([hl, hl * ul])
    qr = np.array([hr, hr * ur])
    denom = np.where(sr - sl > 1e-300, sr - sl, 1.0)
    fhll = (sr * fl - sl * fr + sl * sr * (qr - ql)) / denom
    return np.where(sl >= 0, fl, np.where(sr <= 0, fr, fhll))


def radial_dam_break(radius, depth, r_max, t_end, n=4000, g=9.81, cfl=0.4, dry=1e-8):
    """(r centres, h, u) at t_end for a column of `radius` and `depth` on a dry flat bed."""
    dr = r_max / n
    r = (np.arange(n) + 0.5) * dr
    h = np.where(r < radius, depth, 0.0)
    q = np.zeros(n)
    t = 0.0

    def rhs(h, q):
        u = np.where(h > dry, q / np.maximum(h, dry), 0.0)
        # ghost: reflecting at r = 0, transmissive at r_max
        hl = np.concatenate([[h[0]], h])
        ul = np.concatenate([[-u[0]], u])
        hr = np.concatenate([h, [h[-1]]])
        ur = np.concatenate([u, [u[-1]]])
        f = _flux(hl, ul, hr, ur, g, dry)
        dh = -(f[0, 1:] - f[0, :-1]) / dr - h * u / r
        dq = -(f[1, 1:] - f[1, :-1]) / dr - h * u * u / r
        return dh, dq, u

    while t < t_end * (1 - 1e-12):
        u = np.where(h > dry, q / np.maximum(h, dry), 0.0)
        smax = float(np.max(np.abs(u) + np.sqrt(g * h))) + 1e-12
        dt = min(cfl * dr / smax, t_end - t)
        dh, dq, _ = rhs(h, q)
        h1 = np.maximum(h + dt * dh, 0.0)
        q1 = np.where(h1 > dry, q + dt * dq, 0.0)
        dh, dq, _ = rhs(h1, q1)
        h = np.maximum(0.5 * (h + h1 + dt * dh), 0.0)
        q = np.where(h > dry, 0.5 * (q + q1 + dt * dq), 0.0)
        t += dt
    u = np.where(h > dry, q / np.maximum(h, dry), 0.0)
    return r, h, u
