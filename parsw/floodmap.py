"""The flood map: the maxima reached on a raster over the domain of the depth, the surface
elevation, the speed and the depth x speed (the hazard product, m^2/s), the arrival time (the
first time the depth there exceeded `output.arrival_depth`) and the wet duration (the simulated
time during which it exceeded it).

Every step each rank raises the cells under its own particles (kernels/raster.py); the ranks'
maxima are combined only when the map is written (a maximum of maxima; the arrival is kept as the
maximum of -t, so that it reduces the same way), so the maxima cost one pass over the particles
per step and no communication. The wet duration cannot be a maximum of the ranks' own durations
(a cell wet under one rank's particles in one step and another's in the next would count once):
every step each rank marks the cells its particles make wet (a cell whose centre lies within
one smoothing length of a particle deeper than arrival_depth; the maxima's footprint, half the
diagonal of a particle's lattice cell, leaves holes that move from step to step where the flow stretches the
particles apart along one direction, which a maximum fills over time but a duration would not;
so the duration's front can lead the arrival's by about a smoothing length), the marks are combined over the ranks (one Allreduce MAX of nx x ny
bytes per step, none on one rank), and every rank adds that step's dt to the cells wet anywhere.
So the duration is the same array on every rank, whatever the rank count, and sums the same dt
in the same order (a restart continues it bit for bit). A cell counts as wet over a step when it
is wet at the step's end; a cell wet the whole run reads t_end (to rounding). Cells never wet
read NODATA (-9999) in the ESRI ASCII grids and NaN in flood.h5 (the wet duration too: NaN where
the depth never exceeded arrival_depth, like the arrival time).

The raster is the DEM's own grid where the bed is a DEM (same cell and alignment, over the
domain, the DEM's .prj beside every grid, or its CRS inside every GeoTIFF with
output.raster_format = "tif"), else cells of output.flood_cell (default twice the
particle spacing) from the domain's corner."""
from pathlib import Path

import numpy as np

from parsw.io.atomic import atomic_path
from parsw.io.raster import write_esri_ascii, write_geotiff
from parsw.kernels.raster import raster_max

# layer -> (meaning, unit): the maxima, reduced over ranks with MAX; arrival_time is kept as the
# maximum of -t
MAXIMA = {
    "max_depth": ("largest depth reached", "m"),
    "max_eta": ("highest surface elevation reached", "m"),
    "max_speed": ("largest depth-averaged speed |v| reached", "m/s"),
    "max_depth_speed": ("largest depth x speed reached (hazard)", "m^2/s"),
    "arrival_time": ("first time the depth exceeded output.arrival_depth", "s"),
}
# every layer written (flood_<layer>.asc, flood.h5) and checkpointed (output/flood_<layer>)
LAYERS = dict(MAXIMA, wet_duration=(
    "simulated time during which the depth exceeded output.arrival_depth (a step counts when "
    "the cell is wet at its end)", "s"))


def _dem_grid(case):
    """(x_llcorner, y_llcorner, cell, .prj text or None) of the case's DEM, or None without one."""
    if not case.bed.dem:
        return None
    from parsw.bathymetry import read_dem
    from parsw.checks import beside_case
    path = beside_case(case.path, case.bed.dem)
    r = read_dem(path)
    prj = path.with_suffix(".prj")
    return (r.x0 - 0.5 * r.cell, r.y0 - 0.5 * r.cy, r.cell,
            prj.read_text() if prj.is_file() else None)


