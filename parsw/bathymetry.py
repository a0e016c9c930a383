"""The bed b(x, y), its gradient and its Hessian at any points: analytic shapes declared in the
case ([bed] shapes = [...], summed) and/or a DEM raster ([bed] dem = "file.asc").

Shapes (r is the distance to `center`; in 1D center is x and r = |x - center|):
  plane       b = z0 + slope . (x, y)                      slope: s or [sx, sy]
  ramp        b = slope * max(0, x - x0)                   a beach rising along +x from x0
  cone        b = height * clip((toe - r) / (toe - crest), 0, 1)     truncated cone (conical island)
  paraboloid  b = depth * r^2 / radius^2                   (Thacker's basin)
  bump        b = height * (1 + cos(pi r / radius)) / 2 for r < radius, else 0
  cap         b = height * (1 - r^2 / radius^2) for r < radius, else 0 (a parabolic hump:
              SWASHES' bump, 0.2 - 0.05 (x - 10)^2, is height 0.2, radius 2, center 10)
DEM: an ESRI ASCII grid (cell-centred values; xllcorner/yllcorner or xllcenter/yllcenter), or a
GeoTIFF when rasterio is installed. b is bicubic-free and simple: bilinear in the values, and the
gradient is bilinear in the central-difference gradients of the grid, so the bed-slope force is
continuous; the Hessian is the bilinear difference of those (piecewise constant).

NODATA cells of a DEM (dem_nodata) are filled in every tile as it is read: along its row, linear
between the nearest data cells either side (the nearest one's value past the row's last data
cell); a row without any data cell, linear along its column between the nearest rows that have
data (the nearest one's past the last). With [bed] nodata = "wall" (the default) the NODATA cells
are moreover outside the model: the outlines of their cells (footprints.cell_outlines, from
their runs along the rows) are obstacles (nodata_walls), so that no particle is ever in them and
the fill is only seen by the bilinear stencils next to them.
Raised buildings ([buildings] mode = "raised", Lift): the cells whose centres lie inside a
footprint are raised by its height in every tile as it is read, so that the bed, its slopes and
the well-balancing all see the buildings.

Bed.at(x, y) returns (b, bx, by, bxx, bxy, byy) as arrays. A flat bed (no shapes, no DEM) is
`Bed.flat` and costs nothing: the physics skips every bed term."""
import hashlib
from pathlib import Path

import numpy as np

from parsw.checks import beside_case
from parsw.footprints import cell_outlines
from parsw.io.raster import (BAND, RasterError, column_span, raster_header, read_raster,
                             read_raster_window, scan)
from parsw.kernels.raster import bilinear, bilinear_bed
from parsw.obstacles import inside_polygon

SHAPES = {
    "plane": {"z0": 0.0, "slope": None},
    "ramp": {"x0": None, "slope": None},
    "cone": {"center": None, "toe_radius": None, "crest_radius": None, "height": None},
    "paraboloid": {"center": None, "radius": None, "depth": None},
    "bump": {"center": None, "radius": None, "height": None},
    "cap": {"center": None, "radius": None, "height": None},
}


class BedError(ValueError):
    pass


def _num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)


def _vec(v, dim, what):
    if dim == 1 and _num(v):
        return np.array([float(v), 0.0])
    if isinstance(v, list) and len(v) == dim and all(_num(t) for t in v):
        return np.array([float(t) for t in v] + [0.0] * (2 - dim))
    raise BedError(f"{what}: expected {'a number' if dim == 1 else 'a list [x, y]'}")


