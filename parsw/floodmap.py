"""The flood map: maximum depth and maximum surface elevation reached on a raster over the domain.

Every step each rank raises the cells under its own particles (kernels/raster.py); the ranks'
maxima are combined only when the map is written (a maximum of maxima), so the map costs one pass
over the particles per step and no communication. Cells never wet read NODATA (-9999) in the ESRI
ASCII grids and NaN in flood.h5."""
from pathlib import Path

import numpy as np

from parsw.io.atomic import atomic_path
from parsw.io.raster import write_esri_ascii
from parsw.kernels.raster import raster_max


class FloodMap:
    def __init__(self, case):
        d = case.domain
        self.dim = case.case.dim
        self.cell = case.output.flood_cell or 2.0 * case.particles.spacing
        self.x0 = d.x[0]
        self.nx = max(1, int(np.ceil((d.x[1] - d.x[0]) / self.cell - 1e-9)))
        if self.dim == 2:
            self.y0 = d.y[0]
            self.ny = max(1, int(np.ceil((d.y[1] - d.y[0]) / self.cell - 1e-9)))
        else:                      # a channel: one row of cells centred on y = 0
            self.y0 = -0.5 * self.cell
            self.ny = 1
        self.max_depth = np.full((self.nx, self.ny), -np.inf)
        self.max_eta = np.full((self.nx, self.ny), -np.inf)

    def update(self, p, bed=None):
        eta = p.depth if bed is None else p.depth + bed
        spacing = np.sqrt(p.volume / p.depth) if self.dim == 2 else p.volume / p.depth
        raster_max(p.x, p.y, p.depth, eta, 0.5 * spacing, p.n, self.x0, self.y0, self.cell,
                   self.nx, self.ny, self.max_depth, self.max_eta)

    def reduced(self, comm):
        """Collective: the maps over all ranks (NaN where never wet)."""
        from parsw.parallel.mpi import MPI
        out = []
        for a in (self.max_depth, self.max_eta):
            g = np.empty_like(a)
            comm.Allreduce(a, g, op=MPI.MAX)
            out.append(np.where(np.isfinite(g), g, np.nan))
        return out

    def write(self, out, maps):
        """flood_max_depth.asc, flood_max_eta.asc and flood.h5 (rank 0)."""
        import h5py
        out = Path(out)
        paths = []
        for name, a in zip(("max_depth", "max_eta"), maps):
            p = out / f"flood_{name}.asc"
            write_esri_ascii(p, a, self.x0, self.y0, self.cell)
            paths.append(p)
        h5 = out / "flood.h5"
        with atomic_path(h5) as tmp:
            with h5py.File(tmp, "w") as f:
                for name, a in zip(("max_depth", "max_eta"), maps):
                    d = f.create_dataset(name, data=a.T)      # rows along y, columns along x
                    d.attrs["unit"] = "m"
                f.attrs["x0"] = self.x0
                f.attrs["y0"] = self.y0
                f.attrs["cell"] = self.cell
        paths.append(h5)
        return paths

    def state(self):
        return dict(max_depth=self.max_depth, max_eta=self.max_eta)

    def restore(self, st):
        self.max_depth = np.array(st["max_depth"], dtype=float)
        self.max_eta = np.array(st["max_eta"], dtype=float)
