"""Classic fourth-order Runge-Kutta for the particle state (x, v) (the paper, section 3.4).

The depth is not integrated: each stage's rhs solves it from the stage positions, so one step is
four (depth solve + force) evaluations; the first is the caller's, made at the start of the step."""


def rk4_step(p, rhs, dt, acc):
    """Advance p (x, y, vx, vy) by dt. acc = rhs(p) at the current state (the k1 stage).

    x_{n+1} = x_n + dt/6 (v1 + 2 v2 + 2 v3 + v4), v_{n+1} = v_n + dt/6 (a1 + 2 a2 + 2 a3 + a4)."""
    x0, y0, u0, w0 = p.x.copy(), p.y.copy(), p.vx.copy(), p.vy.copy()
    ax, ay = acc
    sx, sy = u0.copy(), w0.copy()          # running sums of the position slopes
    su, sw = ax.copy(), ay.copy()          # running sums of the velocity slopes
    for frac, weight in ((0.5, 2.0), (0.5, 2.0), (1.0, 1.0)):
        ku, kw = p.vx, p.vy            # position slope: the previous stage's velocity
        p.x = x0 + frac * dt * ku
        p.y = y0 + frac * dt * kw
        p.vx = u0 + frac * dt * ax
        p.vy = w0 + frac * dt * ay
        ax, ay = rhs(p)
        sx += weight * p.vx
        sy += weight * p.vy
        su += weight * ax
        sw += weight * ay
    p.x = x0 + dt / 6.0 * sx
    p.y = y0 + dt / 6.0 * sy
    p.vx = u0 + dt / 6.0 * su
    p.vy = w0 + dt / 6.0 * sw
