"""The flood map: the maxima reached on a raster over the domain of the depth, the surface
elevation, the speed and the depth x speed (the hazard product, m^2/s), the hazard classes (the
highest AIDR 2017 combined hazard class and the largest FD2320 hazard rating reached, each step's
class from that step's depth and speed; docs/flood_hazard.md), the arrival time (the first time
the depth there exceeded `output.arrival_depth`) and the wet duration (the simulated time during
which it exceeded it).

The raster is held in strips like the particles: each rank keeps the columns of cells whose
centres lie in its strip (its own; the rows where the strips run along y, the raster then held
as its transpose, lines first) and a margin either side of the lines its own particles'
footprints actually reach across its strip edges (as the ghost layer is set by the supports
that cross an edge): the window grows, on that rank alone, when a footprint reaches beyond it,
and starts again from the strip's own lines whenever the strips move. Every step each rank
raises the cells under its own particles (kernels/raster.py) in its window; the margins' partial
maxima are folded onto the columns' owners (a maximum of maxima; the arrival is kept as the
maximum of -t, so that it reduces the same way) before any output and whenever the strips move,
so the maxima cost one pass over the particles per step and no communication. The wet duration cannot be a maximum of the ranks' own durations (a cell wet under
one rank's particles in one step and another's in the next would count once): every step each
rank marks the cells its particles make wet (a cell whose centre lies within one smoothing length
of a particle deeper than arrival_depth; the maxima's footprint, half the diagonal of a
particle's lattice cell, leaves holes that move from step to step where the flow stretches the
particles apart along one direction, which a maximum fills over time but a duration would not; so
the duration's front can lead the arrival's by about a smoothing length), sends the marks in
its margins to the ranks owning those columns (the nearest strips with columns either side: a
two-number header and the marks, the size of a margin), and each owner adds that step's dt to
its cells wet under anyone's particles. So the
duration does not depend on the rank count and sums the same dt in the same order (a restart
continues it bit for bit). A cell counts as wet over a step when it is wet at the step's end; a
cell wet the whole run reads t_end (to rounding). Cells never wet read NODATA (-9999) in the ESRI
ASCII grids and NaN in flood.h5 (the wet duration too: NaN where the depth never exceeded
arrival_depth, like the arrival time). flood.h5 is written by all ranks (each its columns, one
layer at a time); the grids and flood_mesh.h5 are shared out over the ranks, a file each in turn,
each written from flood.h5 a band of rows at a time (no rank holds more than its columns and a
band).

The raster is the DEM's own grid where the bed is a DEM (same cell and alignment, over the
domain; the DEM's CRS, from its .prj or from a GeoTIFF DEM's own tags, in a .prj beside every
grid, or inside every GeoTIFF with output.raster_format = "tif"), else cells of
output.flood_cell (default twice the particle spacing) from the domain's corner. flood.xdmf
indexes the raster as a mesh of quadrilaterals (flood_mesh.h5: corners, cells and each layer one
value per cell), which ParaView and meshio both open. The layers, the hazard classes and the
raster's grid: parsw/flood_grid.py."""
import os
from pathlib import Path

import h5py
import numpy as np

from parsw.flood_grid import LAYERS, MAXIMA, aidr_class, dem_grid, fd2320_class, fd2320_rating
from parsw.io.atomic import CollectiveOSError, atomic_path
from parsw.io.parallel_h5 import Deferred, _settle, _temporary, _write_alone, write_columns
from parsw.io.raster import write_esri_ascii_rows, write_geotiff_rows
from parsw.kernels.raster import raster_max
from parsw.parallel.domain import DecompositionError
from parsw.parallel.mpi import MPI

MESH_IMAGE_MAX = 32e6        # bytes: a larger flood_mesh.h5 is written through HDF5 directly


