"""Checks across a case's keys, once every table is read (config.from_dict calls check_case):
a domain that exists, sides that fit together, values of series and rasters usable over the run,
the DEM and the Manning map covering the domain, obstacles, zones and sources inside it, names
that can become columns and files, a set-up that fits in memory and a number of output files
that fits on a disk. Each problem raises CaseError naming the file, the key and what was
expected."""
from pathlib import Path

import numpy as np

from parsw import output_budget
from parsw import sections
from parsw.bathymetry import BedError, check_dem, check_shape
from parsw.boundaries import SIDE_KEYS, blocking, sample_times
from parsw.checks import CaseError, beside_case, finite, safe_name
from parsw.checks import case_error as _err
from parsw.friction import FrictionMapError, check_manning_map, map_path
from parsw.integrator import INTEGRATORS
from parsw.io.raster import RasterError, crs_conflict
from parsw.named_tables import simple_polygon
from parsw.obstacles import obstacles_of
from parsw.polygons import area, clip_to_box
from parsw.rain import check_rain
from parsw.scenes import SCENES
from parsw.series import SeriesError, check_covers, read_series
from parsw.sources import NODES_MIN, area_of, in_area
from parsw.zones import zone_nodes


def check_case(c):
    """Checks across keys: a domain that exists, water inside it, a lattice that fits."""
    p = c.path
    x0, x1 = c.domain.x
    if not x1 > x0:
        raise _err(p, f"[domain] x = {c.domain.x}", "expected lo < hi (an empty domain)")
    dx = c.particles.spacing
    nm = c.numerics
    rd = c.redistribution
    if not rd.bore_full > rd.bore_onset:
        raise _err(p, f"[redistribution] bore_full = {rd.bore_full}", f"expected more than "
                   f"bore_onset = {rd.bore_onset} (the remap's ramp towards the conservative "
                   "shares)")
    if not nm.shock_full > nm.shock_onset:
        raise _err(p, f"[numerics] shock_full = {nm.shock_full}", f"expected more than "
                   f"shock_onset = {nm.shock_onset} (the hybrid form's ramp from the "
                   "eta-gradient form to Vila's)")
    if (c.domain.x_lo == "periodic") != (c.domain.x_hi == "periodic"):
        raise _err(p, f"[domain] x_lo = {c.domain.x_lo!r}, x_hi = {c.domain.x_hi!r}",
                   "expected both periodic or neither (a periodic pair of ends)")
    if c.domain.x_lo == "periodic":
        cells = (x1 - x0) / dx
        if abs(cells - round(cells)) > 1e-9 * max(cells, 1.0):
            raise _err(p, f"[particles] spacing = {dx}", f"expected a spacing that divides the "
                       f"periodic length {x1 - x0} m into whole cells (no seam in the lattice)")
    if c.case.dim == 2:
        if c.domain.y is None:
            raise _err(p, "[domain] y", "missing; expected [lo, hi] for a 2D case")
        y0, y1 = c.domain.y
        if not y1 > y0:
            raise _err(p, f"[domain] y = {c.domain.y}", "expected lo < hi (an empty domain)")
        if (y1 - y0) < 2 * dx:
            raise _err(p, f"[particles] spacing = {dx}",
                       f"expected at most half the domain width {y1 - y0} m")
    elif c.domain.y is not None:
        raise _err(p, "[domain] y", "a 1D case has no y extent; remove the key or set dim = 2")
    check_sides(c)
    _check_parallel(c)
    SCENES[c.case.scene].check(c, lambda where, msg: _err(p, where, msg))
    for k, shape in enumerate(c.bed.shapes or []):
        try:
            check_shape(k, shape, c.case.dim)
        except BedError as e:
            raise CaseError(f"{p}: {e}") from None        # BedError reads "[bed] ...: expected ..."
    if c.bed.dem:
        dem = beside_case(p, c.bed.dem)
        try:
            raster, _ = check_dem(dem)      # read through once, a band at a time
        except BedError as e:
            raise _err(p, f"[bed] dem = {c.bed.dem!r}", str(e)) from None
        _check_dem_covers(c, raster)
    _check_friction(c)
    _check_raster_format(c)
    _check_obstacles(c)
    check_sources(c)
    check_rain(c, lambda where, msg: _err(p, where, msg))
    for k, poly in enumerate(c.rain.polygons or []):
        simple_polygon(poly, p, f"[rain] polygons[{k}]")
    _check_names(c)
    for problem in (output_budget.memory_problem(c), output_budget.file_count_problem(c)):
        if problem:
            raise _err(p, *problem)
    if c.particles.hsml_max_factor < 1.0:
        raise _err(p, f"[particles] hsml_max_factor = {c.particles.hsml_max_factor}", "expected >= 1")
    if c.numerics.kernel_shape == "elliptic" and c.case.dim != 2:
        raise _err(p, '[numerics] kernel_shape = "elliptic"', "expected a 2D case (dim = 2)")
    if c.numerics.axis_ratio_max < 1.0:
        raise _err(p, f"[numerics] axis_ratio_max = {c.numerics.axis_ratio_max}", "expected >= 1")
    for name, (gx, gy) in c.gauges.items():
        inside = x0 <= gx <= x1 and (c.case.dim == 1 or c.domain.y[0] <= gy <= c.domain.y[1])
        if not inside:
            raise _err(p, f"[gauges] {name} = {[gx, gy] if c.case.dim == 2 else gx}",
                       "expected a point inside the domain")
    integ = INTEGRATORS[c.numerics.integrator]
    if c.numerics.cfl > integ.cfl_max:
        raise _err(p, f"[numerics] cfl = {c.numerics.cfl}",
                   f"expected at most {integ.cfl_max:g} ({integ.name} is unstable beyond)")