def check_shape(k, s, dim):
    """A validated shape dict (floats, 2-vectors) from the case's k-th shape table."""
    where = f"[bed] shapes[{k}]"
    if not isinstance(s, dict) or "type" not in s:
        raise BedError(f"{where}: expected a table with a type ({', '.join(SHAPES)})")
    t = s["type"]
    if t not in SHAPES:
        raise BedError(f"{where}.type = {t!r}: expected one of {', '.join(SHAPES)}")
    keys = SHAPES[t]
    for key in s:
        if key != "type" and key not in keys:
            raise BedError(f"{where}.{key}: unknown key for a {t}; expected {', '.join(keys)}")
    out = {"type": t}
    for key, default in keys.items():
        if key not in s:
            if default is None:
                raise BedError(f"{where}.{key}: missing (a {t} needs {', '.join(keys)})")
            out[key] = default
            continue
        v = s[key]
        if key == "center" or (key == "slope" and t == "plane"):
            out[key] = _vec(v, dim, f"{where}.{key} = {v!r}")
        elif not _num(v):
            raise BedError(f"{where}.{key} = {v!r}: expected a number")
        else:
            out[key] = float(v)
    if t in ("cone", "paraboloid", "bump", "cap") and not out["radius" if t != "cone" else "toe_radius"] > 0:
        raise BedError(f"{where}: expected a positive radius")
    if t == "cone" and not 0 <= out["crest_radius"] < out["toe_radius"]:
        raise BedError(f"{where}: expected 0 <= crest_radius < toe_radius")
    return out


def _radial(x, y, c, dim):
    dx = x - c[0]
    dy = (y - c[1]) if dim == 2 else np.zeros_like(x)
    r = np.sqrt(dx * dx + dy * dy)
    return dx, dy, r


def _add_radial(out, dx, dy, r, f, fr, frr):
    """Add b = f(r) with f' = fr, f'' = frr (arrays) to out = [b, bx, by, bxx, bxy, byy]."""
    safe = np.where(r > 0, r, 1.0)
    ex, ey = np.where(r > 0, dx / safe, 0.0), np.where(r > 0, dy / safe, 0.0)
    out[0] += f
    out[1] += fr * ex
    out[2] += fr * ey
    # H = f'' e e^T + (f'/r)(I - e e^T); at r = 0 the limit is f'' I (smooth shapes)
    tang = np.where(r > 0, fr / safe, frr)
    out[3] += frr * ex * ex + tang * (1 - ex * ex)
    out[4] += (frr - tang) * ex * ey
    out[5] += frr * ey * ey + tang * (1 - ey * ey)


def _add_shape(out, dim, dx, dy, r, f, fr, frr):
    """Add a radial shape b = f(r) (f' = fr, f'' = frr): along the channel in 1D (r = |x - c|,
    b' = f' sign(x - c)), as _add_radial in 2D."""
    if dim == 1:
        out[0] += f
        out[1] += fr * np.sign(dx)
        out[3] += frr
    else:
        _add_radial(out, dx, dy, r, f, fr, frr)


def shape_values(s, x, y, dim, out):
    t = s["type"]
    if t == "plane":
        out[0] += s["z0"] + s["slope"][0] * x + s["slope"][1] * y
        out[1] += s["slope"][0]
        out[2] += s["slope"][1]
    elif t == "ramp":
        up = x > s["x0"]
        out[0] += np.where(up, s["slope"] * (x - s["x0"]), 0.0)
        out[1] += np.where(up, s["slope"], 0.0)
    elif t == "paraboloid":
        dx, dy, r = _radial(x, y, s["center"], dim)
        k = s["depth"] / s["radius"] ** 2
        out[0] += k * r * r
        out[1] += 2 * k * dx
        out[2] += 2 * k * dy
        out[3] += 2 * k
        out[5] += 2 * k if dim == 2 else 0.0
    elif t == "cone":
        dx, dy, r = _radial(x, y, s["center"], dim)
        span = s["toe_radius"] - s["crest_radius"]
        on = (r > s["crest_radius"]) & (r < s["toe_radius"])
        f = s["height"] * np.clip((s["toe_radius"] - r) / span, 0.0, 1.0)
        fr = np.where(on, -s["height"] / span, 0.0)
        _add_shape(out, dim, dx, dy, r, f, fr, np.zeros_like(r))
    elif t == "bump":
        dx, dy, r = _radial(x, y, s["center"], dim)
        on = r < s["radius"]
        a = np.pi / s["radius"]
        h = s["height"]
        f = np.where(on, 0.5 * h * (1 + np.cos(a * r)), 0.0)
        fr = np.where(on, -0.5 * h * a * np.sin(a * r), 0.0)
        frr = np.where(on, -0.5 * h * a * a * np.cos(a * r), 0.0)
        _add_shape(out, dim, dx, dy, r, f, fr, frr)
    elif t == "cap":
        dx, dy, r = _radial(x, y, s["center"], dim)
        on = r < s["radius"]
        k = s["height"] / s["radius"] ** 2
        f = np.where(on, s["height"] - k * r * r, 0.0)
        fr = np.where(on, -2.0 * k * r, 0.0)
        frr = np.where(on, -2.0 * k, 0.0)
        _add_shape(out, dim, dx, dy, r, f, fr, frr)


