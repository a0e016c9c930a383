"""Depth and velocity at points (gauges, profiles) by SPH interpolation from particles.

Each rank adds its own particles' share of the sums (kernels/interpolate.py) and a sum over the
ranks finishes them, so a point reads the same wherever it lies relative to the strips. Periodic
sides (y, and x when its ends are periodic) are handled by image particles, corners included."""
import numpy as np

from parsw.kernels.anisotropic import inverse_metric
from parsw.kernels.interpolate import finish_points, point_sums
from parsw.kernels.neighbours import make_grid
from parsw.kernels.smoothing import KERNEL_IDS


def _periodic_images(idx, a, b, lo, hi, cell):
    """Append the images, shifted by the period hi - lo along coordinate a, of the points within
    `cell` of either end of [lo, hi): (source indices, a, b) of points and images."""
    period = hi - lo
    near_lo = np.flatnonzero(a < lo + cell)
    near_hi = np.flatnonzero(a > hi - cell)
    return (np.concatenate([idx, idx[near_lo], idx[near_hi]]),
            np.concatenate([a, a[near_lo] + period, a[near_hi] - period]),
            np.concatenate([b, b[near_lo], b[near_hi]]))


def local_sums(case, parts, px, py, extra=None):
    """(npts, 5) partial sums (H, S, H vx, H vy, sum w f W) at (px, py) of the particles in
    `parts` (a dict of arrays or a Particles); f = extra per particle (default 0)."""
    get = parts.__getitem__ if isinstance(parts, dict) else lambda k: getattr(parts, k)
    x, y = get("x"), get("y")
    sums = np.zeros((px.size, 5))
    f = np.zeros(x.size) if extra is None else np.asarray(extra, dtype=float)
    if x.size == 0:
        return sums
    aniso = case.numerics.kernel_shape == "elliptic"
    if aniso:
        m = np.column_stack([get("mxx"), get("mxy"), get("myy")])
        minv, amax = np.empty((x.size, 3)), np.empty(x.size)
        inverse_metric(m, minv, amax)
    else:
        minv, amax = np.empty((0, 3)), np.ones(x.size)
    cell = 2.0 * float((get("hsml") * amax).max())
    idx = np.arange(x.size)
    if case.domain.x_lo == "periodic":
        idx, x, y = _periodic_images(idx, x, y, *case.domain.x, cell)
    if case.case.dim == 2 and case.domain.y_sides == "periodic":
        idx, y, x = _periodic_images(idx, y, x, *case.domain.y, cell)
    grid = make_grid(x, y, cell)
    point_sums(np.ascontiguousarray(px, dtype=float), np.ascontiguousarray(py, dtype=float), x, y,
               get("vx")[idx], get("vy")[idx], get("volume")[idx], get("depth")[idx],
               get("hsml")[idx], minv[idx] if aniso else minv, aniso, KERNEL_IDS[case.numerics.kernel], case.case.dim,
               grid, sums, f[idx])
    return sums


def finish(sums):
    """(depth, vx, vy) at the points from summed partial sums."""
    n = sums.shape[0]
    h, u, v = np.empty(n), np.empty(n), np.empty(n)
    finish_points(sums, h, u, v)
    return h, u, v


def interpolate(case, parts, px, py):
    """Depth and velocity at points from all the particles given (one rank's view)."""
    return finish(local_sums(case, parts, px, py))


def interpolate_global(case, comm, parts, px, py, eta=None, bed_points=None):
    """Depth and velocity at points from the particles of all ranks (collective). With the
    particles' surface elevations `eta`, also the surface at the points: Shepard-interpolated
    (sum w eta W / S, smooth across sloping beds) where S >= 1/2, else bed + depth."""
    from parsw.parallel.mpi import MPI
    sums = local_sums(case, parts, px, py, eta)
    total = np.empty_like(sums)
    comm.Allreduce(sums, total, op=MPI.SUM)
    h, u, v = finish(total)
    if eta is None:
        return h, u, v
    s = total[:, 1]
    b = np.zeros_like(h) if bed_points is None else bed_points
    e = np.where(s >= 0.5, total[:, 4] / np.where(s > 0, s, 1.0), b + h)
    return h, u, v, e
