"""Closed-form solutions used by validation and reports (physics.md section 9a)."""
import numpy as np


def ritter(x, t, dam_x, depth0, g=9.81):
    """Dam break on a dry bed (Ritter 1892): depth and velocity at x, time t > 0.

    h = (4/9g) (c0 - (x-x0)/(2t))^2, u = (2/3)((x-x0)/t + c0) for -c0 t < x-x0 < 2 c0 t."""
    x = np.asarray(x, dtype=np.float64)
    c0 = np.sqrt(g * depth0)
    xi = (x - dam_x) / t
    h = np.where(xi <= -c0, depth0, np.where(xi >= 2 * c0, 0.0, 4.0 / (9.0 * g) * (c0 - 0.5 * xi) ** 2))
    u = np.where(xi <= -c0, 0.0, np.where(xi >= 2 * c0, 0.0, 2.0 / 3.0 * (xi + c0)))
    return h, u


def stoker_state(depth_l, depth_r, g=9.81):
    """Middle state of the wet-bed dam break (Stoker 1957): (h_m, u_m, shock speed).

    Solves -8 g h_r c_m^2 (c_l - c_m)^2 + (c_m^2 - g h_r)^2 (c_m^2 + g h_r) = 0 for c_m in
    (sqrt(g h_r), c_l) by bisection to round-off."""
    cl = np.sqrt(g * depth_l)
    cr = np.sqrt(g * depth_r)

    def f(cm):
        return -8 * g * depth_r * cm**2 * (cl - cm) ** 2 + (cm**2 - g * depth_r) ** 2 * (cm**2 + g * depth_r)

    lo, hi = cr, cl
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if (f(mid) > 0) == (f(hi) > 0):
            hi = mid
        else:
            lo = mid
    cm = 0.5 * (lo + hi)
    um = 2.0 * (cl - cm)
    shock = 2.0 * cm**2 * (cl - cm) / (cm**2 - cr**2)
    return cm**2 / g, um, shock


def stoker(x, t, dam_x, depth_l, depth_r, g=9.81):
    """Dam break on a wet bed: depth and velocity at x, time t > 0."""
    if depth_r <= 0.0:
        return ritter(x, t, dam_x, depth_l, g)
    x = np.asarray(x, dtype=np.float64)
    hm, um, s = stoker_state(depth_l, depth_r, g)
    cl = np.sqrt(g * depth_l)
    cm = np.sqrt(g * hm)
    xi = (x - dam_x) / t
    h = np.full_like(xi, depth_r)
    u = np.zeros_like(xi)
    left = xi <= -cl
    fan = (xi > -cl) & (xi <= um - cm)
    mid = (xi > um - cm) & (xi <= s)
    h[left] = depth_l
    h[fan] = 4.0 / (9.0 * g) * (cl - 0.5 * xi[fan]) ** 2
    u[fan] = 2.0 / 3.0 * (xi[fan] + cl)
    h[mid] = hm
    u[mid] = um
    return h, u


def thacker(x, y, t, center, radius, depth, amplitude, dim, g=9.81):
    """Thacker's planar surface oscillating in a paraboloid b = z0 r^2 / R^2 (physics.md 9e):
    (eta, h, u, v) at (x, y), time t. omega = sqrt(2 g z0) / R, sigma = 2 zeta z0 / R^2.

    2D: eta = z0 + sigma (x' cos wt - y' sin wt) - zeta^2 z0 / R^2, u = -zeta w sin wt,
        v = -zeta w cos wt (the surface tilts and rotates; the shoreline is a moving circle).
    1D (channel, no y): eta = z0 + sigma x' cos wt - (zeta^2 z0 / R^2) cos^2 wt, u = -zeta w sin wt,
        v = 0: uniform u with dU/dt = -g sigma cos wt, and eta advected exactly (both checked
        against the shallow-water equations by finite differences in tests/unit/test_analytic.py).
    h = max(eta - b, 0); (u, v) are given everywhere (meaningful where h > 0)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    z0, R, zeta = depth, radius, amplitude
    w = np.sqrt(2.0 * g * z0) / R
    s = 2.0 * zeta * z0 / R**2
    xp = x - center[0]
    if dim == 2:
        yp = y - center[1]
        eta = z0 + s * (xp * np.cos(w * t) - yp * np.sin(w * t)) - zeta**2 * z0 / R**2
        b = z0 * (xp**2 + yp**2) / R**2
        v = np.full_like(x, -zeta * w * np.cos(w * t))
    else:
        eta = z0 + s * xp * np.cos(w * t) - zeta**2 * z0 / R**2 * np.cos(w * t) ** 2
        b = z0 * xp**2 / R**2
        v = np.zeros_like(x)
    u = np.full_like(x, -zeta * w * np.sin(w * t))
    return eta, np.maximum(eta - b, 0.0), u, v


def thacker_period(radius, depth, g=9.81):
    return 2.0 * np.pi * radius / np.sqrt(2.0 * g * depth)


def solitary(x, t, depth, height, x0, g=9.81):
    """The solitary wave of physics.md 9b (shallow-water form, no dispersion): (eta - h0, u) with
    eta' = H sech^2(k (x - x0 - c t)), k = sqrt(3 H / (4 h0^3)), c = sqrt(g (h0 + H)),
    u = c eta' / (h0 + eta'). Exact for the KdV/Boussinesq wave; for the SWE only the t = 0 shape."""
    k = np.sqrt(3.0 * height / (4.0 * depth**3))
    c = np.sqrt(g * (depth + height))
    e = height / np.cosh(k * (np.asarray(x, dtype=float) - x0 - c * t)) ** 2
    return e, c * e / (depth + e)
