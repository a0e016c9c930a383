"""The initial lattice: where particles start (cell centres of a Cartesian lattice over the
domain, identical on every rank, global ids in lattice order), how large their volumes and
smoothing lengths are, and how close they may come to a wall. Scenes (parsw/scenes/) choose the
depth and velocity at the nodes; redistribution puts particles back on the same lattice."""
from collections import namedtuple

import numpy as np

from parsw.kernels.smoothing import KERNEL_IDS, kernel_w
from parsw.obstacles import obstacles_of
from parsw.particles import Particles


def wall_gap(case):
    """The closest a particle may come to a wall or an obstacle edge: a quarter of the initial
    spacing (lattice particles start half a spacing off the domain walls)."""
    return 0.25 * case.particles.spacing


def spacing(case):
    """(dx, dy) of the initial lattice; dy divides the y extent exactly (periodic sides)."""
    dx = case.particles.spacing
    if case.case.dim == 1:
        return dx, 1.0
    y0, y1 = case.domain.y
    ny = max(int(round((y1 - y0) / dx)), 1)
    return dx, (y1 - y0) / ny


def columns(lo, hi, dx):
    """Cell-centred lattice coordinates lo + (i + 1/2) dx inside [lo, hi)."""
    n = int(np.floor((hi - lo) / dx + 1e-9))
    return lo + (np.arange(n) + 0.5) * dx


class Window(namedtuple("Window", "i0 i1 axis", defaults=(0,))):
    """The lattice lines i0 .. i1 - 1 along `axis` (0: columns, x centres i0 .. i1 - 1 of `axes`;
    1: rows, y centres): one rank's strip of the initial lattice (parallel/initial.py). A plain
    (i0, i1) means columns."""


def window_of(window):
    """A Window of a window given as (i0, i1), (i0, i1, axis) or a Window (None stays None)."""
    return None if window is None else Window(*window)


def column_index(case, x):
    """The lattice column of positions x on the initial lattice: the index into axes' x centres
    (x = x_lo + (i + 1/2) dx)."""
    return np.rint((np.asarray(x) - case.domain.x[0]) / spacing(case)[0] - 0.5).astype(np.int64)


def row_index(case, y):
    """The lattice row of positions y on the initial lattice: the index into axes' y centres
    (y = y_lo + (j + 1/2) dy; 0 in 1D)."""
    if case.case.dim == 1:
        return np.zeros(np.shape(y), np.int64)
    return np.rint((np.asarray(y) - case.domain.y[0]) / spacing(case)[1] - 0.5).astype(np.int64)


def line_index(case, x, y, axis):
    """The lattice line along `axis` of the positions (x, y): the column (axis 0) or the row
    (axis 1)."""
    return column_index(case, x) if axis == 0 else row_index(case, y)


def axes(case):
    """(x centres, y centres, dx, dy) of the full initial lattice (y: [0] in 1D)."""
    x0, x1 = case.domain.x
    dx, dy = spacing(case)
    xs = columns(x0, x1, dx)
    ys = columns(*case.domain.y, dy) if case.case.dim == 2 else np.zeros(1)
    return xs, ys, dx, dy


def nodes(case, window=None):
    """The lattice over the whole domain, or over the lines of a Window (one rank's strip):
    (x, y, area) arrays, ordered by x then y (by y then x over a window of rows: line by line,
    as the strips number them)."""
    xs, ys, dx, dy = axes(case)
    window = window_of(window)
    if window is not None and window.axis == 1:
        ys = ys[window.i0:window.i1]
        Y, X = np.meshgrid(ys, xs, indexing="ij")
        return X.ravel(), Y.ravel(), np.full(X.size, dx * dy)
    if window is not None:
        xs = xs[window.i0:window.i1]
    if case.case.dim == 1:
        return xs, np.zeros_like(xs), np.full(xs.size, dx)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return X.ravel(), Y.ravel(), np.full(X.size, dx * dy)


def wet(case, x, y, area, h, u=None, v=None):
    """The nodes where the depth exceeds the wet threshold (particles.wet_depth), outside the
    obstacles and at least the wall gap away from them: (x, y, h, area, u, v) arrays."""
    keep = h > case.particles.wet_depth
    if case.obstacles:
        keep &= obstacles_of(case).clear(x, y, wall_gap(case))
    u = np.zeros_like(x) if u is None else np.broadcast_to(u, x.shape)
    v = np.zeros_like(x) if v is None else np.broadcast_to(v, x.shape)
    return x[keep], y[keep], h[keep], area[keep], u[keep].copy(), v[keep].copy()


def lattice_sum(kind, dim, hsml, dx, dy):
    """S = sum over an infinite lattice (spacing dx, dy) of w W(x_k, l), w = dx dy (dx in 1D).

    The summation depth of a lattice of volumes m = w h0 is S h0, not h0 (S = 1.0034 for the cubic
    spline at l = 1.3 dx in 1D): volumes are set to w h0 / S so that still water starts at h0."""
    k = int(np.ceil(2.0 * hsml / min(dx, dy))) + 1
    offs = np.arange(-k, k + 1)
    if dim == 1:
        return dx * sum(kernel_w(kind, 1, abs(i * dx), hsml) for i in offs)
    return dx * dy * sum(kernel_w(kind, 2, float(np.hypot(i * dx, j * dy)), hsml)
                         for i in offs for j in offs)


def initial_hsml(case):
    """l0 = hsml_factor times the lattice spacing (sqrt(dx dy) in 2D)."""
    dx, dy = spacing(case)
    return case.particles.hsml_factor * (dx if case.case.dim == 1 else np.sqrt(dx * dy))


def hsml_cap(case):
    """Largest smoothing length allowed: hsml_max_factor times the initial l0."""
    return case.particles.hsml_max_factor * initial_hsml(case)


def hsml_floor(case):
    """Smallest smoothing length allowed (0: none): hsml_min_factor times the initial l0
    (kernels/depth.py solve_depth)."""
    return case.particles.hsml_min_factor * initial_hsml(case)


def make_particles(case, x, y, depth0, area, vx, vy):
    """Particles on lattice nodes with volumes area h / S (S: lattice_sum), the circular kernel
    shape and global ids 0..n-1 (callers offset them where ids must stay unique)."""
    dim = case.case.dim
    dx, dy = spacing(case)
    hsml0 = initial_hsml(case)
    n = x.size
    norm = lattice_sum(KERNEL_IDS[case.numerics.kernel], dim, hsml0, dx, dy)
    return Particles(x=x, y=y, vx=vx, vy=vy, volume=area * depth0 / norm,
                     hsml_coef=hsml0 * depth0 ** (1.0 / dim), depth=depth0.copy(),
                     hsml=np.full(n, hsml0), alpha=dim * depth0, mxx=np.ones(n), mxy=np.zeros(n),
                     myy=np.ones(n), gid=np.arange(n, dtype=np.int64))
