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


def test_cfl():
    vx = np.array([1.0, 0.0])
    vy = np.array([0.0, 0.0])
    depth = np.array([1.0, 4.0])
    hsml = np.array([1.0, 1.0])
    expect = min(1.0 / (np.sqrt(9.81) + 1.0), 1.0 / np.sqrt(9.81 * 4))
    assert min_cfl_time(vx, vy, depth, hsml, 2, 9.81) == pytest.approx(expect)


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
