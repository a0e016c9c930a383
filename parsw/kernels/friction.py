"""Manning bed friction, semi-implicit (physics.md section 3).

    v <- v* / (1 + dt g n^2 |v*| / max(h, h_dry)^(4/3))

unconditionally stable, never reverses the flow; h_dry is the one dry threshold of the case.
n is one number (apply_manning) or one per particle (apply_manning_field: a friction map,
parsw/friction.py)."""
import numpy as np

from parsw.kernels import njit


@njit
def apply_manning(vx, vy, depth, n_owned, dt, g, manning, depth_floor):
    """Semi-implicit Manning friction in place on the owned particles."""
    k = dt * g * manning * manning
    for i in range(n_owned):
        speed = np.sqrt(vx[i] * vx[i] + vy[i] * vy[i])
        hd = max(depth[i], depth_floor)
        f = 1.0 / (1.0 + k * speed / hd ** (4.0 / 3.0))
        vx[i] *= f
        vy[i] *= f


@njit
def apply_manning_field(vx, vy, depth, n_owned, dt, g, manning, depth_floor):
    """Semi-implicit Manning friction in place on the owned particles, particle i with its own
    n_i = manning[i]:

        v_i <- v_i / (1 + dt g n_i^2 |v_i| / max(h_i, h_dry)^(4/3))

    the exact flow map over dt of dv/dt = -g S_f, S_f = n_i^2 |v| v / h^(4/3) the Manning
    friction slope, at fixed depth (physics.md section 3). The arithmetic is apply_manning's, in the same order: with every n_i equal to
    n both give the same bits."""
    for i in range(n_owned):
        k = dt * g * manning[i] * manning[i]
        speed = np.sqrt(vx[i] * vx[i] + vy[i] * vy[i])
        hd = max(depth[i], depth_floor)
        f = 1.0 / (1.0 + k * speed / hd ** (4.0 / 3.0))
        vx[i] *= f
        vy[i] *= f
