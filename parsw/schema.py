"""The case file's schema: its sections and keys, each key's check, default and meaning.

SCHEMA (section -> key -> (check, default, meaning)) is the one list of keys: the case's reader
(parsw/config.py) validates against it, `parsw keys` prints it, the section records (SECTIONS)
are made from it. The scenes' sections (parsw/scenes/) come after [case] and [domain]. The
sections whose keys the user names (gauges, sections, obstacles, sources, friction zones) are
FREE_SECTIONS; the keys inside one entry of [friction.zones] and [sources.<name>] are ZONE_KEYS
and SOURCE_KEYS; the tables of the buffer sides ([boundary.<side>]) take boundaries.SIDE_KEYS."""
import dataclasses

from parsw import sections
from parsw.boundaries import SIDE_KINDS
from parsw.checks import (REQUIRED, between, boolean, choice, finite, int_in, nonneg, pair, point,
                          polygon, positive, safe_name, string, table_list, zone)
from parsw.forms import FORMS
from parsw.kernels.smoothing import KERNEL_IDS
from parsw.rain import polygon_list, series_value
from parsw.scenes import SCENES
from parsw.sources import source_check


def _string_list(v):
    return isinstance(v, list) and len(v) > 0 and all(isinstance(t, str) and t for t in v)


_string_list.expected = "a non-empty list of file names or glob patterns [\"...\", ...]"


SIDES = tuple(SIDE_KINDS)
SIDE_MEANING = ("wall (reflecting), open (water runs on past it), periodic (with its partner), "
                "inflow (a discharge enters), stage (a surface elevation imposed), wave (an "
                "incident wave enters, what comes back leaves), outflow (water leaves)")

