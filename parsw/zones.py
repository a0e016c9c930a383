"""Zones: where the water of a source or of the rain comes to the ground (parsw/sources.py says
how it is shared out). A zone is the case's lattice nodes k inside an area (the initial
lattice's, spacing dx, dy, node area w = dx dy; dx in 1D), clear of the obstacles, with the
factor f_k of each node's volume, the series s(t), the weight of the particles on wet ground,
the volume H_k each node holds on dry ground and the threshold m* at which a held volume makes
a particle. A particle covers the nodes within its kernel support (2 l_i / dx cells around its
lattice cell, rounded up, at least K = floor(2 l0 / dx), at most REACH K)."""
import numpy as np

from parsw.boundaries import series_max
from parsw.kernels.smoothing import KERNEL_IDS
from parsw.lattice import (axes, column_index, initial_hsml, lattice_sum, nodes, row_index,
                           spacing, wall_gap)
from parsw.obstacles import obstacles_of

REACH = 4               # a particle covers the nodes within its support, up to REACH supports at l0


def grow(mask, k):
    """mask (2D bool) dilated by a square of half-width k cells: True where any cell within k
    (along each axis) is True (a box sum from the summed-area table)."""
    if k <= 0:
        return mask.copy()
    ni, nj = mask.shape
    c = np.zeros((ni + 1, nj + 1), np.int64)
    c[1:, 1:] = np.cumsum(np.cumsum(mask, axis=0), axis=1)
    i = np.arange(ni)
    j = np.arange(nj)
    i0, i1 = np.clip(i - k, 0, ni), np.clip(i + k + 1, 0, ni)
    j0, j1 = np.clip(j - k, 0, nj), np.clip(j + k + 1, 0, nj)
    box = (c[i1][:, j1] - c[i0][:, j1] - c[i1][:, j0] + c[i0][:, j0])
    return box > 0


def zone_nodes(case, inside):
    """(x, y) of the case's lattice nodes where inside(x, y) holds, clear of the obstacles (as
    the initial lattice: parsw/lattice.wet)."""
    x, y, _ = nodes(case)
    keep = inside(x, y)
    if case.obstacles:
        keep &= obstacles_of(case).clear(x, y, wall_gap(case))
    return x[keep], y[keep]


def new_depth(case, value):
    """h*: the depth a particle made on dry ground has (at least particles.wet_depth)."""
    wet = case.particles.wet_depth
    return wet if value is None else max(float(value), wet)


class Zone:
    """The nodes of one source or of the rain: positions (x, y), lattice indices, the factor f_k
    of each node's volume, the series s(t), the weight rho(x, y) of the particles on wet ground,
    the held volume H_k, the threshold m*. `book`: the ledger entry ("sources", "rain");
    `loss`: the infiltration rate [m/s] on what its dry nodes hold."""

    def __init__(self, case, name, book, x, y, factor, series, weight, depth, loss=0.0):
        self.name, self.book = name, book
        self.x, self.y = np.asarray(x, float), np.asarray(y, float)
        self.ix = column_index(case, self.x)
        self.iy = row_index(case, self.y)
        self.factor = np.asarray(factor, float)
        self.series, self.weight = series, weight
        self.dim = case.case.dim
        dx, dy = spacing(case)
        self.w = dx * dy if self.dim == 2 else dx
        self.norm = lattice_sum(KERNEL_IDS[case.numerics.kernel], self.dim, initial_hsml(case),
                                dx, dy)
        self.threshold = self.w * depth / self.norm
        self.l0 = initial_hsml(case)
        self.loss = float(loss)
        self.held = np.zeros(self.x.size)
        # the cells whose particles can cover a node: the nodes' box grown by K cells
        self.dn = min(dx, dy) if self.dim == 2 else dx
        self.k = max(int(np.floor(2.0 * self.l0 / self.dn + 1e-9)), 1)
        xs, ys, _, _ = axes(case)
        far = REACH * self.k
        self.i0 = max(int(self.ix.min()) - far, 0)
        self.i1 = min(int(self.ix.max()) + far + 1, xs.size)
        self.j0 = max(int(self.iy.min()) - far, 0)
        self.j1 = min(int(self.iy.max()) + far + 1, ys.size)
        self.cells = (self.i1 - self.i0) * (self.j1 - self.j0)

    def occupancy(self, ci, cj, hsml):
        """The cells of the zone's box (flat, 1 or 0) that this rank's particles cover: those
        within a particle's kernel support of its lattice cell (ci, cj), 2 l / dx cells
        rounded up, at least K and at most REACH K."""
        ni, nj = self.i1 - self.i0, self.j1 - self.j0
        a, b = ci - self.i0, cj - self.j0
        m = (a >= 0) & (a < ni) & (b >= 0) & (b < nj)
        reach = np.clip(np.ceil(2.0 * hsml[m] / self.dn - 1e-9), self.k,
                        REACH * self.k).astype(np.int64)
        cover = np.zeros((ni, nj), bool)
        flat = a[m] * nj + b[m]
        for k in np.unique(reach):
            cells = np.bincount(flat[reach == k], minlength=ni * nj).reshape(ni, nj) > 0
            cover |= grow(cells, int(k))
        return cover.ravel().astype(np.float64)

    def covered(self, counts):
        """Mask of the nodes some particle covers, from the sum over ranks of occupancy."""
        ni, nj = self.i1 - self.i0, self.j1 - self.j0
        return (counts.reshape(ni, nj) > 0.0)[self.ix - self.i0, self.iy - self.j0]

    def coming_time(self, t, t_end):
        """m* over the fastest a node can receive water over [t, t_end] (inf: none comes)."""
        top = float(self.factor.max(initial=0.0)) * series_max(self.series, t, t_end)
        return self.threshold / top if top > 0.0 else np.inf

    def state(self):
        k = np.flatnonzero(self.held)
        return dict(nodes=k.tolist(), held=self.held[k].tolist())

    def restore(self, s):
        held = np.zeros(self.x.size)
        k = np.asarray(s["nodes"], np.int64)
        if k.size and (k.min() < 0 or k.max() >= held.size):
            raise ValueError(f"water held by {self.name}: a node index outside its "
                             f"{held.size} nodes")
        held[k] = np.asarray(s["held"], float)
        self.held = held