class FloodMap:
    """The flood map of one run, held in strips: each rank keeps the raster columns whose
    centres lie in its strip (its own columns, complete once folded) and a margin on either side
    as far as its particles' footprints reach (partial maxima, folded to their owners before any
    output and whenever the strips move). Nothing on a rank, and no message, is as large as the
    whole raster; one rank holds it all."""

    def __init__(self, case, comm=None, edges=None, axis=0):
        """comm, edges: the ranks and their strips (None: one rank, the whole raster); axis: the
        strips' (0: x, the raster held by columns; 1: y, by rows)."""
        d = case.domain
        self.dim = case.case.dim
        dem = dem_grid(case)
        # the DEM's CRS (WKT, or None): a .prj beside each grid, inside each GeoTIFF (the case's
        # coordinates are the DEM's, on its own cells or on cells of output.flood_cell)
        self.prj = dem[3] if dem is not None else None
        if dem is not None and not case.output.flood_cell:    # the DEM's own cells
            xll, yll, self.cell, _ = dem
            x_lo, y_lo = xll, yll
        else:
            self.cell = case.output.flood_cell or 2.0 * case.particles.spacing
            x_lo, y_lo = d.x[0], (d.y[0] if self.dim == 2 else None)
        # the first cell edge at or below the domain's low edge, on the grid through (x_lo, y_lo)
        self.x0 = x_lo + self.cell * np.floor((d.x[0] - x_lo) / self.cell + 1e-9)
        self.nx = max(1, int(np.ceil((d.x[1] - self.x0) / self.cell - 1e-9)))
        if self.dim == 2:
            self.y0 = y_lo + self.cell * np.floor((d.y[0] - y_lo) / self.cell + 1e-9)
            self.ny = max(1, int(np.ceil((d.y[1] - self.y0) / self.cell - 1e-9)))
        else:                      # a channel: one row of cells centred on y = 0
            self.y0 = -0.5 * self.cell
            self.ny = 1
        self.axis = axis
        # the lines along the strips' axis (columns, or rows) and the cells across them
        self.nl, self.nt = (self.nx, self.ny) if axis == 0 else (self.ny, self.nx)
        self.l0, self.t0 = (self.x0, self.y0) if axis == 0 else (self.y0, self.x0)
        self.arrival_depth = case.output.arrival_depth
        self.raster_format = case.output.raster_format
        self.comm = MPI.COMM_SELF if comm is None else comm
        self.rank, self.size = self.comm.Get_rank(), self.comm.Get_size()
        self.edges = None
        self._layers = self._wet_duration = self._wet = None     # made on first use
        self._need = (0, 0)             # the margins the particles reached at the last update
        self.wa = self.wb = self.ca = self.cb = 0
        self._place(np.array([-np.inf, np.inf] if edges is None else edges, dtype=float))

    # -- the strips ---------------------------------------------------------------------------
    def _owned(self, edges):
        """[(ca, cb)] per rank: the lines (columns, or rows) whose centres lie in each strip."""
        centres = self.l0 + (np.arange(self.nl) + 0.5) * self.cell
        cut = np.searchsorted(centres, edges[1:-1], side="left")
        bounds = np.concatenate([[0], cut, [self.nl]]).astype(int)
        return [(int(bounds[r]), int(bounds[r + 1])) for r in range(len(edges) - 1)]

    def _place(self, edges):
        """Take the strips `edges`: this rank's own lines and the strips beside it (the window
        is made or moved by _ensure, _cover and follow)."""
        self.edges = edges
        self.owned = self._owned(edges) if self.size > 1 else [(0, self.nl)]
        self.ca, self.cb = self.owned[self.rank]
        # the wet marks go to and come from the nearest strips with lines on either side; a
        # window reaches at most as far as their lines
        lines = [r for r, (a, b) in enumerate(self.owned) if b > a]
        left = [r for r in lines if r < self.rank]
        right = [r for r in lines if r > self.rank]
        self._nbrs = ([left[-1]] if left else []) + ([right[0]] if right else []) \
            if self.cb > self.ca else []
        self.reach_lo = self.owned[left[-1]][0] if left else 0
        self.reach_hi = self.owned[right[0]][1] if right else self.nl

    @property
    def layers(self):
        """(len(MAXIMA), window lines, cells across): the maxima over this rank's window."""
        self._ensure()
        return self._layers

    @property
    def wet_duration(self):
        """(window lines, cells across): the wet duration (complete on this rank's own lines)."""
        self._ensure()
        return self._wet_duration

    def _room(self, margin=0):
        """Lines added either side of what a window must hold: a little to grow into (the
        margins as the supports widen, the strip as it is rebalanced), so that a window is
        rarely made anew (for a moment it is then held twice)."""
        return 4 + margin // 2 + (self.cb - self.ca) // 16

    def _ensure(self):
        """Make the window where none is held yet: this rank's lines and room either side."""
        if self._layers is not None:
            return
        if self.size == 1:
            self._window(0, self.nl)
        elif self.cb == self.ca:
            self._window(self.ca, self.ca)
        else:
            room = self._room()
            self._window(max(self.ca - room, self.reach_lo), min(self.cb + room, self.reach_hi))

    def _window(self, wa, wb):
        """Hold lines wa .. wb - 1: the layers kept where they overlap, new cells empty. The
        window lives at the start of flat buffers of `_cap` lines (C-ordered views): a window
        that fits is moved inside them a layer at a time (one layer's copy at a moment), a
        larger one gets new buffers (the old ones held until copied: twice, for a moment)."""
        k, nt, n = len(MAXIMA), self.nt, wb - wa
        s, e = max(wa, self.wa), min(wb, self.wb)
        m = max(e - s, 0) if self._layers is not None else 0
        if self._layers is None or n > self._cap:
            cap = n + n // 2            # (untouched, the spare lines cost no memory)
            flat, wflat = np.empty(k * cap * nt), np.empty(cap * nt)
            layers = flat[:k * n * nt].reshape(k, n, nt)
            wet = wflat[:n * nt].reshape(n, nt)
            layers.fill(-np.inf)
            wet.fill(0.0)
            if m:
                layers[:, s - wa:e - wa] = self._layers[:, s - self.wa:e - self.wa]
                wet[s - wa:e - wa] = self._wet_duration[s - self.wa:e - self.wa]
            self._layers = self._wet_duration = self._wet = None
            self._flat, self._wflat, self._cap = flat, wflat, cap
            self._mflat = np.empty(cap * nt)
        else:
            n_old = self.wb - self.wa
            _relocate(self._flat, k, nt, n_old, n, s - self.wa, s - wa, m, -np.inf)
            _relocate(self._wflat, 1, nt, n_old, n, s - self.wa, s - wa, m, 0.0)
        self._layers = self._flat[:k * n * nt].reshape(k, n, nt)
        self._wet_duration = self._wflat[:n * nt].reshape(n, nt)
        self._wet = self._mflat[:n * nt].reshape(1, n, nt)
        self.wa, self.wb = wa, wb

    def _cover(self, c, reach):
        """Widen this rank's window (on this rank alone) to every line the footprints of its
        particles at c (along the strips' axis) with radii `reach` mark (kernels/raster.py: the
        cells within the radius and the cell holding each), with room to grow (_room); refuse
        lines beyond the neighbouring strips (their marks would be lost)."""
        if c.size == 0 or self.size == 1:
            self._ensure()
            return
        f = (c - self.l0) / self.cell
        r = reach / self.cell
        lo = max(int(np.floor(float((f - r).min()) - 0.5)), 0)
        hi = min(int(np.floor(float((f + r).max()) + 0.5)) + 1, self.nl)
        self._need = (max(self.ca - lo, 0), max(hi - self.cb, 0))     # margins reached now
        if self._layers is not None and lo >= self.wa and hi <= self.wb:
            return
        if self.cb == self.ca or lo < self.reach_lo or hi > self.reach_hi:
            at = lambda i: self.l0 + i * self.cell          # noqa: E731 - a line's low edge
            raise DecompositionError(
                f"flood map: particles of rank {self.rank} reach cells beyond the strips beside "
                f"its own ({at(self.reach_lo):.6g} .. {at(self.reach_hi):.6g} m): use fewer "
                "ranks or a coarser output.flood_cell")
        room = self._room(max(self.ca - lo, hi - self.cb, 0))
        wa, wb = (self.wa, self.wb) if self._layers is not None else (self.ca, self.cb)
        self._window(max(min(wa, lo - room), self.reach_lo), min(max(wb, hi + room), self.reach_hi))

    def follow(self, edges):
        """Collective: the strips moved (a rebalance): every rank sends the part of its window in
        the others' new lines to them (a maximum of maxima; the wet duration of lines it owned
        until now, complete) and takes its new lines, in the window it holds where they fit
        (lines no longer its own stay there as margin: taking a maximum again is harmless)."""
        edges = np.array(edges, dtype=float)
        if self.size == 1:
            return
        self._ensure()
        new = self._owned(edges)
        send = []
        for r, (a, b) in enumerate(new):
            s, e = max(self.wa, a), min(self.wb, b)
            # the parts of others' lines go as views (pickled); this rank's own stay here
            send.append((s, self._layers[:, s - self.wa:e - self.wa],
                         self._wet_duration[s - self.wa:e - self.wa])
                        if e > s and r != self.rank else None)
        got = self.comm.alltoall(send)
        del send
        lo_m, hi_m = self._need
        self._place(edges)
        if self.cb > self.ca:
            # the window the new strip needs: its lines and the margins its particles reached
            # at the last update, with room; moved where the new lines do not fit in the one
            # held, or that is much wider
            room = self._room(max(lo_m, hi_m))
            ta = max(self.ca - lo_m - room, self.reach_lo, 0)
            tb = min(self.cb + hi_m + room, self.reach_hi, self.nl)
            fits = self.wa <= self.ca and self.cb <= self.wb
            if not fits or self.wb - self.wa > 1.5 * (tb - ta):
                self._window(ta, tb)
        for item in got:
            if item is None:
                continue
            s, layers, wet = item
            sl = slice(s - self.wa, s - self.wa + layers.shape[1])
            np.maximum(self._layers[:, sl], layers, out=self._layers[:, sl])
            np.maximum(self._wet_duration[sl], wet, out=self._wet_duration[sl])

    def fold(self):
        """Collective: every rank's columns complete (the margins' maxima folded to their
        owners), the strips and windows kept."""
        if self.size > 1:
            self.follow(self.edges)

    # -- every step ---------------------------------------------------------------------------
    def update(self, p, bed=None, t=0.0, dt=0.0, comm=None):
        """Raise the maxima under p's particles at time t; add dt to the wet duration of the
        cells wet (under any rank's particles: collective with several ranks, a message to each
        rank whose columns this rank's window overlaps) at t."""
        eta = p.depth if bed is None else p.depth + bed
        speed = np.hypot(p.vx, p.vy)
        arrived = np.where(p.depth > self.arrival_depth, -t, -np.inf)
        # one row per MAXIMA layer, in its order
        values = np.stack([p.depth, eta, speed, p.depth * speed, arrived,
                           aidr_class(p.depth, speed), fd2320_rating(p.depth, speed)])
        spacing = np.sqrt(p.volume / p.depth) if self.dim == 2 else p.volume / p.depth
        # the footprint covers the particle's own lattice cell: half its diagonal in 2D (half a
        # spacing left the cells between diagonal neighbours unmarked: stripes of late
        # "arrival" over water wet from the start, where the raster is finer than the particles)
        reach = (np.sqrt(0.5) if self.dim == 2 else 0.5) * spacing
        self._cover(p.x if self.axis == 0 else p.y, np.maximum(reach, p.hsml))
        l0 = self.l0 + self.wa * self.cell
        nw = self.wb - self.wa
        a, b = (p.x, p.y) if self.axis == 0 else (p.y, p.x)     # along the lines, across
        if nw > 0:
            raster_max(a, b, values, reach, p.n, l0, self.t0, self.cell, nw, self.nt,
                       self.layers)
        if dt > 0.0:
            self._wet.fill(0.0)
            wet = (p.depth > self.arrival_depth).astype(float)[None, :]
            if nw > 0:
                raster_max(a, b, wet, p.hsml, p.n, l0, self.t0, self.cell, nw, self.nt,
                           self._wet)
            mask = self._wet[0] > 0.0
            own = slice(self.ca - self.wa, self.cb - self.wa)
            mine = mask[own].copy()
            if self.size > 1:
                self._combine_marks(mask, mine)
            self.wet_duration[own][mine] += dt

    def _combine_marks(self, mask, mine):
        """Or into `mine` (this rank's own lines) the wet marks the neighbouring strips' windows
        made there; send them the marks this window made in theirs (to each: the lines [a, b) as
        a header, then the marks)."""
        heads = [np.zeros(2, np.int64) for _ in self._nbrs]
        recvs = [self.comm.Irecv(h, source=s, tag=31) for s, h in zip(self._nbrs, heads)]
        sends, kept = [], []
        for s in self._nbrs:
            a, b = self.owned[s]
            a, b = max(a, self.wa), min(b, self.wb)
            head = np.array([a, max(a, b)], np.int64)
            kept.append(head)
            sends.append(self.comm.Isend(head, dest=s, tag=31))
            if b > a:
                out = np.ascontiguousarray(mask[a - self.wa:b - self.wa]).view(np.uint8)
                kept.append(out)
                sends.append(self.comm.Isend(out, dest=s, tag=32))
        if recvs:
            MPI.Request.Waitall(recvs)
        bufs, recvs = [], []
        for s, (a, b) in zip(self._nbrs, heads):
            if b > a:
                buf = np.empty((int(b - a), self.nt), np.uint8)
                bufs.append((int(a), buf))
                recvs.append(self.comm.Irecv(buf, source=s, tag=32))
        if recvs or sends:
            MPI.Request.Waitall(recvs + sends)
        for a, buf in bufs:
            mine[a - self.ca:a - self.ca + buf.shape[0]] |= buf.view(bool)

    # -- output -------------------------------------------------------------------------------
    def own_layers(self):
        """{layer: (lines, cells across) array} of this rank's own lines (columns (., ny), or
        rows (., nx) for strips along y) as kept (the maxima -inf where
        never wet, the arrival as -t; the wet duration as it is): call after fold()."""
        self._ensure()                  # (the window's place known before its slices)
        own = slice(self.ca - self.wa, self.cb - self.wa)
        return dict(zip(MAXIMA, self.layers[:, own].copy()),
                    wet_duration=self.wet_duration[own].copy())

    def own_maps(self):
        """{name: (lines, cells across) array} of this rank's own lines, NaN where never wet (never
        arrived; the wet duration NaN where never arrived): call after fold()."""
        return {name: self.own_map(name) for name in LAYERS}

    def own_map(self, name):
        """One layer of own_maps, made alone (a writer holds one layer at a time)."""
        self._ensure()                  # (the window's place known before its slices)
        own = slice(self.ca - self.wa, self.cb - self.wa)
        order = list(MAXIMA)
        if name == "hazard_rating_class":
            return fd2320_class(self.own_map("hazard_rating"))
        if name == "wet_duration":
            m = self.wet_duration[own].copy()
            m[~np.isfinite(self.layers[order.index("arrival_time"), own])] = np.nan
            return m
        v = self.layers[order.index(name), own]
        m = np.where(np.isfinite(v), v, np.nan)
        return -m if name == "arrival_time" else m

    def write(self, out):
        """Collective: flood.h5 written by every rank (its own columns, one layer at a time), then
        flood_<layer>.asc (with a .prj of the DEM's CRS) or flood_<layer>.tif
        (output.raster_format; the DEM's CRS inside) and flood_mesh.h5 shared out over the ranks,
        a file each in turn (rank k writes the files k, k + P, ...), each read back from flood.h5
        a band of rows at a time, and flood.xdmf. Returns the paths written (rank 0; [] on the
        others). A file that cannot be written raises CollectiveOSError on every rank."""
        out = Path(out)
        self.fold()
        names = list(LAYERS)
        h5 = out / "flood.h5"
        lines = self.cb - self.ca

        def block(name):                # (ny, nx) datasets: columns, or rows along y
            if self.axis == 0:
                return Deferred((self.nt, lines), np.float64,
                                lambda: np.ascontiguousarray(self.own_map(name).T))
            return Deferred((lines, self.nt), np.float64, lambda: self.own_map(name))
        write_columns(h5, self.comm, {k: block(k) for k in names}, self.ca, self.nl,
                      attrs=dict(x0=self.x0, y0=self.y0, cell=self.cell,
                                 arrival_depth=self.arrival_depth),
                      dataset_attrs={k: dict(unit=LAYERS[k][1], meaning=LAYERS[k][0])
                                     for k in names}, along=1 - self.axis)
        suffix = ".tif" if self.raster_format == "tif" else ".asc"
        grids = [out / f"flood_{name}{suffix}" for name in names]
        mesh, xdmf = out / "flood_mesh.h5", out / "flood.xdmf"
        jobs = [(name, p) for name, p in zip(names, grids)] + [(None, mesh)]
        err = None
        try:
            for k in range(self.rank, len(jobs), self.size):
                name, p = jobs[k]
                if name is None:
                    self.write_mesh(mesh, h5, names)
                else:
                    self._write_grid(p, h5, name)
            if self.rank == 0:
                self.write_xdmf(xdmf, mesh.name, names)
        except OSError as e:
            err = str(e) if e.strerror is None else (
                f"{e.filename}: {e.strerror}" if e.filename else e.strerror)
        errs = [e for e in self.comm.allgather(err) if e] if self.size > 1 else (
            [err] if err else [])
        if errs:
            raise CollectiveOSError(errs[0])
        return grids + [h5, mesh, xdmf] if self.rank == 0 else []

    def _write_grid(self, p, h5, name):
        """One layer of flood.h5 as an ESRI ASCII grid (and its .prj) or a GeoTIFF, read a band
        of rows at a time."""
        with h5py.File(h5, "r") as f:
            d = f[name]                     # (ny, nx): row 0 along the south edge

            def rows(i0, i1):               # rows i0 .. i1 - 1 counted from the top
                return d[self.ny - i1:self.ny - i0][::-1]
            if self.raster_format == "tif":
                write_geotiff_rows(p, self.nx, self.ny, rows, self.x0, self.y0, self.cell,
                                   self.prj)
                return
            write_esri_ascii_rows(p, self.nx, self.ny, rows, self.x0, self.y0, self.cell)
        if self.prj is not None:
            with atomic_path(p.with_suffix(".prj")) as tmp:
                Path(tmp).write_text(self.prj)

    def _int(self):
        """(numpy dtype, XDMF precision) of the node numbers: 4 bytes while they fit."""
        big = (self.nx + 1) * (self.ny + 1) >= 2 ** 31
        return (np.int64, 8) if big else (np.int32, 4)

    def write_mesh(self, path, h5, names):
        """One rank: flood_mesh.h5, the raster as an unstructured mesh for flood.xdmf (readers of
        XDMF such as meshio take unstructured topologies only): `xy` the (nx + 1)(ny + 1) cell
        corners (x0 + i cell, y0 + j cell) numbered j (nx + 1) + i, `quad` the ny nx cells
        numbered j nx + i (j from the south), each its four corners counter-clockwise, and
        `cells/<layer>` each layer of flood.h5 as one value per cell in that order. Built a band
        of rows at a time from flood.h5 (never the whole raster); whole or not at all."""
        nx, ny, cell = self.nx, self.ny, self.cell
        idt, isz = self._int()
        need = (nx + 1) * (ny + 1) * 16 + nx * ny * (4 * isz + 8 * len(names)) + 65536
        # a file above MESH_IMAGE_MAX goes to disk through HDF5 directly (a small one is built
        # in memory, a full disk then one OSError; the image would cost the writing rank twice
        # the file): its room is checked first
        if need > MESH_IMAGE_MAX and hasattr(os, "statvfs"):
            st = os.statvfs(path.parent)
            if st.f_bavail * st.f_frsize < need:
                raise OSError(f"{path.parent}: no space left on device for a file of "
                              f"{need / 1e6:.3g} MB ({path.name})")
        step = max(1, (1 << 20) // max(nx, 1))      # rows of cells per band
        xs = self.x0 + np.arange(nx + 1) * cell

        def fill(f):
            xy = f.create_dataset("xy", shape=((nx + 1) * (ny + 1), 2), dtype=np.float64)
            quad = f.create_dataset("quad", shape=(nx * ny, 4), dtype=idt)
            cells = {k: f.create_dataset(f"cells/{k}", shape=(nx * ny,), dtype=np.float64)
                     for k in names}
            with h5py.File(h5, "r") as src:
                for j0 in range(0, ny + 1, step):
                    j1 = min(j0 + step, ny + 1)           # corner rows j0 .. j1 - 1
                    ys = self.y0 + np.arange(j0, j1) * cell
                    X, Y = np.meshgrid(xs, ys)
                    xy[j0 * (nx + 1):j1 * (nx + 1)] = np.column_stack([X.ravel(), Y.ravel()])
                for j0 in range(0, ny, step):
                    j1 = min(j0 + step, ny)               # cell rows j0 .. j1 - 1
                    j = np.arange(j0, j1, dtype=np.int64)[:, None]
                    i = np.arange(nx, dtype=np.int64)[None, :]
                    c = (j * (nx + 1) + i).ravel()
                    quad[j0 * nx:j1 * nx] = np.column_stack(
                        [c, c + 1, c + nx + 2, c + nx + 1]).astype(idt)
                    for k in names:
                        cells[k][j0 * nx:j1 * nx] = src[k][j0:j1].ravel()

        tmp = _temporary(MPI.COMM_SELF, path)          # the project's whole-or-nothing write
        _settle(MPI.COMM_SELF, _write_alone(tmp, fill, need, MESH_IMAGE_MAX), tmp, path)

    def write_xdmf(self, path, mesh, names):
        """XDMF index of the flood map (ParaView and meshio open it): the raster's cells as a
        Quadrilateral mesh in the plane z = 0 (flood_mesh.h5's corners and cells: write_mesh),
        each layer a cell-centred scalar (a 1D channel's single row of cells is a strip
        centred on y = 0)."""
        _, isz = self._int()
        nc, nn = self.nx * self.ny, (self.nx + 1) * (self.ny + 1)
        lines = ['<?xml version="1.0" ?>', '<Xdmf Version="3.0">', '<Domain>',
                 '<Grid Name="flood" GridType="Uniform">',
                 f'<Topology TopologyType="Quadrilateral" NumberOfElements="{nc}">',
                 f'<DataItem Dimensions="{nc} 4" NumberType="Int" Precision="{isz}" '
                 f'Format="HDF">{mesh}:/quad</DataItem>', '</Topology>',
                 '<Geometry GeometryType="XY">',
                 f'<DataItem Dimensions="{nn} 2" NumberType="Float" Precision="8" '
                 f'Format="HDF">{mesh}:/xy</DataItem>', '</Geometry>']
        for name in names:
            lines += [f'<Attribute Name="{name}" AttributeType="Scalar" Center="Cell">',
                      f'<DataItem Dimensions="{nc}" NumberType="Float" Precision="8" '
                      f'Format="HDF">{mesh}:/cells/{name}</DataItem>', '</Attribute>']
        lines += ['</Grid>', '</Domain>', '</Xdmf>', '']
        with atomic_path(path) as tmp:
            Path(tmp).write_text("\n".join(lines))

    def state(self):
        """This rank's own lines of every layer, as kept ({layer: (lines, cells across)}): a
        checkpoint's output/flood_<layer> blocks, in rank order the whole raster, (nx, ny) (its
        transpose (ny, nx) for strips along y: a restart keeps the axis). Collective (folds
        first)."""
        self.fold()
        return self.own_layers()

    def restore(self, read):
        """Layers of a checkpoint: read(name, a, b) gives lines a .. b - 1 of its
        output/flood_<name> (None where the checkpoint lacks the layer: written before it
        existed, it starts empty, a wet duration from 0 at the restart). Each rank reads its own
        lines only."""
        self._ensure()                  # (the window's place known before its slices)
        own = slice(self.ca - self.wa, self.cb - self.wa)
        for k, name in enumerate(MAXIMA):
            a = read(name, self.ca, self.cb)
            if a is not None:
                self.layers[k, own] = a
        a = read("wet_duration", self.ca, self.cb)
        if a is not None:
            self.wet_duration[own] = a


def _relocate(flat, k, nt, n_old, n_new, a_old, a_new, m, fill):
    """In place: the flat buffer holding a (k, n_old, nt) array made to hold a (k, n_new, nt)
    one whose lines a_new .. a_new + m - 1 are the old lines a_old .. a_old + m - 1, the others
    `fill`. Layer by layer (ascending where the array shrinks, descending where it grows, so a
    layer written never covers one not yet read), through a copy of one layer's kept lines."""
    old = flat[:k * n_old * nt].reshape(k, n_old, nt)
    new = flat[:k * n_new * nt].reshape(k, n_new, nt)
    for j in (range(k) if n_new <= n_old else range(k - 1, -1, -1)):
        keep = old[j, a_old:a_old + m].copy()
        new[j, :a_new] = fill
        new[j, a_new:a_new + m] = keep
        new[j, a_new + m:] = fill