# section -> key -> (check, default, meaning)
SCHEMA = {
    "case": {
        "name": (safe_name, None, "name of the run (default: the file name): the output folder "
                 "out/<name>"),
        "dim": (int_in(1, 2), REQUIRED, "planform dimensions: 1 (channel) or 2 (planform)"),
        "scene": (choice(*SCENES), REQUIRED, "initial condition (parsw/scenes/); its own section "
                  "([dam_break], [lake], ...) sets it up"),
    },
    "domain": {
        "x": (pair, REQUIRED, "channel extent along x [m]"),
        "y": (pair, None, "extent along y [m] (2D only)"),
        "x_lo": (choice(*SIDES), "wall", "low x end: " + SIDE_MEANING + "; the values of a "
                 "buffer side in [boundary.x_lo]"),
        "x_hi": (choice(*SIDES), "wall", "high x end (as x_lo; [boundary.x_hi])"),
        "y_lo": (choice(*SIDES), None, "low y side (2D; default: y_sides; [boundary.y_lo])"),
        "y_hi": (choice(*SIDES), None, "high y side (2D; default: y_sides; [boundary.y_hi])"),
        "y_sides": (choice("periodic", "wall"), "periodic", "shorthand for both y sides (2D) "
                    "where y_lo / y_hi are not set"),
    },
    "bed": {
        "shapes": (table_list, None, "analytic bed shapes, summed: [{type = \"cone\", ...}, ...] "
                   "(plane, ramp, cone, paraboloid, bump; see parsw/bathymetry.py)"),
        "dem": (string, None, "DEM raster: ESRI ASCII grid (.asc), or GeoTIFF with rasterio; "
                "relative to the case file"),
        "well_balanced": (boolean, True, "still water stays still to round-off over the bed: the "
                          "rest state's residual is removed (false: the plain scheme)"),
        "outside": (choice("refuse", "clamp"), "refuse", "a DEM that does not cover the domain: "
                     "refuse the case, or clamp (the edge cells' values extend outwards)"),
        "terrain_following": (boolean, False, "the steep-bed acceleration (docs/physics.md 3) with the bed "
                              "curvature"),
        "nodata": (choice("wall", "fill"), "wall", "the DEM's NODATA cells: \"wall\" (outside "
                   "the model: obstacles, no water in them ever; 2D) or \"fill\" (the bed there "
                   "filled along its row, linear between the nearest data cells, else along its "
                   "column; parsw/bathymetry.py)"),
    },
    "particles": {
        "spacing": (positive, REQUIRED, "initial lattice spacing dx [m]"),
        "hsml_factor": (between(1.0, 3.0), 1.3, "initial smoothing length l0 / dx"),
        "hsml_max_factor": (positive, None, "cap of the smoothing length in units of the largest l0 "
                            "(default 200 in 1D, 20 in 2D: fronts thin to h0/400 before the cap)"),
        "hsml_min_factor": (between(0.0, 1.0), 0.0, "floor of the smoothing length in units of "
                            "l0; 0: none. A small particle pressed on a larger one (a thin front "
                            "slamming into a wall, a shoreline particle meeting the run-up) has a "
                            "spurious root where its depth diverges and the step collapses; 0.1 "
                            "(2D: depths up to 100 times a lattice particle's initial one) cuts it "
                            "off (cases/monai.toml)"),
        "wet_depth": (positive, 1e-3, "wet threshold [m]: lattice nodes shallower than this get no "
                      "particle, at set-up and at every redistribution"),
    },
    "numerics": {
        "kernel": (choice(*KERNEL_IDS), "cubic_spline", "smoothing kernel (Wendland C2 is a little "
                   "more accurate on smooth flows but pairs particles where a thin front hits a wall)"),
        "momentum": (choice(*FORMS), None, "form of the momentum equation (parsw/forms.py; default: "
                     "the scene's: eta_gradient for a lake over a bed, exactly still over any bed; "
                     "vila for a 2D dam break on a flat bed; variational otherwise): "
                     + "; ".join(f"{f.name}: {f.meaning}" for f in FORMS.values())),
        "kernel_shape": (choice("circular", "elliptic"), None,
                         "circular kernel, or elliptic (2D: shape follows the flow's stretching); "
                         "default elliptic for a 2D dam break, circular otherwise"),
        "shock_onset": (nonneg, 0.2, "hybrid form: the sensor (the compression across a "
                        "support against the wave speed, l max(-div v, 0) / c) below which a "
                        "particle takes the eta_mean form alone"),
        "shock_full": (positive, 0.5, "hybrid form: the sensor from which a particle takes "
                       "Vila's conservative form alone"),
        "axis_ratio_max": (positive, 4.0, "largest axis ratio of the elliptic kernel (paper: 3..5)"),
        "integrator": (choice("rk4", "leapfrog"), "leapfrog", "time stepping: leapfrog "
                       "(kick-drift-kick, one depth solve + force per step) or rk4 (the paper's, four)"),
        "cfl": (positive, 0.5, "CFL number of the time step (0.5 stays stable where a thin front "
                "slams into a wall; 0.7 is accurate on smooth flows; limit 1 leapfrog, 2 rk4)"),
        "depth_tol": (between(1e-16, 0.1), 1e-14, "Newton-Raphson tolerance |R|/h of the depth "
                      "solve"),
        "depth_maxiter": (int_in(1, 1000), 50, "Newton-Raphson iteration limit"),
        "gravity": (between(0.01, 1000.0), 9.81, "gravity [m/s^2] (a bound keeps a typo from a "
                    "run that crawls: Earth 9.81, a centrifuge model up to a few hundred)"),
    },
    "viscosity": {
        "alpha": (between(0.0, 10.0), 1.0, "linear artificial viscosity coefficient (paper: 0.5..2)"),
        "beta": (between(0.0, 10.0), 1.0, "quadratic artificial viscosity beta a^2 on pairs closing "
                 "in faster than the wave speed (a thin fast sheet slamming into a wall); its "
                 "signal speed enters the CFL step (docs/physics.md 4)"),
        "eps": (positive, 0.01, "regularisation of mu_ij"),
        "switch": (choice("off", "compression"), "compression", "viscosity switch: off (alpha everywhere), "
                   "or compression (alpha scaled per particle by its compression rate -div v against "
                   "the kernel's crossing rate c / l: full at bores and fronts, weak in smooth waves)"),
        "switch_scale": (positive, 0.05, "compression switch: s = min(1, max(s_min, l max(-div v, 0) "
                         "/ (c K))), this K"),
        "switch_pair": (positive, 0.5, "compression switch: a pair closing in at a_ij gets at "
                        "least alpha min(1, a_ij / (c K_p)), this K_p (impacts, pairing at walls)"),
        "switch_min": (nonneg, 0.2, "compression switch: the floor s_min of the switch (some "
                       "viscosity everywhere keeps the particle noise down)"),
    },
    "friction": {
        "manning": (between(0.0, 1.0), 0.0, "Manning n [s m^-1/3] everywhere (where neither manning_map nor "
                    "a [friction.zones] zone sets it); 0 turns friction off there"),
        "manning_map": (string, None, "raster of Manning n: ESRI ASCII grid (.asc), or GeoTIFF "
                        "with rasterio; relative to the case file; it must cover the domain; "
                        "n >= 0 where it has data, its NODATA cells take manning. Precedence: "
                        "manning everywhere, the map where it has data, the [friction.zones] on "
                        "top (the last zone listed wins where zones overlap)"),
        "manning_map_sampling": (choice("nearest", "bilinear"), "nearest", "how the map is read "
                                 "at a particle: nearest (the value of the cell holding it: n is "
                                 "a property of a cell) or bilinear (interpolated between the "
                                 "cell centres)"),
        "depth_floor": (positive, 1e-3, "depth floor of the friction term [m]: h in "
                        "g n^2 |v| v / h^(4/3) is at least this (thin sheets are not frozen)"),
        "dry_depth": (positive, None, "shorthand: sets both [particles] wet_depth and [friction] "
                      "depth_floor (where they are not set themselves) [m]"),
    },
    "buildings": {
        "files": (_string_list, None, "building footprint files (2D): paths or glob patterns "
                  "(\"data/houses/*.csv\"), beside the case file; CSV: one polygon of x,y rows "
                  "(a header line allowed); GeoJSON: Polygons / MultiPolygons "
                  "(parsw/footprints.py)"),
        "folder": (string, None, "a folder of footprint files (every .csv, .geojson, .json in "
                   "it), beside the case file"),
        "mode": (choice("solid", "raised"), "solid", "\"solid\": the footprints are obstacles "
                 "(as [obstacles]; overlapping or touching ones united); \"raised\": the DEM "
                 "cells whose centres lie inside a footprint are raised by height (needs [bed] "
                 "dem)"),
        "height": (positive, 3.0, "raised buildings: how far the bed is raised inside the "
                   "footprints [m]"),
    },
    "run": {
        "t_end": (positive, REQUIRED, "simulated time [s]"),
        "max_steps": (int_in(1, 10**12), 10**9, "step limit"),
        "wall_limit": (positive, None, "wall-time limit of the run [s]: at the end of the step "
                       "that reaches it the run writes a checkpoint (output.checkpoint_on_signal) "
                       "and stops with exit 4; default: none"),
        "dt_min": (positive, None, "smallest time step [s] before the run stops as collapsed "
                   "(exit 3, naming the particle); default 1e-4 of the first step"),
    },
    "parallel": {
        "rebalance_every": (int_in(0, 10**9), 0, "steps between strip rebalancings besides those "
                            "after every redistribution; 0: none"),
        "balance": (choice("count", "work"), "work", "what the strips share equally: \"work\", the "
                    "kernel terms of each particle's last depth solve and force sweep (the strips "
                    "move one step after every set-up, restart or redistribution, once the new "
                    "particles' work is known), or \"count\", the particles"),
        "axis": (choice("x", "y", "auto"), "auto", "the axis the ranks' strips are cut along: "
                 "\"x\" (strips side by side in x), \"y\", or \"auto\", the longer extent of the "
                 "wet area at t = 0 (a valley or coast running north-south is cut across its length, "
                 "not its narrow side); always x in 1D; a restart keeps the axis of the run it "
                 "continues"),
    },
    "redistribution": {
        "every": (int_in(0, 10**9), None, "steps between redistributions of the particles on the "
                  "initial lattice over the wet area (MLS remap; parsw/redistribution.py); 0: never; "
                  "default 20 for a 2D dam break, 0 otherwise"),
        "disorder": (nonneg, 0.0, "also redistribute when the cloud's disorder exceeds this: 1 - the "
                     "mean ratio of the smallest to the largest spread of each particle's neighbours "
                     "(0.008 on the lattice; 0.02 is a good threshold); 0: no disorder trigger"),
        "check_every": (int_in(1, 10**9), 10, "steps between disorder checks"),
        "bore_onset": (nonneg, 0.1, "the compression sensor l max(-div v, 0) / c from which "
                       "the remap blends the volume and momentum of a node towards the locally "
                       "conservative shares of the particles around it (a bore: 0.3 - 1; a "
                       "smooth wave below 0.02)"),
        "bore_full": (positive, 0.3, "the sensor from which the remap takes the conservative "
                      "shares alone"),
        "shepard_min": (positive, 0.5, "front detection: a lattice node is wet where the Shepard "
                        "sum of the particles there is at least this"),
    },
    "rain": {
        "rate": (series_value, None, "rain intensity [mm/h] over the whole domain (or the "
                 "polygons): a number, [[t, rate], ...] or a two-column file relative to the case "
                 "file, linear in time (parsw/rain.py); default: no rain"),
        "polygons": (polygon_list, None, "the rain falls only inside these simple polygons "
                     "[[[x, y], ...], ...] [m] (2D); default: the whole domain"),
        "raster": (string, None, "rain intensity per cell [mm/h], constant in time: an ESRI ASCII "
                   "grid (or GeoTIFF) relative to the case file, the holding cell's value, "
                   "NODATA no rain (instead of rate)"),
        "infiltration": (nonneg, 0.0, "infiltration rate [mm/h] taken from the wet ground (the "
                         "particles, never below a film of new_depth) and from the rain held on "
                         "dry ground"),
        "new_depth": (positive, None, "depth [m] of a particle made where the rain held on a dry "
                      "lattice node reaches it (at least [particles] wet_depth, the default)"),
    },
    "measured": {
        "gauges": (string, None, "measured gauge record (columns Time G1 G2 ..., as the NTHMP files) "
                   "relative to the case file: what parsw workprecision scores the gauges against"),
        "shift": (finite, 0.0, "lab time = model time + shift [s]"),
    },
    "output": {
        "snapshot_every": (nonneg, 0.0, "simulated time between particle snapshots (HDF5 + XDMF) "
                           "[s]; 0: only the final state"),
        "checkpoint_every": (nonneg, 0.0, "simulated time between checkpoints [s]; 0: none"),
        "checkpoint_keep": (int_in(1, 1000), 2, "how many of the latest checkpoints are kept"),
        "gauge_every": (nonneg, 0.0, "simulated time between gauge samples [s]; 0: every step"),
        "picture": (boolean, False, "draw depth.png at the end of the run (and "
                    "flood_max_depth.png over a DEM; matplotlib): off unless asked, as it costs "
                    "more than a small run (launch/run asks; `parsw plot OUT/final.h5` draws one "
                    "afterwards)"),
        "flood_map": (boolean, True, "flood maps on a raster: maximum depth, surface elevation, "
                      "speed, depth x speed, and the arrival time"),
        "flood_cell": (nonneg, 0.0, "flood-map raster cell [m]; 0: the DEM's own grid (with its .prj) over a "
                       "DEM, else twice the particle spacing"),
        "arrival_depth": (positive, 0.01, "flood map: the arrival time of a cell is the first time "
                          "its depth exceeds this [m]"),
        "raster_format": (choice("asc", "tif"), "asc", "flood-map rasters: \"asc\" ESRI ASCII grids "
                          "(with the DEM's .prj beside them), \"tif\" GeoTIFF (float32, the DEM's CRS "
                          "inside; needs rasterio)"),
        "progress_every": (positive, 5.0, "wall seconds between progress reports"),
        "checkpoint_on_signal": (boolean, True, "on SIGTERM / SIGINT (and run.wall_limit) write a "
                                 "checkpoint before stopping"),
    },
}

