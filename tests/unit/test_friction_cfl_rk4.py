"""Friction update, CFL step and the RK4 integrator's order."""
import numpy as np
import pytest

from parsw.integrator import rk4_step
from parsw.kernels.cfl import min_cfl_time
from parsw.kernels.friction import apply_manning


def test_manning_semi_implicit():
    vx = np.array([2.0, -1.0, 0.0])
    vy = np.array([0.0, 1.0, 0.0])
    depth = np.array([1.0, 1e-6, 0.5])
    dt, g, n, hdry = 0.1, 9.81, 0.03, 1e-3
    expect_f = [1 / (1 + dt * g * n * n * 2.0 / 1.0), 1 / (1 + dt * g * n * n * np.sqrt(2) / hdry ** (4 / 3))]
    apply_manning(vx, vy, depth, 3, dt, g, n, hdry)
    assert vx[0] == pytest.approx(2.0 * expect_f[0])
    assert vx[1] == pytest.approx(-1.0 * expect_f[1]) and vy[1] == pytest.approx(expect_f[1])
    assert vx[1] < 0 and vy[1] > 0        # slowed, never reversed
    assert vx[2] == 0.0


def manning_exact(v0, t, g, n, h):
    """dv/dt = -g n^2 |v| v / h^(4/3) at fixed depth: the direction is kept and the speed s obeys
    s' = -k s^2 (k = g n^2 / h^(4/3)), so v(t) = v0 / (1 + k |v0| t)."""
    return v0 / (1.0 + g * n * n * np.hypot(*v0) * t / h ** (4.0 / 3.0))


@pytest.mark.parametrize("nsteps", [1, 10, 1000])
def test_manning_matches_the_exact_decay_at_any_step(nsteps):
    # The semi-implicit update v <- v / (1 + dt k |v|) is the exact flow map of s' = -k s^2 over dt
    # (1/s grows by exactly k dt per step; the direction is kept), so the scheme has no truncation
    # error: one 10 s step and 1000 steps of 0.01 s both land on v0 / (1 + k |v0| t). Particles:
    # deep (h = 1 m, k|v0|t = 0.18), shallow (0.05 m, 7.6), below the dry threshold (held at
    # h_dry: 441, the speed falls to 0.2 %) and at rest. The relative error is round-off,
    # compounding per step; bound 1e-13, where a first-order scheme would be off by
    # ~k|v0|dt / 2: 0.09 to 200 (one step), 1e-4 (1000 steps).
    g, n, hdry, t = 9.81, 0.03, 1e-3, 10.0
    vx = np.array([2.0, -1.5, 0.3, 0.0])
    vy = np.array([0.0, 0.5, -0.4, 0.0])
    depth = np.array([1.0, 0.05, 1e-5, 0.7])
    v0 = np.array([vx.copy(), vy.copy()])
    dt = t / nsteps
    for _ in range(nsteps):
        apply_manning(vx, vy, depth, 4, dt, g, n, hdry)
    expect = manning_exact(v0, t, g, n, np.maximum(depth, hdry))
    assert np.all(np.abs(vx - expect[0]) <= 1e-13 * np.abs(expect[0]))
    assert np.all(np.abs(vy - expect[1]) <= 1e-13 * np.abs(expect[1]))
    assert vx[3] == 0.0 and vy[3] == 0.0


def test_manning_error_does_not_depend_on_the_step():
    # the convergence check exactness implies: from 1 to 256 steps over 2 s (dt halved, then
    # quartered) the error stays at round-off (bound 1e-14) instead of
    # falling with dt; an explicit (first-order) update of the same ODE is off by 0.16 at one
    # step and 4e-4 at 256. k |v0| t = 0.40: the flow slows to 71 % of v0.
    g, n, t, h = 9.81, 0.04, 2.0, 0.2
    v0 = np.array([[1.2], [0.9]])
    exact = manning_exact(v0, t, g, n, h)[:, 0]
    assert exact[0] == pytest.approx(0.713 * v0[0, 0], rel=1e-3)
    for nsteps in (1, 2, 4, 16, 64, 256):
        vx, vy = v0[0].copy(), v0[1].copy()
        for _ in range(nsteps):
            apply_manning(vx, vy, np.array([h]), 1, t / nsteps, g, n, 1e-3)
        assert abs(vx[0] / exact[0] - 1.0) < 1e-14, nsteps
        assert abs(vy[0] / exact[1] - 1.0) < 1e-14, nsteps


