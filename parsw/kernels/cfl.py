"""Time-step limits: the CFL condition (the paper's eq. 15) dt = CFL min_i l_i / (c_i + |v_i|),
c_i = sqrt(g h_i), and the force condition dt = C_f min_i sqrt(l_i / |a_i|) (Monaghan 1992, as
SPH codes use it): where particles slam into a wall or each other the acceleration, not the
wave speed, limits the step."""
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


@njit
def min_force_time(ax, ay, hsml, n_owned):
    """min_i sqrt(l_i / |a_i|) over owned particles (inf when no particle accelerates)."""
    t = np.inf
    for i in range(n_owned):
        a2 = ax[i] * ax[i] + ay[i] * ay[i]
        if a2 > 0.0:
            t = min(t, np.sqrt(hsml[i] / np.sqrt(a2)))
    return t