def _check_dem_covers(c, raster):
    """The DEM covers the domain (its cells' outer edges), unless [bed] outside = "clamp"."""
    if c.bed.outside == "clamp":
        return
    nx, ny = raster.shape
    extent = _short_of(c, raster.x0 - 0.5 * raster.cell, raster.x0 + (nx - 0.5) * raster.cell,
                       raster.y0 - 0.5 * raster.cy, raster.y0 + (ny - 0.5) * raster.cy)
    if extent is not None:
        raise _err(c.path, f"[bed] dem = {c.bed.dem!r}", f"the DEM covers {extent}, not the whole "
                   f"domain; expected a DEM over the domain, or [bed] outside = \"clamp\"")


def _short_of(c, lo_x, hi_x, lo_y, hi_y):
    """The extent "x [lo, hi], y [lo, hi]" of a raster that does not cover the case's domain
    (to 1e-9 relative), or None where it does."""
    x0, x1 = c.domain.x
    tol = 1e-9 * max(1.0, abs(x0), abs(x1))
    short = x0 < lo_x - tol or x1 > hi_x + tol
    if c.case.dim == 2:
        y0, y1 = c.domain.y
        short |= y0 < lo_y - tol or y1 > hi_y + tol
    if not short:
        return None
    return f"x [{lo_x:g}, {hi_x:g}]" + (f", y [{lo_y:g}, {hi_y:g}]" if c.case.dim == 2 else "")


def _check_friction(c):
    """The Manning map readable, with n >= 0, over the whole domain (its cells' outer edges);
    every friction zone reaching into the domain."""
    fr = c.friction
    if fr.manning_map:
        where = f"[friction] manning_map = {fr.manning_map!r}"
        try:
            nx, ny, x0, y0, cell = check_manning_map(map_path(c))      # read a band at a time
        except FrictionMapError as e:
            raise _err(c.path, where, str(e)) from None
        h = 0.5 * cell
        extent = _short_of(c, x0 - h, x0 + (nx - 1) * cell + h, y0 - h, y0 + (ny - 1) * cell + h)
        if extent is not None:
            raise _err(c.path, where, f"the map covers {extent}, not the whole domain; expected a "
                       "map over the domain (NODATA cells where it has no data: [friction] "
                       "manning applies there)")
        if c.bed.dem:                   # the DEM's CRS and the map's (each where it has one)
            try:
                clash = crs_conflict([("DEM", beside_case(c.path, c.bed.dem)),
                                      ("Manning map", map_path(c))])
            except RasterError as e:
                raise _err(c.path, where, str(e)) from None
            if clash is not None:
                raise _err(c.path, f"[bed] dem = {c.bed.dem!r} and {where}", clash)
    reach = {}                          # a zone (all polygons of its file) -> reaches in
    for name, (n, pts) in c.friction_zones.items():
        x0, x1 = c.domain.x
        y0, y1 = c.domain.y
        zone = c.zone_files.get(name, (name, None))
        reach[zone] = reach.get(zone, False) or area(clip_to_box(pts, x0, x1, y0, y1)) > 0.0
    for (name, file), ok in reach.items():
        if not ok:
            raise _err(c.path, f"[friction.zones] {name}" + (f".file = {file!r}" if file else ""),
                       f"the zone lies outside the domain x {c.domain.x}, y {c.domain.y}; "
                       "expected one that reaches into it (it may overhang the sides)")


