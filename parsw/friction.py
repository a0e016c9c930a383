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

from parsw.checks import beside_case
from parsw.io.raster import (RasterError, column_span, raster_header, read_raster_window,
                             scan)
from parsw.kernels.raster import bilinear, nearest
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
    return beside_case(case.path, name)


def check_manning_map(path):
    """The map's header (nx, ny, x0, y0, cell) after one pass through the file a band of rows at
    a time (io/raster.scan; never whole). Raises FrictionMapError naming the file where it is
    missing or unreadable, or has non-finite (other than NODATA) or negative cells."""
    path = Path(path)
    try:
        head = raster_header(path, "Manning map")
        found = scan(path, "Manning map")
    except RasterError as e:
        raise FrictionMapError(str(e)) from None
    if found["infinite"]:
        raise FrictionMapError(f"{path}: the Manning map has non-finite cells; expected values "
                               "n >= 0, or NODATA where [friction] manning applies")
    if found["min"] < 0.0:
        raise FrictionMapError(f"{path}: the Manning map has negative cells (smallest "
                               f"{found['min']:g}); expected n >= 0")
    return head


class MapColumns:
    """A Manning map file read in windows, never whole: the columns under a rank's strip (its
    rows for strips along y; hold, anew when the strips move), and for points beyond them a
    window read for them. A window reaches PAD cells past the points it serves (or the map's
    edge), so that nearest and bilinear sampling there equal the whole map's."""

    PAD = 2

    def __init__(self, path, fill):
        """fill: the n of NODATA cells (the scalar [friction] manning)."""
        self.path = Path(path)
        self.fill = float(fill)
        self.nx, self.ny, self.x0, self.y0, self.cell = raster_header(self.path, "Manning map")
        self.window = None          # ((ix0, ix1, iy0, iy1), z[ix0:ix1, iy0:iy1], NODATA as fill)
        self.cells_read = 0

    def _span(self, lo, hi, axis):
        """The cells (ix0, ix1, iy0, iy1) covering [lo, hi] along `axis`, all of the other."""
        if axis == 0:
            return (*column_span(self.x0, self.cell, self.nx, lo, hi, self.PAD), 0, self.ny)
        return (0, self.nx, *column_span(self.y0, self.cell, self.ny, lo, hi, self.PAD))

    def _read(self, box):
        z = read_raster_window(self.path, *box)
        # NODATA is the scalar: for the holding cell and for a bilinear neighbour alike
        z = np.ascontiguousarray(np.where(np.isnan(z), self.fill, z))
        self.cells_read += z.size
        self.window = (tuple(box), z)

    def hold(self, lo, hi, axis=0):
        """Hold the columns over x in [lo, hi] (all rows; axis 1: the rows over y in [lo, hi])."""
        box = self._span(lo, hi, axis)
        if self.window is None or self.window[0] != box:
            self._read(box)

    def grid_for(self, x, y):
        """(z, x0, y0) of a window serving the points (x, y) (read when the window held does
        not: the union of the two, so that a few points beyond the strip cost one read)."""
        cx = self._span(float(np.min(x)), float(np.max(x)), 0)
        cy = self._span(float(np.min(y)), float(np.max(y)), 1)
        need = (cx[0], cx[1], cy[2], cy[3])
        if self.window is None:
            self._read(need)
        else:
            have = self.window[0]
            if not (have[0] <= need[0] and need[1] <= have[1] and have[2] <= need[2]
                    and need[3] <= have[3]):
                self._read((min(have[0], need[0]), max(have[1], need[1]),
                            min(have[2], need[2]), max(have[3], need[3])))
        (ix0, _, iy0, _), z = self.window
        return z, self.x0 + ix0 * self.cell, self.y0 + iy0 * self.cell