# sections that set up one scene each (parsw/scenes/): only the case's own scene's section is read
SCENE_SECTIONS = tuple(SCENES)
SCHEMA = dict(list(SCHEMA.items())[:2] + [(name, sc.section) for name, sc in SCENES.items()]
              + list(SCHEMA.items())[2:])

# sections whose keys are names chosen by the user: section -> (check, meaning)
FREE_SECTIONS = {
    "gauges": (point, "gauge position [x, y] in 2D, [x] or x in 1D [m]"),
    "sections": (sections.line, "cross section [m] (parsw/sections.py): its discharge "
                 "[m^3/s] over time in sections.csv, positive to the right of the line's "
                 "direction (normal (dy, -dx)), and the volume that crossed it in run.json"),
    "obstacles": (polygon, "solid polygon [[x, y], [x, y], [x, y], ...] (at least 3 vertices, "
                  "2D only) [m]: a building or wall inside the domain"),
    "sources": (source_check, "a discharge into the domain: {center = [x, y] (1D: x), radius = r} "
                "(a disc; 1D: the interval x +- r) or {polygon = [[x, y], ...]}, with discharge = "
                "Q [m^3/s] (1D: m^2/s), a number, [[t, Q], ...] or a file relative to the case "
                "file, and optionally new_depth [m], the depth of the particles it makes on dry "
                "ground (default [particles] wet_depth) (parsw/sources.py)"),
    # a table inside [friction] (raw["friction"]["zones"]), not a section of its own
    "friction.zones": (zone, "a zone of its own Manning n [s m^-1/3] over a simple polygon "
                       "(polygon = [[x, y], ...]) or the polygons of a file (file = \"roads.csv\": "
                       "CSV x,y rows or GeoJSON, beside the case file) "
                       "[[x, y], ...] [m] (2D only; it may overhang the domain): over [friction] "
                       "manning and manning_map; where zones overlap the last one listed wins"),
}