def check_sources(c):
    """Sources inside the domain, over lattice nodes, with a discharge >= 0 over the run."""
    p = c.path
    x0, x1 = c.domain.x
    y0, y1 = c.domain.y if c.case.dim == 2 else (0.0, 0.0)
    for name, spec in c.sources.items():
        where = f"[sources.{name}]"
        key = f"{where} polygon" if "polygon" in spec else f"{where} center, radius"
        (lx, ly), (hx, hy) = area_of(spec, c.case.dim)
        if lx < x0 or hx > x1 or ly < y0 or hy > y1:
            raise _err(p, key, f"the source reaches outside the domain (x {x0:g} .. {x1:g}" +
                       (f", y {y0:g} .. {y1:g}" if c.case.dim == 2 else "") +
                       "); expected a source inside the domain")
        x, _ = zone_nodes(c, lambda a, b: in_area(spec, a, b, c.case.dim))
        need = NODES_MIN[c.case.dim]
        if x.size < need:
            raise _err(p, key, f"the source holds {x.size} lattice node(s) (spacing "
                       f"{c.particles.spacing:g} m) clear of the obstacles; expected an area that "
                       f"holds at least {need} (a particle and its neighbours: fewer particles "
                       "cannot spread the water)")
        try:
            s = read_series(spec["discharge"], Path(p).parent, f"{where} discharge")
            check_covers(s, c.run.t_end, f"{where} discharge")
            if np.min(s.v) < 0.0:
                raise SeriesError(f"{where} discharge: a negative rate ({np.min(s.v):g}); "
                                  "expected values >= 0")
        except SeriesError as e:
            raise CaseError(f"{p}: {e}") from None


def _check_parallel(c):
    """Strips a case can be cut into."""
    if c.case.dim == 1 and c.parallel.axis == "y":
        raise _err(c.path, "[parallel] axis = 'y'",
                   "\"x\" or \"auto\" (a 1D channel is cut along x)")


def check_sides(c):
    """Side kinds that fit together, and buffer-side values that can be used over the run."""
    p = c.path
    if c.case.dim == 1 and (c.domain.y_lo is not None or c.domain.y_hi is not None):
        raise _err(p, "[domain] y_lo / y_hi", "a 1D case has no y sides; remove the keys")
    if c.case.dim == 2 and (c.domain.y_lo == "periodic") != (c.domain.y_hi == "periodic"):
        raise _err(p, f"[domain] y_lo = {c.domain.y_lo!r}, y_hi = {c.domain.y_hi!r}",
                   "expected both periodic or neither (a periodic pair of sides)")
    for name, sub in c.boundary.items():
        kind = getattr(c.domain, name)
        for key, value in sub.items():
            required, is_series, meaning = SIDE_KEYS[kind][key]
            where = f"[boundary.{name}] {key}"
            if not is_series:
                if not finite(value):
                    raise _err(p, f"{where} = {value!r}", f"expected a finite number ({meaning})")
                continue
            try:
                s = read_series(value, Path(p).parent, where)
                if kind == "wave":
                    if s.start > 0.0:
                        raise SeriesError(f"{where}: the series starts at t = {s.start:g} s; "
                                          "expected it to start at 0 or before")
                else:
                    check_covers(s, c.run.t_end, where)
                if key in ("discharge", "depth") and np.min(s.v) < 0.0:
                    raise SeriesError(f"{where}: a negative value ({np.min(s.v):g}); expected "
                                      f"values >= 0 ({meaning})")
            except SeriesError as e:
                raise CaseError(f"{p}: {e}") from None
        if kind == "inflow" and "depth" in sub:
            _check_inflow_depth(c, name, sub)
        if kind == "inflow" and c.case.dim == 2 and c.obstacles:
            _check_inflow_open(c, name)
        if kind == "outflow" and "stage" in sub and "level" in sub:
            raise _err(p, f"[boundary.{name}]", "stage and level both given; expected one "
                       "(fixed stage, or absorbing towards still water at level)")