class MapGrid:
    """A whole Manning map in memory, (z, x0, y0, cell) with NaN for NODATA (tests, scripts),
    behind the interface of MapColumns."""

    def __init__(self, grid, fill):
        z, x0, y0, cell = grid
        z = np.asarray(z, dtype=float)
        # NODATA is the scalar: for the holding cell and for a bilinear neighbour alike
        self.z = np.ascontiguousarray(np.where(np.isnan(z), float(fill), z))
        self.nx, self.ny = self.z.shape
        self.x0, self.y0, self.cell = float(x0), float(y0), float(cell)

    def hold(self, lo, hi, axis=0):
        """(all of it is held)"""

    def grid_for(self, x, y):
        return self.z, self.x0, self.y0


class FrictionMap:
    """Manning n at any points of a case's domain (module docstring): the scalar `manning`,
    a map grid = (z, x0, y0, cell) or None (z[ix, iy] cell-centred, NaN for NODATA, (x0, y0) the
    centre of cell [0, 0]) sampled by `sampling`, and zones [(n, vertices (k, 2)), ...] in the
    case's order."""

    def __init__(self, manning, dim, grid=None, sampling="nearest", zones=(), source=None):
        """grid: the whole map in memory, (z, x0, y0, cell); source: a MapColumns instead (a
        file read in column windows: friction_of)."""
        if sampling not in SAMPLINGS:
            raise ValueError(f"sampling {sampling!r}: expected one of {', '.join(SAMPLINGS)}")
        self.manning = float(manning)
        self.dim = dim
        self.sampling = sampling
        self.zones = [(float(n), np.asarray(v, dtype=float)) for n, v in zones]
        self.source = MapGrid(grid, self.manning) if grid is not None else source

    @property
    def uniform(self):
        """The one n of the whole domain (the scalar) when there is neither a map nor a zone;
        None when n varies (a map or zones: n_at says where)."""
        return self.manning if self.source is None and not self.zones else None

    def extent(self):
        """(x_lo, x_hi, y_lo, y_hi): the outer edges of the map's cells."""
        m = self.source
        h = 0.5 * m.cell
        return (m.x0 - h, m.x0 + (m.nx - 1) * m.cell + h,
                m.y0 - h, m.y0 + (m.ny - 1) * m.cell + h)

    def n_at(self, x, y):
        """Manning n at the points (x, y) (arrays; y is not read in 1D), a new float64 array."""
        x = np.ascontiguousarray(x, dtype=float)
        out = np.full(x.shape, self.manning)
        m = self.source
        if m is not None:
            sample = nearest if self.sampling == "nearest" else bilinear
            yy = (np.ascontiguousarray(y, dtype=float) if self.dim == 2
                  else np.full(x.shape, m.y0))
            lo_x, hi_x, lo_y, hi_y = self.extent()
            on = (x >= lo_x) & (x <= hi_x)
            if self.dim == 2:
                on &= (yy >= lo_y) & (yy <= hi_y)
            if on.any():
                idx = None if on.all() else np.flatnonzero(on)
                px, py = (x, yy) if idx is None else (x[idx], yy[idx])
                z, x0, y0 = m.grid_for(px, py)
                vals = out if idx is None else np.empty(idx.size)
                sample(z, x0, y0, m.cell, m.cell, px, py, vals)
                if idx is not None:
                    out[idx] = vals
        if self.zones:
            y = np.ascontiguousarray(y, dtype=float)
            for n, v in self.zones:           # in order: the last zone listed wins
                out[inside_polygon(v, x, y)] = n
        return out


def friction_of(case):
    """The FrictionMap of a case: [friction] manning, manning_map (relative to the case file,
    read in column windows: MapColumns; Simulation holds its strip's) with
    manning_map_sampling, and the case's friction_zones."""
    fr = case.friction
    path = map_path(case)
    source = MapColumns(path, fr.manning) if path is not None else None
    zones = [(n, pts) for n, pts in getattr(case, "friction_zones", {}).values()]
    return FrictionMap(fr.manning, case.case.dim, None, fr.manning_map_sampling or "nearest",
                       zones, source=source)