class Raster:
    """A DEM on a regular grid of cell-centred values z[ix, iy] (x0, y0: the first centre)."""

    def __init__(self, z, x0, y0, cell, source, cell_y=None):
        self.z = np.asarray(z, dtype=float)
        self.x0, self.y0, self.cell = float(x0), float(y0), float(cell)
        self.cy = float(cell if cell_y is None else cell_y)
        self.source = source
        self.gx = np.gradient(self.z, self.cell, axis=0) if self.z.shape[0] > 1 else 0 * self.z
        self.gy = np.gradient(self.z, self.cy, axis=1) if self.z.shape[1] > 1 else 0 * self.z

    def value(self, x, y):
        """The raster's value only, at the points (kernels/raster.bilinear)."""
        out = np.empty(np.shape(x))
        bilinear(self.z, self.x0, self.y0, self.cell, self.cy, np.ascontiguousarray(x, dtype=float),
                 np.ascontiguousarray(y, dtype=float), out)
        return out

    def values(self, x, y, out):
        """Add (b, grad b, Hessian) at the points to out (6, n) (kernels/raster.bilinear_bed)."""
        flat = out.reshape(6, -1)
        bilinear_bed(self.z, self.gx, self.gy, self.x0, self.y0, self.cell, self.cy,
                     np.ascontiguousarray(x, dtype=float).ravel(),
                     np.ascontiguousarray(y, dtype=float).ravel(), flat)


def _once(cache, path, make, extra=None):
    """make(path), kept in `cache` (one entry) while the file is unchanged (same resolved path,
    modification time and size; and the same `extra`): a DEM is read once per process."""
    path = Path(path)
    try:
        st = path.stat()
        key = (str(path.resolve()), st.st_mtime_ns, st.st_size, extra)
    except OSError:
        key = None
    if key is not None and key in cache:
        return cache[key]
    value = make(path)
    if key is not None:
        cache.clear()
        cache[key] = value
    return value


_DEMS = {}           # (path, mtime, size) -> Raster


def read_dem(path):
    """Raster of an ESRI ASCII grid, or a GeoTIFF (rasterio) (io/raster.py), the whole file
    (plots, studies; a run holds tiles: DemRaster), read once per process while the file is
    unchanged. Raises BedError naming the file."""
    return _once(_DEMS, path, _read_dem)


def _read_dem(path):
    try:
        z, x0, y0, cell = read_raster(path, "DEM")
    except RasterError as e:
        raise BedError(str(e)) from None
    if np.any(np.isinf(z)):
        raise BedError(f"{path}: the DEM has non-finite cells; expected numbers or NODATA")
    if np.isnan(z).any():
        dem_nodata(path).fill(z, 0, 0)
    return Raster(z, x0, y0, cell, str(path))


