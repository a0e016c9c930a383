"""Momentum kernels: the variational force is minus the gradient of the energy (finite
differences), both forms conserve momentum, approximate -g grad h, and viscosity acts only on
approaching pairs; the eta-gradient form is exactly -g grad eta for a linear surface and zero for
still water over any bed."""
import numpy as np
import pytest

from parsw.kernels.depth import solve_depth
from parsw.kernels.momentum import (accel_eta, accel_variational, accel_vila, accel_vila_muscl,
                                    pair_alpha, renormalise, renormalise_dh, van_leer,
                                    viscosity_pi)
from parsw.kernels.smoothing import CUBIC_SPLINE, WENDLAND_C2, kernel_dwdr

from .lattice import cells, circle, jittered, sph, support

G = 9.81


def solve(x, y, vol, coef, dim, kind):
    n = x.size
    d, l, a = np.full(n, 1.0), np.empty(n), np.empty(n)
    _, nfail, _, _ = solve_depth(x, y, vol, coef, d.copy(), n, kind, dim, 1e-15, 100, 50.0, 50.0, *circle(n),
                              cells(x, y, 4.0), d, l, a)
    assert nfail == 0
    return d, l, a


def accel(x, y, vol, coef, dim, kind, form="variational", visc=(0.0, 0.0, 0.01), v=None):
    n = x.size
    d, l, a = solve(x, y, vol, coef, dim, kind)
    vx, vy = (np.zeros(n), np.zeros(n)) if v is None else v
    ax, ay = np.empty(n), np.empty(n)
    grid = cells(x, y, 4.0)
    sup, num = support(l), sph(kind, dim, G, visc)
    if form == "variational":
        accel_variational(x, y, vx, vy, vol, d, a, np.ones(x.size), sup, grid, num, n, ax, ay, np.empty(x.size))
    elif form == "vila_muscl":
        b, g, dh = np.empty((n, 4)), np.empty((n, 4)), np.empty((n, 2))
        renormalise_dh(x, y, vx, vy, vol, d, sup, grid, num, n, b, g, dh)
        accel_vila_muscl(x, y, vx, vy, vol, d, b, g, dh, np.ones(x.size), sup, grid, num, n, ax, ay,
                         np.empty(x.size))
    else:
        b = np.empty((n, 4))
        renormalise(x, y, vx, vy, vol, d, sup, grid, num, n, False, b, np.empty((0, 4)))
        accel_vila(x, y, vx, vy, vol, d, b, np.ones(x.size), sup, grid, num, n, np.ones(n, np.bool_), ax, ay, np.empty(x.size))
    return ax, ay, d


