"""Depth and velocity at points (gauges, profiles) by SPH interpolation from particles.

Each rank adds its own particles' share of the sums (kernels/interpolate.py) and a sum over the
ranks finishes them, so a point reads the same wherever it lies relative to the strips. Periodic
sides (y, and x when its ends are periodic) are handled by image particles, corners included, and
walls by mirror images (normal velocity reversed), as in the physics: a gauge next to a wall reads
the full depth, not the half-support sum."""
import numpy as np

from parsw.boundaries import sampling_images
from parsw.kernels.anisotropic import inverse_metric
from parsw.kernels.interpolate import finish_points, point_sums
from parsw.kernels.neighbours import make_grid
from parsw.kernels.smoothing import KERNEL_IDS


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
    pts = [np.arange(x.size), x, y, np.ones(x.size), np.ones(x.size)] + ([minv] if aniso else [])
    # (an image's kernel is the image of its source's: its inverse metric transformed too)
    idx, x, y, sx, sy, *rest = sampling_images(case, pts, cell)
    if aniso:
        minv = np.ascontiguousarray(rest[0])
    grid = make_grid(x, y, cell)
    point_sums(np.ascontiguousarray(px, dtype=float), np.ascontiguousarray(py, dtype=float), x, y,
               sx * get("vx")[idx], sy * get("vy")[idx], get("volume")[idx], get("depth")[idx],
               get("hsml")[idx], minv, aniso, KERNEL_IDS[case.numerics.kernel], case.case.dim,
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


def interpolate_global(case, comm, parts, px, py, eta=None, bed_points=None, capped=False):
    """Depth and velocity at points from the particles of all ranks (collective). With the
    particles' surface elevations `eta`, also the surface at the points: Shepard-interpolated
    (sum w eta W / S, smooth across sloping beds) where S >= 1/2, else bed + depth. With
    `capped`, past the water's edge (S < 1/2) the lower of the two: beyond a shoreline on a
    rising bank the kernel's tail puts bed + depth above the water's own surface, which a
    boundary reading the interior there would impose as water standing above the lake."""
    from parsw.parallel.mpi import MPI
    sums = local_sums(case, parts, px, py, eta)
    total = np.empty_like(sums)
    comm.Allreduce(sums, total, op=MPI.SUM)
    h, u, v = finish(total)
    if eta is None:
        return h, u, v
    s = total[:, 1]
    b = np.zeros_like(h) if bed_points is None else bed_points
    shepard = total[:, 4] / np.where(s > 0, s, 1.0)
    edge = np.minimum(b + h, np.where(s > 0, shepard, np.inf)) if capped else b + h
    e = np.where(s >= 0.5, shepard, edge)
    return h, u, v, e