def _section_class(name, keys):
    fields = [(k, object, dataclasses.field(default=None)) for k in keys]
    return dataclasses.make_dataclass(name.capitalize(), fields, frozen=True)


SECTIONS = {name: _section_class(name, keys) for name, keys in SCHEMA.items()}

# the top-level tables a case file may hold
SECTION_NAMES = tuple(SCHEMA) + tuple(s for s in FREE_SECTIONS if "." not in s) + ("boundary",)

# the keys of a [friction.zones] entry: key -> (check, meaning)
ZONE_KEYS = {"n": (nonneg, "the zone's Manning n [s m^-1/3]"),
             "polygon": (polygon, "the zone's outline [m], a simple polygon"),
             "file": (string, "a polygon file beside the case file (CSV x,y rows, or GeoJSON: "
                      "every polygon in it gets n)")}

# the keys of a [sources.<name>] table: key -> (check, meaning)
SOURCE_KEYS = {"center": (point, "the disc's centre [m] ([x, y]; 1D: x)"),
               "radius": (positive, "the disc's radius [m] (1D: half the interval)"),
               "polygon": (polygon, "the source's outline [m], a simple closed polygon (2D)"),
               "discharge": (series_value, "Q [m^3/s] (1D: m^2/s) >= 0: a number, [[t, Q], ...] "
                             "or a file name"),
               "new_depth": (positive, "depth [m] of the particles made on dry ground")}