@pytest.mark.parametrize("dim", [1, 2])
@pytest.mark.parametrize("kind", [CUBIC_SPLINE, WENDLAND_C2])
def test_variational_force_is_energy_gradient(dim, kind):
    # E = (g/2) sum_i m_i h_i ; a_k = -(1/m_k) dE/dx_k
    x, y, vol, h0 = jittered(dim, n_side=9, depth=lambda x, y: 1.0 + 0.1 * x - 0.05 * y)
    coef = 1.3 * h0 ** (1.0 / dim)
    ax, ay, _ = accel(x, y, vol, coef, dim, kind)
    eps = 1e-6
    for k in [0, x.size // 2, x.size - 3]:
        for axis, a in ((0, ax), (1, ay)):
            if dim == 1 and axis == 1:
                continue
            e = []
            for s in (+1, -1):
                xx, yy = x.copy(), y.copy()
                (xx if axis == 0 else yy)[k] += s * eps
                d, _, _ = solve(xx, yy, vol, coef, dim, kind)
                e.append(0.5 * G * np.sum(vol * d))
            fd = -(e[0] - e[1]) / (2 * eps) / vol[k]
            assert a[k] == pytest.approx(fd, rel=1e-5, abs=1e-6 * G)


@pytest.mark.parametrize("form", ["variational", "vila", "vila_muscl"])
def test_momentum_conserved_and_viscosity_symmetric(form):
    x, y, vol, h0 = jittered(2, n_side=10, depth=lambda x, y: 1.0 + 0.1 * x)
    coef = 1.3 * h0 ** 0.5
    rng = np.random.default_rng(1)
    v = (rng.normal(size=x.size), rng.normal(size=x.size))
    ax, ay, _ = accel(x, y, vol, coef, 2, CUBIC_SPLINE, form, visc=(1.0, 2.0, 0.01), v=v)
    scale = np.sum(vol * np.hypot(ax, ay))
    assert abs(np.sum(vol * ax)) < 1e-12 * scale
    assert abs(np.sum(vol * ay)) < 1e-12 * scale


@pytest.mark.parametrize("form", ["variational", "vila", "vila_muscl"])
def test_interior_acceleration_is_minus_g_grad_depth(form):
    # regular lattice, depth linear in x: interior particles feel a = -g dh/dx to a few percent
    slope = 0.02
    x, y, vol, h0 = jittered(2, n_side=24, jitter=0.0, depth=lambda x, y: 2.0 + slope * x)
    coef = 1.3 * h0 ** 0.5
    ax, ay, d = accel(x, y, vol, coef, 2, CUBIC_SPLINE, form)
    inner = (x > 6) & (x < 18) & (y > 6) & (y < 18)
    assert np.allclose(ax[inner], -G * slope, rtol=0.03)
    assert np.max(np.abs(ay[inner])) < 0.03 * G * slope


def test_renormalised_gradient_exact_for_linear_fields():
    x, y, vol, h0 = jittered(2, n_side=12, jitter=0.2, seed=4)
    coef = 1.3 * h0 ** 0.5
    d, l, a = solve(x, y, vol, coef, 2, CUBIC_SPLINE)
    n = x.size
    b = np.empty((n, 4))
    renormalise(x, y, x, x, vol, d, support(l), cells(x, y, 4.0), sph(CUBIC_SPLINE, 2), n, False, b,
                np.empty((0, 4)))
    f = 3.0 * x - 2.0 * y
    w = vol / d
    for i in range(n):   # every particle, edges included: B restores first-order consistency
        dx, dy = x[i] - x, y[i] - y
        r = np.hypot(dx, dy)
        m = (r > 0) & (r < 2 * l[i])
        gw = np.array([kernel_dwdr(CUBIC_SPLINE, 2, rr, l[i]) / rr for rr in r[m]])
        gx, gy = gw * dx[m], gw * dy[m]
        sx = np.sum(w[m] * (f[m] - f[i]) * gx)
        sy = np.sum(w[m] * (f[m] - f[i]) * gy)
        Bi = b[i].reshape(2, 2)
        assert Bi @ np.array([sx, sy]) == pytest.approx([3.0, -2.0], rel=1e-10)


def test_viscosity_only_for_approaching_pairs():
    # receding pair: zero; approaching slower than the wave speed c: -alpha c mu / h with
    # mu = l v.x/(r^2 + eps l^2), whatever beta
    assert viscosity_pi(1.0, 0.0, 1.0, 0.0, 1.0, 1.3, 3.0, 1.0, 1.0, 2.0, 0.01) == 0.0
    mu = 1.3 * (-1.0) / (1.0 + 0.01 * 1.3**2)
    expect = -1.0 * 3.0 * mu / 1.5
    assert viscosity_pi(1.0, 0.0, -1.0, 0.0, 1.0, 1.3, 3.0, 1.5, 1.0, 2.0, 0.01) == pytest.approx(expect)
    # closing at a = 4.5 (r = 2, v.x = -9) with c = 3: the quadratic term beta s a^2 ramps in with
    # s = a / c - 1 = 0.5; from a = 2 c on it is whole
    mu = 1.3 * (-9.0) / (4.0 + 0.01 * 1.3**2)
    expect = (-1.0 * 3.0 * mu + 2.0 * 0.5 * 4.5**2) / 1.5
    assert viscosity_pi(2.0, 0.0, -4.5, 0.0, 4.0, 1.3, 3.0, 1.5, 1.0, 2.0, 0.01) == pytest.approx(expect)
    mu = 1.3 * (-14.0) / (4.0 + 0.01 * 1.3**2)
    expect = (-1.0 * 3.0 * mu + 2.0 * 1.0 * 7.0**2) / 1.5
    assert viscosity_pi(2.0, 0.0, -7.0, 0.0, 4.0, 1.3, 3.0, 1.5, 1.0, 2.0, 0.01) == pytest.approx(expect)
    # dry pair (c = 0): the quadratic term whole
    assert viscosity_pi(2.0, 0.0, -1.0, 0.0, 4.0, 1.3, 0.0, 1.5, 0.0, 2.0, 0.01) == pytest.approx(2.0 / 1.5)


@pytest.mark.parametrize("form", ["variational", "vila", "eta"])
def test_continuity_rate_predicts_the_next_depth(form):
    # d ln h / dt = d rate / alpha = -div v for v = G x (interior particles, on average; each one
    # to the scatter of the unrenormalised sum on a jittered cloud), and the guess
    # h exp(dt d rate / alpha) is the depth the solve finds after the particles move by v dt to
    # O(dt^2): far closer than the depth before the move
    x, y, vol, h0 = jittered(2, n_side=16, jitter=0.1, seed=2)
    coef = 1.3 * h0 ** 0.5
    n = x.size
    Gt = np.array([[0.3, -0.2], [0.5, -0.1]])
    vx, vy = Gt[0, 0] * x + Gt[0, 1] * y, Gt[1, 0] * x + Gt[1, 1] * y
    d, l, a = solve(x, y, vol, coef, 2, CUBIC_SPLINE)
    ax, ay, rate = np.empty(n), np.empty(n), np.empty(n)
    sup, num, grid = support(l), sph(CUBIC_SPLINE, 2, G), cells(x, y, 4.0)
    if form == "variational":
        accel_variational(x, y, vx, vy, vol, d, a, np.ones(x.size), sup, grid, num, n, ax, ay, rate)
    else:
        b = np.empty((n, 4))
        renormalise(x, y, vx, vy, vol, d, sup, grid, num, n, False, b, np.empty((0, 4)))
        if form == "vila":
            accel_vila(x, y, vx, vy, vol, d, b, np.ones(x.size), sup, grid, num, n, np.ones(n, np.bool_), ax, ay, rate)
        else:      # flat bed: eta = h
            accel_eta(x, y, vx, vy, vol, d, d.copy(), b, np.ones(x.size), sup, grid, num, n, ax, ay,
                      rate)
    dlnh = 2 * rate / a
    inner = (x > 5) & (x < 11) & (y > 5) & (y < 11)
    assert np.allclose(dlnh[inner], -np.trace(Gt), rtol=0.15)     # unrenormalised: scattered
    assert np.mean(dlnh[inner]) == pytest.approx(-np.trace(Gt), rel=0.02)
    dt = 0.01
    d1, _, _ = solve(x + dt * vx, y + dt * vy, vol, coef, 2, CUBIC_SPLINE)
    guess = d * np.exp(dt * dlnh)
    assert np.max(np.abs(guess - d1)[inner] / d1[inner]) < 0.05 * np.max(np.abs(d - d1)[inner] / d1[inner])


def eta_accel(x, y, vol, coef, eta, v=None, visc=(0.0, 0.0, 0.01), n_owned=None):
    """accel_eta on a cloud (cubic spline, 2D), as physics.py calls it: depth solve, then B from
    renormalise, then the eta-gradient sweep. Returns (ax, ay, rate, depth, hsml, alpha)."""
    n = x.size
    n_owned = n if n_owned is None else n_owned
    d, l, a = solve(x, y, vol, coef, 2, CUBIC_SPLINE)
    vx, vy = (np.zeros(n), np.zeros(n)) if v is None else v
    sup, num, grid = support(l), sph(CUBIC_SPLINE, 2, G, visc), cells(x, y, 4.0)
    b = np.empty((n, 4))
    renormalise(x, y, vx, vy, vol, d, sup, grid, num, n, False, b, np.empty((0, 4)))
    ax, ay, rate = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    accel_eta(x, y, vx, vy, vol, d, eta, b, np.ones(n), sup, grid, num, n_owned, ax, ay, rate)
    return ax, ay, rate, d, l, a


# a bumpy, sloping depth (the bed is eta - h): the eta form must not care what it is
def bumpy(x, y):
    return 1.5 + 0.05 * x + 0.3 * np.sin(0.9 * x) * np.cos(0.7 * y)


def test_eta_form_is_exactly_minus_g_grad_eta_for_a_linear_surface():
    # eta = 0.03 x - 0.02 y + 2.5 over a bumpy depth on a jittered cloud: B_i makes
    # sum_j w_j (eta_j - eta_i) B_i grad_i W_ij exact for linear eta with the same weights
    # w_j = m_j / h_j whatever h is, so a = -g grad eta at every particle, edges included (B is
    # well conditioned everywhere on this cloud), to round-off: sums of ~30 terms each 10-100
    # times the result, times B's conditioning, stay well inside the bound 1e-12 relative, while
    # any error in the formula (sign, weight, missing B, wrong l) is O(1e-2 to 1)
    x, y, vol, h0 = jittered(2, n_side=12, jitter=0.2, seed=5, depth=bumpy)
    coef = 1.3 * h0 ** 0.5
    eta = 0.03 * x - 0.02 * y + 2.5
    ax, ay, _, d, _, _ = eta_accel(x, y, vol, coef, eta, visc=(1.0, 2.0, 0.01))
    assert np.ptp(d) > 0.5                                   # the depth really varies
    assert np.max(np.abs(ax + G * 0.03)) < 1e-12 * G * 0.03
    assert np.max(np.abs(ay - G * 0.02)) < 1e-12 * G * 0.02
    # ghosts (j >= n_owned) are neighbours only: the owned result is the same, the rest untouched
    n_owned = x.size - 12
    gx, gy, _, _, _, _ = eta_accel(x, y, vol, coef, eta, visc=(1.0, 2.0, 0.01), n_owned=n_owned)
    assert np.array_equal(gx[:n_owned], ax[:n_owned]) and np.array_equal(gy[:n_owned], ay[:n_owned])
    assert np.all(np.isnan(gx[n_owned:]))


def test_eta_form_still_water_over_any_bed_is_exactly_at_rest():
    # eta = 1.7 everywhere, depth bumpy (bed = 1.7 - h): every eta_j - eta_i is 0.0, so the
    # acceleration is exactly zero (not merely small), with the viscosity on (v = 0: no pair
    # approaches). The depth-gradient (Vila) form on the same cloud gives |a| > 1 m/s^2 (the bed
    # terms, added elsewhere, cancel it only to the summation error): the check is not vacuous
    x, y, vol, h0 = jittered(2, n_side=12, jitter=0.2, seed=6, depth=bumpy)
    coef = 1.3 * h0 ** 0.5
    ax, ay, rate, _, _, _ = eta_accel(x, y, vol, coef, np.full(x.size, 1.7), visc=(1.0, 2.0, 0.01))
    assert np.all(ax == 0.0) and np.all(ay == 0.0) and np.all(rate == 0.0)
    vx, vy, _ = accel(x, y, vol, coef, 2, CUBIC_SPLINE, "vila")
    assert np.max(np.hypot(vx, vy)) > 1.0


def test_eta_form_viscosity_and_rate_match_their_formulas():
    # a converging flow (every pair approaches): the viscous part of accel_eta (visc on minus visc
    # off, the same eta) is -sum_j m_j Pi_ij grad_i W(x_ij, l_i) over i's own support (the
    # docstring), evaluated here pair by pair in numpy; the continuity rate is the same sum as
    # accel_variational's, sum_j m_j (v_i - v_j) . grad_i W(l_i). Both to round-off (bound 1e-13
    # relative)
    x, y, vol, h0 = jittered(2, n_side=12, jitter=0.2, seed=7, depth=bumpy)
    coef = 1.3 * h0 ** 0.5
    n = x.size
    v = (-0.4 * (x - 6.0) + 0.1 * (y - 6.0), -0.3 * (y - 6.0) - 0.1 * (x - 6.0))
    eta = 0.03 * x - 0.02 * y + 2.5
    visc = (1.0, 2.0, 0.01)
    ax1, ay1, rate, d, l, a = eta_accel(x, y, vol, coef, eta, v=v, visc=visc)
    ax0, ay0, rate0, _, _, _ = eta_accel(x, y, vol, coef, eta, v=v)
    assert np.array_equal(rate, rate0)
    num = sph(CUBIC_SPLINE, 2, G, visc)
    c = np.sqrt(G * d)
    ref = np.zeros((n, 2))
    for i in range(n):
        dx, dy = x[i] - x, y[i] - y
        r = np.hypot(dx, dy)
        for j in np.flatnonzero((r > 0) & (r < 2 * l[i])):
            dvx, dvy = v[0][i] - v[0][j], v[1][i] - v[1][j]
            r2 = r[j] ** 2
            cij = 0.5 * (c[i] + c[j])
            pij = viscosity_pi(dx[j], dy[j], dvx, dvy, r2, 0.5 * (l[i] + l[j]), cij, 0.5 * (d[i] + d[j]),
                               pair_alpha(num, 1.0, 1.0, dx[j], dy[j], dvx, dvy, r2, cij),
                               visc[1], visc[2])
            gw = kernel_dwdr(CUBIC_SPLINE, 2, r[j], l[i]) / r[j]
            ref[i] -= vol[j] * pij * gw * np.array([dx[j], dy[j]])
    scale = np.max(np.abs(ref))
    assert scale > 0.1                                        # the viscosity is really on
    assert np.max(np.abs(ax1 - ax0 - ref[:, 0])) < 1e-13 * scale
    assert np.max(np.abs(ay1 - ay0 - ref[:, 1])) < 1e-13 * scale
    rv = np.empty(n)
    accel_variational(x, y, v[0], v[1], vol, d, a, np.ones(n), support(l), cells(x, y, 4.0), num, n,
                      np.empty(n), np.empty(n), rv)
    assert np.max(np.abs(rate - rv)) < 1e-13 * np.max(np.abs(rv))


def test_van_leer_limits_to_the_neighbours_value_and_keeps_linear_fields():
    assert van_leer(0.3, 0.3) == pytest.approx(0.3)           # linear: the full increment
    assert van_leer(-0.2, 0.5) == 0.0                          # an extremum: first order
    for delta in (0.1, 0.5, 1.0, 5.0, 50.0):     # never past the neighbour's value (2 x half)
        assert 0.0 < van_leer(delta, 0.5) < 2 * 0.5
        assert van_leer(delta, 0.5) <= 2 * delta + 1e-15         # phi(r) <= 2 r


def test_depth_and_velocity_gradients_of_the_reconstruction_are_exact_for_linear_fields():
    x, y, vol, h0 = jittered(2, n_side=12, jitter=0.2, seed=4)
    coef = 1.3 * h0 ** 0.5
    d, l, a = solve(x, y, vol, coef, 2, CUBIC_SPLINE)
    n = x.size
    # a linear depth field and a linear velocity field handed to the sweep as "depth" and "v"
    h = 2.0 + 0.3 * x - 0.1 * y
    vx, vy = 1.0 + 0.2 * x + 0.5 * y, -0.4 * x + 0.1 * y
    b, g, dh = np.empty((n, 4)), np.empty((n, 4)), np.empty((n, 2))
    renormalise_dh(x, y, vx, vy, vol * h / d, h, support(l), cells(x, y, 4.0),
                   sph(CUBIC_SPLINE, 2), n, b, g, dh)
    assert np.allclose(dh, [0.3, -0.1], rtol=1e-10, atol=1e-12)
    assert np.allclose(g, [0.2, 0.5, -0.4, 0.1], rtol=1e-10, atol=1e-12)


def test_muscl_dissipation_sees_only_relative_motion():
    # a uniform velocity reconstructs u_L = u_R for every pair: no Riemann dissipation, the same
    # accelerations as at rest (Galilean invariance); so does a linear velocity field (the limiter
    # keeps it whole: second order); two streams colliding head on do dissipate
    x, y, vol, h0 = jittered(2, n_side=12, jitter=0.15, seed=6, depth=lambda x, y: 1.0 + 0.05 * x)
    coef = 1.3 * h0 ** 0.5
    n = x.size
    a0, b0, _ = accel(x, y, vol, coef, 2, CUBIC_SPLINE, "vila_muscl")
    a1, b1, _ = accel(x, y, vol, coef, 2, CUBIC_SPLINE, "vila_muscl",
                      v=(np.full(n, 1.5), np.full(n, -0.7)))
    assert np.allclose(a1, a0, rtol=1e-12, atol=1e-13) and np.allclose(b1, b0, rtol=1e-12, atol=1e-13)
    a2, _, _ = accel(x, y, vol, coef, 2, CUBIC_SPLINE, "vila_muscl", v=(-0.1 * (x - 6.0), 0 * x))
    inner = (x > 3) & (x < 9) & (y > 3) & (y < 9)
    assert np.allclose(a2[inner], a0[inner], rtol=1e-9, atol=1e-10)
    a3, _, _ = accel(x, y, vol, coef, 2, CUBIC_SPLINE, "vila_muscl",
                     v=(np.where(x < 6.0, 0.5, -0.5), 0 * x))
    assert np.max(np.abs(a3 - a0)) > 0.1
