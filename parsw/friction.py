"""Manning n over the domain: the scalar [friction] manning everywhere, a raster map of n
([friction] manning_map) where the map has data, and polygon zones ([friction.zones]) on top,
the last zone listed winning where zones overlap:

    n(x, y) = n_k            (x, y) inside zone k, k the last such zone of the case
            = map(x, y)      else, (x, y) inside the map's cells and the cell not NODATA
            = manning        elsewhere

The map is sampled at the particles' positions at every step (particles move; nothing is
cached): "nearest" (the default: n is a property of a cell) takes the value of the cell holding
the point, "bilinear" interpolates between the cell centres (kernels/raster.py; within half a
cell of the map's edge the edge cells' values hold). NODATA cells count as the scalar, also as
bilinear neighbours. In 1D the map's first row (its southmost cells) is the channel, as for a DEM.

Without a map and zones n is one number, `FrictionMap.uniform`, and the physics runs the scalar
kernel exactly as before (kernels/friction.apply_manning: costs nothing more); otherwise it runs
kernels/friction.apply_manning_field with n_at(x, y) of the owned particles."""
from pathlib import Path

import numpy as np

from parsw.obstacles import inside_polygon

SAMPLINGS = ("nearest", "bilinear")


class FrictionMapError(ValueError):
    """A Manning map cannot be used; the message names the file and what was expected."""


def map_path(case):
    """The Manning map file of a case (relative to the case file's folder, as [bed] dem), or
    None."""
    name = case.friction.manning_map
    if not name:
        return None
    from parsw.checks import beside_case
    return beside_case(case.path, name)


def read_manning_map(path):
    """(z, x0, y0, cell) of a raster of Manning n (io/raster.read_raster: z[ix, iy], NaN where
    the file says NODATA). Raises FrictionMapError naming the file where it is missing or
    unreadable, or has non-finite (other than NODATA) or negative cells."""
    from parsw.io.raster import RasterError, read_raster
    path = Path(path)
    try:
        z, x0, y0, cell = read_raster(path, "Manning map")
    except RasterError as e:
        raise FrictionMapError(str(e)) from None
    if np.any(np.isinf(z)):
        raise FrictionMapError(f"{path}: the Manning map has non-finite cells; expected values "
                               "n >= 0, or NODATA where [friction] manning applies")
    data = z[np.isfinite(z)]
    if data.size and data.min() < 0.0:
        raise FrictionMapError(f"{path}: the Manning map has negative cells (smallest "
                               f"{data.min():g}); expected n >= 0")
    return z, x0, y0, cell


class FrictionMap:
    """Manning n at any points of a case's domain (module docstring): the scalar `manning`,
    a map grid = (z, x0, y0, cell) or None (z[ix, iy] cell-centred, NaN for NODATA, (x0, y0) the
    centre of cell [0, 0]) sampled by `sampling`, and zones [(n, vertices (k, 2)), ...] in the
    case's order."""

    def __init__(self, manning, dim, grid=None, sampling="nearest", zones=()):
        if sampling not in SAMPLINGS:
            raise ValueError(f"sampling {sampling!r}: expected one of {', '.join(SAMPLINGS)}")
        self.manning = float(manning)
        self.dim = dim
        self.sampling = sampling
        self.zones = [(float(n), np.asarray(v, dtype=float)) for n, v in zones]
        self.grid = None
        if grid is not None:
            z, x0, y0, cell = grid
            z = np.asarray(z, dtype=float)
            # NODATA is the scalar: for the holding cell and for a bilinear neighbour alike
            self.z = np.ascontiguousarray(np.where(np.isnan(z), self.manning, z))
            self.x0, self.y0, self.cell = float(x0), float(y0), float(cell)
            self.grid = (self.z, self.x0, self.y0, self.cell)

    @property
    def uniform(self):
        """The one n of the whole domain (the scalar) when there is neither a map nor a zone;
        None when n varies (a map or zones: n_at says where)."""
        return self.manning if self.grid is None and not self.zones else None

    def extent(self):
        """(x_lo, x_hi, y_lo, y_hi): the outer edges of the map's cells."""
        nx, ny = self.z.shape
        h = 0.5 * self.cell
        return (self.x0 - h, self.x0 + (nx - 1) * self.cell + h,
                self.y0 - h, self.y0 + (ny - 1) * self.cell + h)

    def n_at(self, x, y):
        """Manning n at the points (x, y) (arrays; y is not read in 1D), a new float64 array."""
        x = np.ascontiguousarray(x, dtype=float)
        out = np.full(x.shape, self.manning)
        if self.grid is not None:
            from parsw.kernels.raster import bilinear, nearest
            sample = nearest if self.sampling == "nearest" else bilinear
            yy = (np.ascontiguousarray(y, dtype=float) if self.dim == 2
                  else np.full(x.shape, self.y0))
            lo_x, hi_x, lo_y, hi_y = self.extent()
            on = (x >= lo_x) & (x <= hi_x)
            if self.dim == 2:
                on &= (yy >= lo_y) & (yy <= hi_y)
            if on.all():
                sample(self.z, self.x0, self.y0, self.cell, self.cell, x, yy, out)
            elif on.any():
                idx = np.flatnonzero(on)
                vals = np.empty(idx.size)
                sample(self.z, self.x0, self.y0, self.cell, self.cell, x[idx], yy[idx], vals)
                out[idx] = vals
        if self.zones:
            y = np.ascontiguousarray(y, dtype=float)
            for n, v in self.zones:           # in order: the last zone listed wins
                out[inside_polygon(v, x, y)] = n
        return out


def friction_of(case):
    """The FrictionMap of a case: [friction] manning, manning_map (read here, relative to the
    case file) with manning_map_sampling, and the case's friction_zones."""
    fr = case.friction
    path = map_path(case)
    grid = read_manning_map(path) if path is not None else None
    zones = [(n, pts) for n, pts in getattr(case, "friction_zones", {}).values()]
    return FrictionMap(fr.manning, case.case.dim, grid, fr.manning_map_sampling or "nearest",
                       zones)