class Nodata:
    """The NODATA cells of a DEM (module docstring): `count`, their fill values by row
    {iy: (ix, values)}, and the runs along the rows merged into rectangles (ix0, ix1, iy0, iy1)
    of cells (ix0 .. ix1 - 1, iy0 .. iy1 - 1)."""

    def __init__(self, header, fills, rects):
        self.nx, self.ny, self.x0, self.y0, self.cell = header
        self.fills = fills
        self.rects = rects
        self.count = sum(ix.size for ix, _ in fills.values())

    def fill(self, z, ix0, iy0):
        """Fill, in place, the NODATA cells of the tile z = DEM[ix0:, iy0:]."""
        nx, ny = z.shape
        for iy in range(iy0, iy0 + ny):
            got = self.fills.get(iy)
            if got is None:
                continue
            ix, vals = got
            m = (ix >= ix0) & (ix < ix0 + nx)
            z[ix[m] - ix0, iy - iy0] = vals[m]

    def polygons(self):
        """The rectangles of NODATA cells as counter-clockwise polygons [(4, 2) arrays]."""
        h = 0.5 * self.cell
        out = []
        for a, b, c, d in self.rects:
            x0, x1 = self.x0 + a * self.cell - h, self.x0 + (b - 1) * self.cell + h
            y0, y1 = self.y0 + c * self.cell - h, self.y0 + (d - 1) * self.cell + h
            out.append(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))
        return out


_NODATA = {}         # (path, mtime, size) -> Nodata


def dem_nodata(path):
    """The Nodata of a DEM file, from one pass through it a band of rows at a time (never whole),
    read once per process while the file is unchanged. Raises BedError naming the file when every
    cell is NODATA."""
    return _once(_NODATA, path, _scan_nodata)


