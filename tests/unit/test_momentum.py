"""Momentum kernels: the variational force is minus the gradient of the energy (finite
differences), both forms conserve momentum, approximate -g grad h, and viscosity acts only on
approaching pairs."""
import numpy as np
import pytest

from parsw.kernels.depth import solve_depth
from parsw.kernels.momentum import accel_variational, accel_vila, renormalise, viscosity_pi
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
    else:
        b = np.empty((n, 4))
        renormalise(x, y, vx, vy, vol, d, sup, grid, num, n, False, b, np.empty((0, 4)))
        accel_vila(x, y, vx, vy, vol, d, b, np.ones(x.size), sup, grid, num, n, ax, ay, np.empty(x.size))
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


@pytest.mark.parametrize("form", ["variational", "vila"])
def test_momentum_conserved_and_viscosity_symmetric(form):
    x, y, vol, h0 = jittered(2, n_side=10, depth=lambda x, y: 1.0 + 0.1 * x)
    coef = 1.3 * h0 ** 0.5
    rng = np.random.default_rng(1)
    v = (rng.normal(size=x.size), rng.normal(size=x.size))
    ax, ay, _ = accel(x, y, vol, coef, 2, CUBIC_SPLINE, form, visc=(1.0, 2.0, 0.01), v=v)
    scale = np.sum(vol * np.hypot(ax, ay))
    assert abs(np.sum(vol * ax)) < 1e-12 * scale
    assert abs(np.sum(vol * ay)) < 1e-12 * scale


@pytest.mark.parametrize("form", ["variational", "vila"])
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
    # receding pair: zero; approaching: (-alpha c mu + beta mu^2)/h with mu = l v.x/(r^2 + eps l^2)
    assert viscosity_pi(1.0, 0.0, 1.0, 0.0, 1.0, 1.3, 3.0, 1.0, 1.0, 2.0, 0.01) == 0.0
    mu = 1.3 * (-1.0) / (1.0 + 0.01 * 1.3**2)
    expect = (-1.0 * 3.0 * mu + 2.0 * mu**2) / 1.5
    assert viscosity_pi(1.0, 0.0, -1.0, 0.0, 1.0, 1.3, 3.0, 1.5, 1.0, 2.0, 0.01) == pytest.approx(expect)


@pytest.mark.parametrize("form", ["variational", "vila"])
def test_continuity_rate_predicts_the_next_depth(form):
    # d ln h / dt = d rate / alpha = -div v for v = G x (interior particles: 2 % on average), and the
    # guess h exp(dt d rate / alpha) is the depth the solve finds after the particles move by v dt
    # to O(dt^2): far closer than the old depth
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
        accel_vila(x, y, vx, vy, vol, d, b, np.ones(x.size), sup, grid, num, n, ax, ay, rate)
    dlnh = 2 * rate / a
    inner = (x > 5) & (x < 11) & (y > 5) & (y < 11)
    assert np.allclose(dlnh[inner], -np.trace(Gt), rtol=0.15)     # unrenormalised: 12 % scatter
    assert np.mean(dlnh[inner]) == pytest.approx(-np.trace(Gt), rel=0.02)
    dt = 0.01
    d1, _, _ = solve(x + dt * vx, y + dt * vy, vol, coef, 2, CUBIC_SPLINE)
    guess = d * np.exp(dt * dlnh)
    assert np.max(np.abs(guess - d1)[inner] / d1[inner]) < 0.05 * np.max(np.abs(d - d1)[inner] / d1[inner])