class FloodMap:
    def __init__(self, case):
        d = case.domain
        self.dim = case.case.dim
        self.prj = None            # the DEM's projection (.prj text), written beside each grid
        dem = _dem_grid(case) if not case.output.flood_cell else None
        if dem is not None:        # the DEM's own cells over the domain, and its CRS
            xll, yll, self.cell, self.prj = dem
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
        self.arrival_depth = case.output.arrival_depth
        self.raster_format = case.output.raster_format
        self.layers = np.full((len(MAXIMA), self.nx, self.ny), -np.inf)
        self.wet_duration = np.zeros((self.nx, self.ny))   # the same on every rank
        self._wet = np.empty((1, self.nx, self.ny))         # this step's wet cells (scratch)

    def update(self, p, bed=None, t=0.0, dt=0.0, comm=None):
        """Raise the maxima under p's particles at time t; add dt to the wet duration of the
        cells wet (on any rank of comm: collective when comm has several ranks) at t."""
        eta = p.depth if bed is None else p.depth + bed
        speed = np.hypot(p.vx, p.vy)
        arrived = np.where(p.depth > self.arrival_depth, -t, -np.inf)
        values = np.stack([p.depth, eta, speed, p.depth * speed, arrived])
        spacing = np.sqrt(p.volume / p.depth) if self.dim == 2 else p.volume / p.depth
        # the footprint covers the particle's own lattice cell: half its diagonal in 2D (half a
        # spacing left the cells between diagonal neighbours unmarked: stripes of late
        # "arrival" over water wet from the start, where the raster is finer than the particles)
        reach = (np.sqrt(0.5) if self.dim == 2 else 0.5) * spacing
        raster_max(p.x, p.y, values, reach, p.n, self.x0, self.y0, self.cell,
                   self.nx, self.ny, self.layers)
        if dt > 0.0:
            self._wet.fill(0.0)
            wet = (p.depth > self.arrival_depth).astype(float)[None, :]
            raster_max(p.x, p.y, wet, p.hsml, p.n, self.x0, self.y0, self.cell,
                       self.nx, self.ny, self._wet)
            mask = self._wet[0] > 0.0
            if comm is not None and comm.Get_size() > 1:
                from parsw.parallel.mpi import MPI
                mine = mask.view(np.uint8)
                mask = np.empty_like(mine)
                comm.Allreduce(mine, mask, op=MPI.MAX)
                mask = mask.view(bool)
            self.wet_duration[mask] += dt

    def reduced_layers(self, comm):
        """Collective: {layer: (nx, ny) array} over all ranks, as kept (the maxima -inf where
        never wet, the arrival as -t; the wet duration as it is, the same on every rank): what a
        checkpoint stores, so that any rank count restarts."""
        from parsw.parallel.mpi import MPI
        g = np.empty_like(self.layers)
        comm.Allreduce(self.layers, g, op=MPI.MAX)
        return dict(zip(MAXIMA, g), wet_duration=self.wet_duration.copy())

    def reduced(self, comm):
        """Collective: the maps over all ranks, {name: (nx, ny) array}, NaN where never wet
        (never arrived; the wet duration NaN where never arrived)."""
        g = self.reduced_layers(comm)
        maps = {k: np.where(np.isfinite(v), v, np.nan) for k, v in g.items()}
        maps["arrival_time"] = -maps["arrival_time"]
        maps["wet_duration"][np.isnan(maps["arrival_time"])] = np.nan
        return maps

    def write(self, out, maps):
        """flood_<layer>.asc (with the DEM's .prj) or flood_<layer>.tif (output.raster_format;
        the DEM's CRS inside) for every layer, flood.h5 and flood.xdmf (rank 0)."""
        import h5py
        out = Path(out)
        paths = []
        for name, a in maps.items():
            if self.raster_format == "tif":
                p = out / f"flood_{name}.tif"
                write_geotiff(p, a, self.x0, self.y0, self.cell, self.prj)
                paths.append(p)
                continue
            p = out / f"flood_{name}.asc"
            write_esri_ascii(p, a, self.x0, self.y0, self.cell)
            paths.append(p)
            if self.prj is not None:
                with atomic_path(p.with_suffix(".prj")) as tmp:
                    Path(tmp).write_text(self.prj)
        h5 = out / "flood.h5"
        with atomic_path(h5) as tmp:
            with h5py.File(tmp, "w") as f:
                for name, a in maps.items():
                    d = f.create_dataset(name, data=a.T)      # rows along y, columns along x
                    d.attrs["unit"] = LAYERS[name][1]
                    d.attrs["meaning"] = LAYERS[name][0]
                f.attrs["x0"] = self.x0
                f.attrs["y0"] = self.y0
                f.attrs["cell"] = self.cell
                f.attrs["arrival_depth"] = self.arrival_depth
        paths.append(h5)
        xdmf = out / "flood.xdmf"
        self.write_xdmf(xdmf, h5.name, maps)
        paths.append(xdmf)
        return paths

    def write_xdmf(self, path, h5name, names):
        """XDMF index of flood.h5 (ParaView opens it): a 3DCoRectMesh one node thick at z = 0
        whose nodes are the raster's cell centres, ny x nx of them from (x0 + cell/2,
        y0 + cell/2), spacing cell, each layer a node-centred scalar there. (XDMF lists
        dimensions, origin and spacing slowest first: (z, y, x), as the (ny, nx) datasets.)
        Node-centred because VTK's XDMF reader drops cell data on a mesh one node thick, and a
        2DCoRectMesh it lays in the y-z plane; ParaView draws the layers between the cell
        centres (the outer half cells are not drawn; a 1D channel's single row is a line)."""
        h = 0.5 * self.cell
        lines = ['<?xml version="1.0" ?>', '<Xdmf Version="3.0">', '<Domain>',
                 '<Grid Name="flood" GridType="Uniform">',
                 f'<Topology TopologyType="3DCoRectMesh" Dimensions="1 {self.ny} {self.nx}"/>',
                 '<Geometry GeometryType="ORIGIN_DXDYDZ">',
                 f'<DataItem Dimensions="3" NumberType="Float" Precision="8" Format="XML">'
                 f'0.0 {self.y0 + h!r} {self.x0 + h!r}</DataItem>',
                 f'<DataItem Dimensions="3" NumberType="Float" Precision="8" Format="XML">'
                 f'1.0 {self.cell!r} {self.cell!r}</DataItem>',
                 '</Geometry>']
        for name in names:
            lines += [f'<Attribute Name="{name}" AttributeType="Scalar" Center="Node">',
                      f'<DataItem Dimensions="1 {self.ny} {self.nx}" NumberType="Float" '
                      f'Precision="8" Format="HDF">{h5name}:/{name}</DataItem>', '</Attribute>']
        lines += ['</Grid>', '</Domain>', '</Xdmf>', '']
        with atomic_path(path) as tmp:
            Path(tmp).write_text("\n".join(lines))

    def state(self):
        """The per-rank layers as flat arrays (a checkpoint's output/flood_<layer>)."""
        return dict(zip(MAXIMA, self.layers.copy()), wet_duration=self.wet_duration.copy())

    def restore(self, st, maxima=True):
        """Layers of a checkpoint; those it lacks (written before they existed) start empty
        (a wet duration from 0 at the restart). maxima=False: only the wet duration (the ranks
        other than 0, whose maxima start empty: a max of maxima)."""
        if maxima:
            for k, name in enumerate(MAXIMA):
                if name in st:
                    self.layers[k] = np.array(st[name], dtype=float)
        if "wet_duration" in st:
            self.wet_duration[...] = np.array(st["wet_duration"], dtype=float)
