"""Time integrators for the particle state (x, v); one registry entry each.

The depth is never integrated: each evaluation rhs(p, since) solves it from the current positions
(the Newton-Raphson depth solve, started from the continuity equation over the time `since` the
previous evaluation) and returns the accelerations. Integrators differ in how many
evaluations a step costs and in how large a CFL number they take:

- "rk4": classic fourth-order Runge-Kutta (the paper, section 3.4): four evaluations per step,
  the first being the caller's (made at the end of the previous step). The paper's reference.
- "leapfrog": kick-drift-kick (velocity Verlet, second order, symplectic for the conservative
  part; as SWE-SPHysics and PySPH step SPH): one evaluation per step. The viscosity, which
  depends on the velocity, sees the predicted end-of-step velocity v_n + dt a_n.

An integrator's `step(p, rhs, dt, acc)` advances p in place from the accelerations `acc` of the
current state; it returns the accelerations of the new state when it has evaluated them there
(leapfrog: the caller carries them to the next step), or None (rk4: the caller evaluates).
"""
from dataclasses import dataclass
from typing import Callable


def rk4_step(p, rhs, dt, acc):
    """Advance p (x, y, vx, vy) by dt. acc = rhs(p) at the current state (the k1 stage).

    x_{n+1} = x_n + dt/6 (v1 + 2 v2 + 2 v3 + v4), v_{n+1} = v_n + dt/6 (a1 + 2 a2 + 2 a3 + a4)."""
    x0, y0, u0, w0 = p.x.copy(), p.y.copy(), p.vx.copy(), p.vy.copy()
    ax, ay = acc
    sx, sy = u0.copy(), w0.copy()          # running sums of the position slopes
    su, sw = ax.copy(), ay.copy()          # running sums of the velocity slopes
    # (stage, weight, time since the previous evaluation: for the depth solve's first guess)
    for frac, weight, since in ((0.5, 2.0, 0.5), (0.5, 2.0, 0.0), (1.0, 1.0, 0.5)):
        ku, kw = p.vx, p.vy            # position slope: the previous stage's velocity
        p.x = x0 + frac * dt * ku
        p.y = y0 + frac * dt * kw
        p.vx = u0 + frac * dt * ax
        p.vy = w0 + frac * dt * ay
        ax, ay = rhs(p, since * dt)
        sx += weight * p.vx
        sy += weight * p.vy
        su += weight * ax
        sw += weight * ay
    p.x = x0 + dt / 6.0 * sx
    p.y = y0 + dt / 6.0 * sy
    p.vx = u0 + dt / 6.0 * su
    p.vy = w0 + dt / 6.0 * sw
    return None


def leapfrog_step(p, rhs, dt, acc):
    """Kick-drift-kick: v' = v_n + dt/2 a_n, x_{n+1} = x_n + dt v', a_{n+1} = rhs(x_{n+1}, v*) with
    the predicted velocity v* = v_n + dt a_n, v_{n+1} = v' + dt/2 a_{n+1}. Returns a_{n+1}."""
    ax, ay = acc
    hx = p.vx + 0.5 * dt * ax
    hy = p.vy + 0.5 * dt * ay
    p.x = p.x + dt * hx
    p.y = p.y + dt * hy
    p.vx = hx + 0.5 * dt * ax
    p.vy = hy + 0.5 * dt * ay
    bx, by = rhs(p, dt)
    p.vx = hx + 0.5 * dt * bx
    p.vy = hy + 0.5 * dt * by
    return bx, by


@dataclass(frozen=True)
class Integrator:
    name: str
    step: Callable
    cfl_max: float          # largest CFL number accepted in a case (stability, measured)


INTEGRATORS = {
    "rk4": Integrator("rk4", rk4_step, 2.0),
    "leapfrog": Integrator("leapfrog", leapfrog_step, 1.0),
}