def test_cfl():
    vx = np.array([1.0, 0.0])
    vy = np.array([0.0, 0.0])
    depth = np.array([1.0, 4.0])
    hsml = np.array([1.0, 1.0])
    expect = min(1.0 / (np.sqrt(9.81) + 1.0), 1.0 / np.sqrt(9.81 * 4))
    none = np.zeros(2)
    assert min_cfl_time(vx, vy, depth, hsml, none, 0.0, 2, 9.81) == pytest.approx(expect)
    # a compressed particle adds the quadratic viscosity's signal speed 1.2 beta l max(rate, 0)
    # (Monaghan 1992); expansion (rate < 0) and beta = 0 add nothing
    rate = np.array([-5.0, 3.0])
    assert min_cfl_time(vx, vy, depth, hsml, rate, 0.0, 2, 9.81) == pytest.approx(expect)
    both = min(1.0 / (np.sqrt(9.81) + 1.0), 1.0 / (np.sqrt(9.81 * 4) + 1.2 * 2.0 * 3.0))
    assert min_cfl_time(vx, vy, depth, hsml, rate, 2.0, 2, 9.81) == pytest.approx(both)


class _P:
    pass


def test_rk4_is_fourth_order():
    # x'' = -x (harmonic oscillator): the error at t = 1 falls as dt^4
    def rhs(p, since=0.0):
        return -p.x, -p.y

    errs = []
    for nsteps in (10, 20, 40):
        p = _P()
        p.x, p.y = np.array([1.0]), np.array([0.0])
        p.vx, p.vy = np.array([0.0]), np.array([1.0])
        dt = 1.0 / nsteps
        for _ in range(nsteps):
            rk4_step(p, rhs, dt, rhs(p))
        errs.append(abs(p.x[0] - np.cos(1.0)) + abs(p.y[0] - np.sin(1.0)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 3.8)


def test_leapfrog_is_second_order_and_symplectic():
    # x'' = -x: the error at t = 1 falls as dt^2; over 1000 periods at 20 steps per period the
    # energy stays bounded (symplectic: no drift), where a non-symplectic second-order method drifts
    from parsw.integrator import leapfrog_step

    def rhs(p, since=0.0):
        return -p.x, -p.y

    errs = []
    for nsteps in (20, 40, 80):
        p = _P()
        p.x, p.y = np.array([1.0]), np.array([0.0])
        p.vx, p.vy = np.array([0.0]), np.array([1.0])
        dt = 1.0 / nsteps
        acc = rhs(p)
        for _ in range(nsteps):
            acc = leapfrog_step(p, rhs, dt, acc)
        errs.append(abs(p.x[0] - np.cos(1.0)) + abs(p.y[0] - np.sin(1.0)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 1.9) and np.all(orders < 2.2)
    p = _P()
    p.x, p.y, p.vx, p.vy = np.array([1.0]), np.array([0.0]), np.array([0.0]), np.array([0.0])
    dt = 2 * np.pi / 20
    acc = rhs(p)
    energy = []
    for _ in range(20 * 1000):
        acc = leapfrog_step(p, rhs, dt, acc)
        energy.append(0.5 * (p.vx[0] ** 2 + p.x[0] ** 2))
    energy = np.array(energy)
    assert np.max(np.abs(energy - 0.5)) < 0.03                 # bounded, ~ (dt/2)^2 / 2
    assert abs(energy[-2000:].mean() - energy[:2000].mean()) < 1e-4   # no secular drift


def test_leapfrog_returns_the_new_states_accelerations():
    from parsw.integrator import leapfrog_step
    calls = []

    def rhs(p, since=0.0):
        calls.append(p.x.copy())
        return -p.x, -p.y

    p = _P()
    p.x, p.y, p.vx, p.vy = np.array([1.0]), np.array([0.0]), np.array([0.5]), np.array([0.0])
    acc = leapfrog_step(p, rhs, 0.1, rhs(p))
    assert len(calls) == 2 and np.array_equal(acc[0], -p.x)       # one evaluation per step
