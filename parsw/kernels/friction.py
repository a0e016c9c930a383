"""Manning bed friction, semi-implicit (physics.md section 3).

    v <- v* / (1 + dt g n^2 |v*| / max(h, h_dry)^(4/3))

unconditionally stable, never reverses the flow; h_dry is the one dry threshold of the case."""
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
