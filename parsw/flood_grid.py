"""The flood map's layers and its raster, without the map itself (parsw/floodmap.py holds and
writes it): what each layer keeps (MAXIMA, the maxima reduced over the ranks; DERIVED, computed
when written; LAYERS, every layer written), the hazard classes a layer reads (AIDR 2017, FD2320),
and the raster's grid over the domain from the headers alone (grid_shape: what the memory and
disk budgets count before anything is allocated, parsw/output_budget.py).

The raster is the DEM's own grid where the bed is a DEM (same cell and alignment, over the
domain; the DEM's CRS, from its .prj or from a GeoTIFF DEM's own tags, in a .prj beside every
grid, or inside every GeoTIFF with output.raster_format = "tif"), else cells of
output.flood_cell (default twice the particle spacing) from the domain's corner."""
import numpy as np

from parsw.bathymetry import dem_source
from parsw.checks import beside_case
from parsw.io.raster import raster_crs

# The hazard classes (docs/flood_hazard.md gives the sources):
# AIDR 2017 combined hazard curves (Australian Disaster Resilience Handbook 7, Guideline 7-3;
# Australian Rainfall and Runoff 2019, Book 6, Table 6.7.4): class k (H1 .. H5) holds where
# depth <= D, speed <= V and depth x speed <= DV of its row; beyond H5 it is H6. The regions are nested (each row's limits at least the row
# above's), so the class is 6 minus the number of rows whose limits hold.
AIDR_LIMITS = (          # (D [m], V [m/s], DV [m^2/s]) of H1 .. H5
    (0.3, 2.0, 0.3),
    (0.5, 2.0, 0.6),
    (1.2, 2.0, 0.6),
    (2.0, 2.0, 1.0),
    (4.0, 4.0, 4.0),
)
# Defra / Environment Agency FD2320 (Flood Risks to People, Phase 2, 2006): the hazard rating
# HR = d (v + 0.5) + DF, the debris factor DF = 0.5 where d > 0.25 m (the guidance's value for
# pasture and arable land, and its simplified single value), else 0; its four classes: 1 low
# HR < 0.75, 2 moderate 0.75 <= HR <= 1.25, 3 significant 1.25 < HR <= 2.0, 4 extreme HR > 2.0
# (the guidance's table gives the bands as "< 0.75", "0.75 - 1.25", "1.25 - 2.0", "> 2.0").
FD2320_DEBRIS_DEPTH = 0.25          # m
FD2320_DEBRIS_FACTOR = 0.5
FD2320_BOUNDS = (0.75, 1.25, 2.0)


def aidr_class(depth, speed):
    """The AIDR 2017 combined hazard class (1 .. 6 for H1 .. H6, float) of depth [m] and
    speed [m/s], element by element; each limit inclusive."""
    d = np.asarray(depth, dtype=float)
    v = np.asarray(speed, dtype=float)
    held = np.zeros(np.broadcast(d, v).shape)
    for dmax, vmax, dvmax in AIDR_LIMITS:
        held += (d <= dmax) & (v <= vmax) & (d * v <= dvmax)
    return 6.0 - held


def fd2320_rating(depth, speed):
    """The FD2320 hazard rating HR = d (v + 0.5) + DF of depth d [m] and speed v [m/s]."""
    d = np.asarray(depth, dtype=float)
    v = np.asarray(speed, dtype=float)
    return d * (v + 0.5) + np.where(d > FD2320_DEBRIS_DEPTH, FD2320_DEBRIS_FACTOR, 0.0)


def fd2320_class(rating):
    """The FD2320 class of hazard ratings (1 low, 2 moderate, 3 significant, 4 extreme; float,
    NaN where the rating is NaN)."""
    hr = np.asarray(rating, dtype=float)
    low, moderate, significant = FD2320_BOUNDS
    c = 1.0 + (hr >= low) + (hr > moderate) + (hr > significant)
    return np.where(np.isnan(hr), np.nan, c)


# layer -> (meaning, unit): the maxima, reduced over ranks with MAX; arrival_time is kept as the
# maximum of -t. The hazard classes are maxima of the class at each step (a function of that
# step's depth and speed), not the class of the separate maxima of depth and speed.
MAXIMA = {
    "max_depth": ("largest depth reached", "m"),
    "max_eta": ("highest surface elevation reached", "m"),
    "max_speed": ("largest depth-averaged speed |v| reached", "m/s"),
    "max_depth_speed": ("largest depth x speed reached (hazard)", "m^2/s"),
    "arrival_time": ("first time the depth exceeded output.arrival_depth", "s"),
    "hazard_aidr": ("highest AIDR 2017 combined hazard class reached (1 .. 6 for H1 .. H6; "
                    "Australian Disaster Resilience Handbook 7, Guideline 7-3)", "-"),
    "hazard_rating": ("largest FD2320 hazard rating d (v + 0.5) + DF reached (Defra/Environment "
                      "Agency, Flood Risks to People, 2006)", "-"),
}
# layers computed from the others when written (not kept, nor checkpointed)
DERIVED = {
    "hazard_rating_class": ("FD2320 class of the largest hazard rating (1 low: HR < 0.75, 2 "
                            "moderate: <= 1.25, 3 significant: <= 2.0, 4 extreme: > 2.0)", "-"),
}
# every layer written (flood_<layer>.asc, flood.h5); all but DERIVED checkpointed
# (output/flood_<layer>)
LAYERS = dict(MAXIMA, wet_duration=(
    "simulated time during which the depth exceeded output.arrival_depth (a step counts when "
    "the cell is wet at its end)", "s"), **DERIVED)


def dem_grid(case):
    """(x_llcorner, y_llcorner, cell, CRS as WKT or None) of the case's DEM, or None without
    one. The CRS is the DEM's own (a GeoTIFF's GeoKeys, or the .prj beside it)."""
    if not case.bed.dem:
        return None
    path = beside_case(case.path, case.bed.dem)
    r = dem_source(path)                      # its header only
    return (r.x0 - 0.5 * r.cell, r.y0 - 0.5 * r.cy, r.cell, raster_crs(path))


def grid_shape(case):
    """(nx, ny, cell) of the case's flood-map raster, from the headers only (FloodMap's grid:
    the DEM's own cells over the domain, or output.flood_cell / twice the spacing from the
    domain's corner): what the memory and disk checks count before anything is allocated."""
    d = case.domain
    dem = dem_grid(case) if not case.output.flood_cell else None
    if dem is not None:
        x_lo, y_lo, cell, _ = dem
    else:
        cell = case.output.flood_cell or 2.0 * case.particles.spacing
        x_lo, y_lo = d.x[0], (d.y[0] if case.case.dim == 2 else None)
    x0 = x_lo + cell * np.floor((d.x[0] - x_lo) / cell + 1e-9)
    nx = max(1, int(np.ceil((d.x[1] - x0) / cell - 1e-9)))
    ny = 1
    if case.case.dim == 2:
        y0 = y_lo + cell * np.floor((d.y[0] - y_lo) / cell + 1e-9)
        ny = max(1, int(np.ceil((d.y[1] - y0) / cell - 1e-9)))
    return nx, ny, cell
