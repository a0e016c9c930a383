"""The few typed records that kernels take instead of long positional lists (Numba compiles
namedtuples of arrays and scalars as structs).

- Sph: the numerics every sweep reads: kernel id, dimension, gravity, the artificial viscosity
  (alpha_Pi, beta_Pi, eps) and the viscosity switch's pair scale K_p (0: no switch).
- Support: the local particles' supports: smoothing length l, inverse shape metric M^-1 (rows
  (ixx, ixy, iyy); empty for the circular kernel), the half-widths (bx, by) of the box around the
  support r' < 2 l (neighbours.support_boxes), and whether the kernel is elliptic.
- Grid (kernels/neighbours.py): the cell list.
"""
from collections import namedtuple

import numpy as np

from parsw.kernels.neighbours import support_boxes

Sph = namedtuple("Sph", "kind dim g visc_alpha visc_beta visc_eps pair_scale")
Support = namedtuple("Support", "hsml minv bx by aniso")


def make_support(hsml, minv, aniso):
    """The Support of local particles with smoothing lengths `hsml` and shapes `minv`."""
    n = hsml.shape[0]
    bx, by = np.empty(n), np.empty(n)
    support_boxes(hsml, minv, aniso, 2.0, bx, by)
    return Support(hsml, minv if aniso else np.empty((0, 3)), bx, by, bool(aniso))
