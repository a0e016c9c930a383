"""Small particle sets for kernel tests (no MPI): jittered lattices and their cell lists."""
import numpy as np

from parsw.kernels.neighbours import make_grid
from parsw.kernels.records import Sph, make_support


def jittered(dim, n_side=14, dx=1.0, jitter=0.15, seed=0, depth=lambda x, y: 2.0 + 0 * x):
    rng = np.random.default_rng(seed)
    if dim == 1:
        x = (np.arange(n_side * 3) + 0.5) * dx
        y = np.zeros_like(x)
    else:
        g = (np.arange(n_side) + 0.5) * dx
        X, Y = np.meshgrid(g, g, indexing="ij")
        x, y = X.ravel(), Y.ravel()
    x = x + rng.uniform(-jitter, jitter, x.size) * dx
    if dim == 2:
        y = y + rng.uniform(-jitter, jitter, y.size) * dx
    area = dx**dim
    h0 = depth(x, y)
    return x, y, area * h0, h0


def cells(x, y, cell):
    """The Grid of the points with cells of side `cell`."""
    return make_grid(x, y, cell)


def support(hsml, minv=None):
    """The Support record: circular kernel without minv, elliptic with it."""
    return make_support(hsml, np.empty((0, 3)) if minv is None else minv, minv is not None)


def sph(kind, dim, g=9.81, visc=(0.0, 0.0, 0.01), switch_scale=0.0):
    return Sph(kind, dim, g, *visc, switch_scale)


def circle(n):
    """Kernel-shape arguments (M^-1, a_max, aniso) of the circular kernel for n particles."""
    return np.empty((0, 3)), np.ones(n), False
