"""Rain (`[rain]`): an intensity r [mm/h] over the whole domain or over polygons, constant or a
time series (parsw/series.py: a number, [[t, r], ...] or a file), or per cell from a raster
(mm/h, constant in time; ESRI ASCII or GeoTIFF, the holding cell's value, NODATA: no rain);
and a constant infiltration rate f [mm/h] taken where the ground is wet.

The rain is one Zone (parsw/zones.py) of the feeds of parsw/sources.py: node k of the lattice gets w r_k dt (w the node
area), which on dry ground is held until it makes a particle, and on wet ground goes to the
particles in proportion to r_i a_i (a_i = m_i / h_i, a particle's planform area): each particle
gets the rain over its own area, to the share of the wet nodes' total."""
from pathlib import Path

import numpy as np

from parsw.checks import beside_case, polygon
from parsw.io.raster import RasterError, read_raster
from parsw.lattice import spacing
from parsw.obstacles import inside_polygon
from parsw.series import Series, SeriesError, check_covers, read_series
from parsw.zones import Zone, new_depth, zone_nodes

MM_H = 1.0 / 3.6e6        # 1 mm/h in m/s


def series_value(v):
    """A value a time series reads (parsw/series.read_series checks it in full)."""
    return (isinstance(v, (int, float)) and not isinstance(v, bool)) or \
        (isinstance(v, str) and v != "") or isinstance(v, list)


series_value.expected = "a number, [[t, value], ...] pairs or a file name"


def polygon_list(v):
    return isinstance(v, list) and len(v) >= 1 and all(polygon(p) for p in v)


polygon_list.expected = "a list of polygons [[[x, y], [x, y], [x, y], ...], ...]"


def _raster(case):
    """(z, x0, y0, cell) of the rain raster, NaN (NODATA) as 0."""
    z, x0, y0, cell = read_raster(beside_case(case.path, case.rain.raster), "rain raster")
    return np.nan_to_num(np.asarray(z, float), nan=0.0), x0, y0, cell


def _cell_values(grid, x, y):
    """The raster's value in the cell holding each point (0 outside it)."""
    z, x0, y0, cell = grid
    ix = np.floor((np.asarray(x) - x0) / cell + 0.5).astype(np.int64)
    iy = np.floor((np.asarray(y) - y0) / cell + 0.5).astype(np.int64)
    ok = (ix >= 0) & (ix < z.shape[0]) & (iy >= 0) & (iy < z.shape[1])
    out = np.zeros(np.shape(x))
    out[ok] = z[ix[ok], iy[ok]]
    return out


def spatial(case):
    """The rain's intensity field over space: a function (x, y) -> mm/h per unit of the series
    (the raster's values, or 1 inside the polygons / the domain)."""
    r = case.rain
    x0, x1 = case.domain.x
    y0, y1 = case.domain.y if case.case.dim == 2 else (-np.inf, np.inf)

    def inside(x, y):
        return (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)

    if r.raster is not None:
        grid = _raster(case)
        return lambda x, y: np.where(inside(x, y), _cell_values(grid, x, y), 0.0)
    if r.polygons:
        polys = [np.asarray(p, float) for p in r.polygons]

        def field(x, y):
            m = np.zeros(np.shape(x), bool)
            for p in polys:
                m |= inside_polygon(p, np.asarray(x, float), np.asarray(y, float))
            return (m & inside(x, y)).astype(np.float64)
        return field
    return lambda x, y: inside(x, y).astype(np.float64)


def rain_series(case):
    """The intensity series [mm/h] (a raster's: the constant 1)."""
    if case.rain.raster is not None:
        return Series([0.0], [1.0], "raster")
    return read_series(case.rain.rate, Path(case.path).parent, "[rain] rate")


def rain_zone(case):
    """The Zone of the rain (parsw/zones.py), or None without rain."""
    if case.rain.rate is None and case.rain.raster is None:
        return None
    field = spatial(case)
    x, y = zone_nodes(case, lambda a, b: field(a, b) > 0.0)
    dx, dy = spacing(case)
    w = dx * dy if case.case.dim == 2 else dx
    s = rain_series(case)
    # the series in mm/h: node volume rate w r_k s(t) MM_H; particle weight r(x_i) (relative)
    return Zone(case, "[rain]", "rain", x, y, w * field(x, y) * MM_H, s, field,
                new_depth(case, case.rain.new_depth), loss=infiltration_rate(case))


def infiltration_rate(case):
    """f [m/s]."""
    return float(case.rain.infiltration or 0.0) * MM_H


def check_rain(c, err):
    """Rain values that can be used over the run (err(where, msg) -> the CaseError to raise)."""
    r = c.rain
    if r.rate is not None and r.raster is not None:
        raise err("[rain] rate, raster", "both given; expected one: an intensity [mm/h] (over "
                  "the domain or the polygons) or a raster of intensities")
    if r.polygons is not None:
        if c.case.dim != 2:
            raise err("[rain] polygons", "rain polygons need a 2D case (dim = 2); remove the key "
                      "for rain over the whole channel")
        if r.raster is not None:
            raise err("[rain] polygons", "a raster gives the rain per cell; expected polygons "
                      "only with a rate")
    if r.rate is not None:
        try:
            s = read_series(r.rate, Path(c.path).parent, "[rain] rate")
            check_covers(s, c.run.t_end, "[rain] rate")
            if np.min(s.v) < 0.0:
                raise SeriesError(f"[rain] rate: a negative rate ({np.min(s.v):g} mm/h); "
                                  "expected values >= 0 [mm/h]")
        except SeriesError as e:
            raise err("[rain] rate", str(e).split(": ", 1)[-1]) from None
    if r.raster is not None:
        try:
            z, _, _, _ = _raster(c)
        except RasterError as e:
            raise err(f"[rain] raster = {r.raster!r}", str(e)) from None
        if np.min(z, initial=0.0) < 0.0:
            raise err(f"[rain] raster = {r.raster!r}", f"a negative rate ({np.min(z):g} mm/h); "
                      "expected values >= 0 [mm/h] (NODATA: no rain)")
    if r.rate is not None or r.raster is not None:
        field = spatial(c)
        x, _ = zone_nodes(c, lambda a, b: field(a, b) > 0.0)
        if x.size == 0 and (r.polygons is not None or r.raster is not None):
            raise err("[rain] " + ("polygons" if r.polygons is not None else "raster"),
                      "no lattice node of the domain gets rain; expected rain inside the domain")
