"""CFL time step (the paper's eq. 15): dt = CFL min_i l_i / (c_i + |v_i|), c_i = sqrt(g h_i)."""
import numpy as np

from parsw.kernels import njit


@njit
def min_cfl_time(vx, vy, depth, hsml, n_owned, g):
    """min_i l_i / (sqrt(g h_i) + |v_i|) over owned particles (inf when there are none)."""
    t = np.inf
    for i in range(n_owned):
        s = np.sqrt(g * max(depth[i], 0.0)) + np.sqrt(vx[i] * vx[i] + vy[i] * vy[i])
        if s > 0.0:
            t = min(t, hsml[i] / s)
    return t