def _check_inflow_depth(c, name, sub):
    """An inflow's imposed depth must carry its discharge: a depth of 0 where the discharge is
    positive would let no water in. Both series are piecewise-linear, so checking at every
    sample time of either (and at 0 and t_end) covers the whole run."""
    base = Path(c.path).parent
    q = read_series(sub["discharge"], base, f"[boundary.{name}] discharge")
    d = read_series(sub["depth"], base, f"[boundary.{name}] depth")
    for t in sample_times([q, d], 0.0, c.run.t_end):
        if d(t) <= 0.0 < q(t):
            raise _err(c.path, f"[boundary.{name}] depth = {sub['depth']!r}",
                       f"expected a depth > 0 wherever the discharge is positive (it is "
                       f"{d(t):g} m at t = {t:g} s, where the discharge is {q(t):g}); or no "
                       f"depth key: the depth then comes from the outgoing Riemann invariant "
                       f"(the critical depth (q^2/g)^(1/3) into dry land)")


def _check_inflow_open(c, name):
    """An inflow side needs open columns: an obstacle touching or overhanging it blocks the
    columns it covers (no water enters there, the discharge goes through the others), and one
    that blocks them all leaves the discharge nowhere to enter."""
    names, blocked = blocking(c, name)
    if blocked.all():
        raise _err(c.path, f"[obstacles] {', '.join(names)}",
                   f"the obstacle covers the whole inflow side [domain] {name} (within a "
                   f"quarter spacing): its discharge has nowhere to enter; expected at least "
                   f"part of the side open")


def _check_obstacles(c):
    """Obstacles reaching into the domain, not covering it (simple polygons: _obstacles)."""
    if not c.obstacles:
        return
    x0, x1 = c.domain.x
    y0, y1 = c.domain.y
    for name, pts in c.obstacles.items():
        if name in c.derived:           # footprints and NODATA walls: checked where derived
            continue
        where = f"[obstacles] {name}"
        xs, ys = [q[0] for q in pts], [q[1] for q in pts]
        if max(xs) <= x0 or min(xs) >= x1 or max(ys) <= y0 or min(ys) >= y1:
            raise _err(c.path, where, f"the obstacle lies entirely outside the domain x "
                       f"{c.domain.x}, y {c.domain.y}; expected one that reaches into it (it may "
                       "overhang the sides)")
    # room for water: some points of a grid over the domain (at most 300 x 300) are clear
    nx = ny = 300
    gx = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
    gy = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
    X, Y = np.meshgrid(gx, gy, indexing="ij")
    if not obstacles_of(c).clear(X.ravel(), Y.ravel(), 0.0).any():
        raise _err(c.path, "[obstacles]", "the obstacles cover the whole domain; expected room "
                   "for water")


def _check_raster_format(c):
    """GeoTIFF flood maps need rasterio: refused before any work without it."""
    if c.output.flood_map and c.output.raster_format == "tif":
        try:
            import rasterio  # noqa: F401 - optional (parsw[geo]): probed only
        except ImportError:
            raise _err(c.path, '[output] raster_format = "tif"', "GeoTIFF flood maps need "
                       "rasterio, which is not importable (pip install rasterio, or parsw[geo]); "
                       'or set raster_format = "asc" (ESRI ASCII grids)') from None


def _check_names(c):
    for name in c.sections:
        if not safe_name(name):
            raise _err(c.path, f"[sections] {name!r}", f"expected a name of {safe_name.expected} "
                       "(it becomes a CSV column)")
    problem = sections.case_problem(c)
    if problem:
        raise _err(c.path, *problem)
    for name in c.gauges:
        if not safe_name(name):
            raise _err(c.path, f"[gauges] {name!r}", f"expected a name of {safe_name.expected} "
                       "(it becomes a CSV column and an HDF5 group)")