def _scan_nodata(path):
    try:
        header = raster_header(path, "DEM")
        nx, ny = header[0], header[1]
        fills, rects, open_runs = {}, [], {}
        prev, pending = None, []          # (iy, filled row) of the last row with data; empty rows
        step = max(1, BAND // max(nx, 1))
        ix_all = np.arange(nx)
        for b0 in range(0, ny, step):
            band = read_raster_window(path, 0, nx, b0, min(b0 + step, ny))
            for j in range(band.shape[1]):
                iy, row = b0 + j, band[:, j]
                hole = np.isnan(row)
                runs = {}
                if hole.any():
                    edges = np.flatnonzero(np.diff(np.concatenate([[0], hole.astype(int), [0]])))
                    runs = {(int(a), int(b)): None for a, b in zip(edges[::2], edges[1::2])}
                for run in list(open_runs):         # runs not repeated in this row end
                    if run not in runs:
                        rects.append((run[0], run[1], open_runs.pop(run), iy))
                for run in runs:
                    open_runs.setdefault(run, iy)
                if hole.all():
                    pending.append(iy)
                    continue
                if hole.any():
                    ix = ix_all[hole]
                    vals = np.interp(ix, ix_all[~hole], row[~hole])
                    fills[iy] = (ix, vals)
                    row = row.copy()
                    row[hole] = vals
                for k in pending:                   # empty rows below: along the columns
                    w = 0.0 if prev is None else (k - prev[0]) / (iy - prev[0])
                    fills[k] = (ix_all, row if prev is None else (1 - w) * prev[1] + w * row)
                pending = []
                prev = (iy, row)
    except RasterError as e:
        raise BedError(str(e)) from None
    if prev is None:
        raise BedError(f"{path}: every cell of the DEM is NODATA; expected a DEM with data")
    for k in pending:
        fills[k] = (ix_all, prev[1])
    for run, start in open_runs.items():
        rects.append((run[0], run[1], start, ny))
    return Nodata(header, fills, rects)


class Lift:
    """Footprints raised by a height ([buildings] mode = "raised"): the DEM cells whose centres
    lie inside a footprint get +height. key: what a DemRaster made with it is cached by."""

    def __init__(self, height, polygons):
        self.height = float(height)
        self.polygons = [np.asarray(v, dtype=float) for v in polygons]
        self.box = [(v[:, 0].min(), v[:, 0].max(), v[:, 1].min(), v[:, 1].max())
                    for v in self.polygons]
        h = hashlib.sha256(repr(self.height).encode())
        for v in self.polygons:
            h.update(np.ascontiguousarray(v).tobytes())
        self.key = h.hexdigest()

    def apply(self, z, x0, y0, cell, cy):
        """Raise, in place, the cells of the tile z (centre of [0, 0] at (x0, y0)) whose centres
        lie inside a footprint (each cell once, also where footprints overlap)."""
        nx, ny = z.shape
        up = np.zeros(z.shape, dtype=bool)
        for v, (bx0, bx1, by0, by1) in zip(self.polygons, self.box):
            a = max(int(np.ceil((bx0 - x0) / cell)), 0)
            b = min(int(np.floor((bx1 - x0) / cell)) + 1, nx)
            c = max(int(np.ceil((by0 - y0) / cy)), 0)
            d = min(int(np.floor((by1 - y0) / cy)) + 1, ny)
            if a >= b or c >= d:
                continue
            X, Y = np.meshgrid(x0 + np.arange(a, b) * cell, y0 + np.arange(c, d) * cy,
                               indexing="ij")
            up[a:b, c:d] |= inside_polygon(v, X, Y)
        z[up] += self.height


def lift_of(case):
    """The Lift of a case's raised buildings, or None."""
    fp = getattr(case, "footprints", None)
    b = getattr(case, "buildings", None)
    if not fp or b is None or b.mode != "raised":
        return None
    return Lift(b.height, list(fp.values()))


class DemRaster:
    """A DEM read in tiles, never whole: a rank holds the columns of its strip (hold, all
    rows; the rows of its strip, all columns, where the strips run along y) and the small tiles that other reads ask for (a buffer side's band, set-up
    chunks), each read from the file when first needed (io/raster.read_raster_window). A tile
    serves the points whose bilinear stencil and central slopes lie inside it, so values and
    slopes equal the whole DEM's there. The same interface as Raster (value, values)."""

    PAD = 4              # cells added around the points a tile is read for
    KEEP = 8             # tiles kept besides the held columns (the oldest dropped first)

    def __init__(self, path, lift=None):
        """lift: raised buildings (Lift) or None."""
        self.path = Path(path)
        self.lift = lift
        try:
            self.nx, self.ny, self.x0, self.y0, self.cell = raster_header(self.path, "DEM")
        except RasterError as e:
            raise BedError(str(e)) from None
        self.cy = self.cell
        self.source = str(path)
        self.held = None           # the tile of hold
        self.tiles = []            # other tiles, oldest first
        self.cells_read = 0

    @property
    def shape(self):
        return (self.nx, self.ny)

    def hold(self, lo, hi, axis=0):
        """Hold the DEM's columns over x in [lo, hi] (all rows; axis 1: its rows over y in
        [lo, hi], all columns) instead of the last ones held (a rank's strip, anew when the
        strips move)."""
        if axis == 0:
            a, b = column_span(self.x0, self.cell, self.nx, lo, hi, self.PAD)
            box = (a, b, 0, self.ny)
        else:
            a, b = column_span(self.y0, self.cy, self.ny, lo, hi, self.PAD)
            box = (0, self.nx, a, b)
        if self.held is not None and self.held[0] == box:
            return
        self.held = self._read(*box)

    def _read(self, ix0, ix1, iy0, iy1):
        z = read_raster_window(self.path, ix0, ix1, iy0, iy1)
        if np.isnan(z).any():
            dem_nodata(self.path).fill(z, ix0, iy0)
        if not np.all(np.isfinite(z)):
            raise BedError(f"{self.path}: the DEM has non-finite cells; expected numbers or NODATA")
        if self.lift is not None:
            self.lift.apply(z, self.x0 + ix0 * self.cell, self.y0 + iy0 * self.cy, self.cell,
                            self.cy)
        self.cells_read += z.size
        r = Raster(z, self.x0 + ix0 * self.cell, self.y0 + iy0 * self.cy, self.cell, self.source,
                   self.cy)
        xc = lambda i: self.x0 + i * self.cell                  # noqa: E731 - cell centres
        yc = lambda j: self.y0 + j * self.cy                    # noqa: E731
        box = (-np.inf if ix0 == 0 else xc(ix0 + 1), np.inf if ix1 == self.nx else xc(ix1 - 2),
               -np.inf if iy0 == 0 else yc(iy0 + 1), np.inf if iy1 == self.ny else yc(iy1 - 2))
        return (ix0, ix1, iy0, iy1), r, box

    def _assign(self, x, y):
        """(tiles, index of the tile serving each point), reading a tile for the points no tile
        serves (their box, PAD cells around) first."""
        for attempt in range(2):
            tiles = ([self.held] if self.held is not None else []) + self.tiles
            lo_x, hi_x, lo_y, hi_y = x.min(), x.max(), y.min(), y.max()
            for k, (_, _, (x0, x1, y0, y1)) in enumerate(tiles):
                if x0 <= lo_x and hi_x <= x1 and y0 <= lo_y and hi_y <= y1:
                    return tiles, np.full(x.shape, k)      # one tile serves them all
            idx = np.full(x.shape, -1)
            for k, (_, _, (x0, x1, y0, y1)) in enumerate(tiles):
                m = (idx < 0) & (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
                idx[m] = k
            miss = idx < 0
            if not miss.any():
                return tiles, idx
            fx = (x[miss] - self.x0) / self.cell
            fy = (y[miss] - self.y0) / self.cy
            a = min(max(int(np.floor(fx.min())) - self.PAD, 0), self.nx - 1)
            b = max(min(int(np.floor(fx.max())) + 2 + self.PAD, self.nx), a + 1)
            c = min(max(int(np.floor(fy.min())) - self.PAD, 0), self.ny - 1)
            d = max(min(int(np.floor(fy.max())) + 2 + self.PAD, self.ny), c + 1)
            self.tiles.append(self._read(a, b, c, d))
            if len(self.tiles) > self.KEEP:
                self.tiles.pop(0)
        raise BedError(f"{self.path}: points at x = {x[miss].min():.6g} .. {x[miss].max():.6g} m "
                       "are served by no tile of the DEM")

    def value(self, x, y):
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        out = np.empty(x.shape)
        if x.size:
            tiles, idx = self._assign(x.ravel(), y.ravel())
            flat = out.reshape(-1)
            for k, (_, r, _) in enumerate(tiles):
                m = idx == k
                if m.any():
                    flat[m] = r.value(x.ravel()[m], y.ravel()[m])
        return out

    def values(self, x, y, out):
        x = np.ascontiguousarray(x, dtype=float).ravel()
        y = np.ascontiguousarray(y, dtype=float).ravel()
        if not x.size:
            return
        flat = out.reshape(6, -1)
        tiles, idx = self._assign(x, y)
        for k, (_, r, _) in enumerate(tiles):
            m = idx == k
            if m.all():
                r.values(x, y, flat)
            elif m.any():
                part = np.zeros((6, int(m.sum())))
                r.values(x[m], y[m], part)
                flat[:, m] += part

    @property
    def cells_held(self):
        """Cells this process holds now (the held columns and the tiles)."""
        tiles = ([self.held] if self.held is not None else []) + self.tiles
        return sum(r.z.size for _, r, _ in tiles)


_CHECKED = {}        # (path, mtime, size) -> check_dem's answer


def check_dem(path):
    """check_dem_once, once per process while the file is unchanged."""
    return _once(_CHECKED, path, _check_dem)


def _check_dem(path):
    """(the DemRaster of a DEM file, its NODATA cells: Nodata or None) after one pass through it
    a band of rows at a time (never whole): a readable header, as many numbers as it says, every
    cell finite or NODATA (a second pass where there are NODATA cells: dem_nodata). Raises
    BedError naming the file."""
    src = DemRaster(path)
    try:
        found = scan(Path(path), "DEM")
    except RasterError as e:
        raise BedError(str(e)) from None
    if found["infinite"]:
        raise BedError(f"{path}: the DEM has non-finite cells (other than NODATA); expected "
                       "numbers, or NODATA where there is no data")
    return src, (dem_nodata(path) if found["nodata"] else None)


def nodata_everywhere(nodata, box):
    """Whether every DEM cell whose centre lies in the box (x0, x1, y0, y1; y ignored where
    None: a 1D case's first row) is NODATA (True also where no centre lies in it)."""
    x0, x1, y0, y1 = box
    c = nodata.cell
    ia = max(int(np.ceil((x0 - nodata.x0) / c)), 0)
    ib = min(int(np.floor((x1 - nodata.x0) / c)) + 1, nodata.nx)
    if y0 is None:
        ja, jb = 0, 1
    else:
        ja = max(int(np.ceil((y0 - nodata.y0) / c)), 0)
        jb = min(int(np.floor((y1 - nodata.y0) / c)) + 1, nodata.ny)
    if ia >= ib or ja >= jb:
        return True
    holes = 0
    for a, b, r0, r1 in nodata.rects:
        holes += max(0, min(b, ib) - max(a, ia)) * max(0, min(r1, jb) - max(r0, ja))
    return holes >= (ib - ia) * (jb - ja)


def nodata_walls(nodata, box):
    """The NODATA cells as obstacle polygons: the outlines of the cells within two cells of the
    box (x0, x1, y0, y1) (footprints.cell_outlines), [(k, 2) vertex arrays]."""
    x0, x1, y0, y1 = box
    c = nodata.cell
    ia, ib = np.floor((x0 - nodata.x0) / c + 0.5) - 2, np.floor((x1 - nodata.x0) / c + 0.5) + 3
    ja, jb = np.floor((y0 - nodata.y0) / c + 0.5) - 2, np.floor((y1 - nodata.y0) / c + 0.5) + 3
    rows = {}
    for a, b, r0, r1 in nodata.rects:
        a, b = int(max(a, ia)), int(min(b, ib))
        if a >= b:
            continue
        for j in range(int(max(r0, ja)), int(min(r1, jb))):
            rows.setdefault(j, []).append((a, b))
    return [np.column_stack([nodata.x0 + (v[:, 0] - 0.5) * c, nodata.y0 + (v[:, 1] - 0.5) * c])
            for v in cell_outlines(rows)]


_SOURCES = {}        # lift key -> {(path, mtime, size, lift key) -> DemRaster}


def dem_source(path, lift=None):
    """The process's DemRaster of a DEM file (shared by every Bed of the run, so that a hold
    made by the set-up or the strips serves them all), with raised buildings (Lift) or not."""
    key = None if lift is None else lift.key
    return _once(_SOURCES.setdefault(key, {}), path, lambda p: DemRaster(p, lift), key)


def hold_dem(case, lo, hi, axis=0):
    """Hold the case's DEM (if any) over x in [lo, hi] (axis 1: y): this rank's strip (or
    set-up block)."""
    if case.bed.dem:
        dem_source(beside_case(case.path, case.bed.dem), lift_of(case)).hold(lo, hi, axis)


class Bed:
    def __init__(self, dim, shapes=(), raster=None):
        self.dim = dim
        self.shapes = list(shapes)
        self.raster = raster
        self.correction = None     # well-balancing correction raster (Simulation.balance_bed)

    @property
    def flat(self):
        return not self.shapes and self.raster is None

    def at(self, x, y, corrected=True):
        """(b, bx, by, bxx, bxy, byy) at the points, each an array like x; corrected=False
        leaves out the well-balancing correction (the bed itself)."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        out = np.zeros((6,) + x.shape)
        for s in self.shapes:
            shape_values(s, x, y, self.dim, out)
        for r in (self.raster, self.correction if corrected else None):
            if r is not None:
                r.values(x, y if self.dim == 2 else np.full_like(x, r.y0), out)
        if self.dim == 1:
            out[2] = out[4] = out[5] = 0.0
        return out

    def __call__(self, x, y):
        """b only."""
        return self.at(x, y)[0]


def bed_of(case):
    """The Bed of a case (shapes of [bed], the DEM relative to the case file's folder)."""
    b = case.bed
    dim = case.case.dim
    shapes = [check_shape(k, s, dim) for k, s in enumerate(b.shapes or [])]
    shapes += list(case.scene_shapes)        # beds a scene sets itself (Thacker)
    raster = None
    if b.dem:
        raster = dem_source(beside_case(case.path, b.dem), lift_of(case))
    return Bed(dim, shapes, raster)
