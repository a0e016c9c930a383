"""Rasters on the initial lattice held in strips: the well-balancing corrections (Simulation.
balance_bed, balance_forces), whose values come from the rest state's particles, without any
rank building or holding the whole raster.

Each rank computes the values at the lattice nodes of its own strip at set-up (its block of
lattice lines: columns, or rows for strips along y, kept for the run) and holds a window: the
lines that its particles can reach now (its strip plus a margin), fetched from the blocks'
holders (one alltoall of O(window)).
When the strips move (Domain.rebalance) the window is fetched anew. Points that every rank
asks about alike (gauges, the probe lines of the buffer sides) are answered by the rank whose
strip holds each point (Simulation.bed_points)."""
import numpy as np

from parsw.bathymetry import Raster
from parsw.parallel.mpi import MPI


class OutsideWindow(RuntimeError):
    """A strip raster was read where this rank holds no window (a bug: a point query that should
    have been collective)."""


class WindowRaster(Raster):
    """The lines [a, b) of a strip raster, refusing points beyond them (inside the lattice)."""

    def __init__(self, z, x0, y0, cell, source, cell_y, lo, hi, axis=0):
        super().__init__(z, x0, y0, cell, source, cell_y)
        self.lo, self.hi = lo, hi           # the range served (-inf / inf at the lattice ends)
        self.axis = axis                    # ... along x (0) or y (1)

    def _check(self, x, y):
        c = np.asarray(x if self.axis == 0 else y, dtype=float)
        if c.size and (c.min() < self.lo or c.max() > self.hi):
            name = "xy"[self.axis]
            raise OutsideWindow(f"{self.source}: read at {name} = {c.min():.6g} .. {c.max():.6g} "
                                f"m, this rank holds {self.lo:.6g} .. {self.hi:.6g} m")

    def value(self, x, y):
        self._check(x, y)
        return super().value(x, y)

    def values(self, x, y, out):
        self._check(x, y)
        super().values(x, y, out)


class StripRaster:
    """k rasters on the lattice axes (xs, ys, dx, dy), each rank holding the lines [c0, c1) of
    its strip along `axis` (blocks: k arrays (c1 - c0, ny) of columns, or (c1 - c0, nx) of rows
    for axis 1). Collective construction."""

    def __init__(self, comm, xs, ys, dx, dy, c0, c1, blocks, source, axis=0):
        self.comm = comm
        self.xs, self.ys, self.dx, self.dy = xs, ys, dx, dy
        self.axis = axis
        self.c0, self.c1 = int(c0), int(c1)
        self.blocks = [np.asarray(b, dtype=np.float64) for b in blocks]
        self.source = source
        self.largest = comm.allreduce(max((float(np.max(np.abs(b))) if b.size else 0.0)
                                          for b in self.blocks), op=_max())
        self.rasters = None
        self.span = (0, 0)

    @staticmethod
    def columns_of(xs, lo, hi):
        """The lines whose centres xs (lattice.axes' xs, or ys for rows) lie in the strip
        [lo, hi)."""
        return int(np.searchsorted(xs, lo, side="left")), int(np.searchsorted(xs, hi, side="left"))

    def window(self, lo, hi, margin):
        """Collective: fetch the lines within `margin` of the strip [lo, hi) (the other ranks
        fetch theirs in the same call). Returns the k WindowRasters."""
        xs, d = (self.xs, self.dx) if self.axis == 0 else (self.ys, self.dy)
        n = xs.size
        a = 0 if not np.isfinite(lo) else int(np.clip(np.floor((lo - margin - xs[0]) / d), 0, n))
        b = n if not np.isfinite(hi) else int(np.clip(np.ceil((hi + margin - xs[0]) / d) + 1, 0, n))
        a, b = min(a, max(n - 2, 0)), max(b, min(a + 2, n))   # bilinear needs two columns
        wants = self.comm.allgather((a, b))
        send = []
        for (wa, wb) in wants:
            s, e = max(wa, self.c0), min(wb, self.c1)
            send.append((s, [blk[s - self.c0:e - self.c0] for blk in self.blocks]) if e > s else None)
        got = self.comm.alltoall(send)
        ny = (self.ys, self.xs)[self.axis].size       # the other axis' nodes
        z = [np.zeros((b - a, ny)) for _ in self.blocks]
        for item in got:
            if item is not None:
                s, parts = item
                for zk, part in zip(z, parts):
                    zk[s - a:s - a + part.shape[0]] = part
        # served where the bilinear stencil and the central differences of the slopes lie
        # inside the window (beyond the lattice's ends the values are clamped, as whole)
        x_lo = -np.inf if a == 0 else xs[a + 1]
        x_hi = np.inf if b == n else xs[b - 2]
        self.span = (a, b)
        if self.axis == 0:
            self.rasters = [WindowRaster(zk, xs[a], self.ys[0], self.dx, self.source, self.dy,
                                         x_lo, x_hi) for zk in z]
        else:                 # rows: z[ix, iy] of the rows a .. b - 1
            self.rasters = [WindowRaster(np.ascontiguousarray(zk.T), self.xs[0], xs[a], self.dx,
                                         self.source, self.dy, x_lo, x_hi, 1) for zk in z]
        return self.rasters


def _max():
    return MPI.MAX
