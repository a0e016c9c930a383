"""Case files: TOML -> a frozen Case, validated before any work starts.

Every key is declared in SCHEMA with its type, default and check. Unknown sections or keys, wrong
types and impossible values raise CaseError naming the file, the key and what was expected.
"""
import copy
import dataclasses
import math
import os
import tomllib

import numpy as np
from pathlib import Path

from parsw.checks import (REQUIRED, between, boolean, choice, finite, int_in, nonneg, pair, point,
                          polygon, positive, SAFE, beside_case, safe_name, string, table_list,
                          zone)
from parsw.boundaries import BUFFER_KINDS, SIDE_KEYS, SIDE_KINDS
from parsw.rain import polygon_list, series_value
from parsw.sources import source_check
from parsw import needs
from parsw.forms import FORMS
from parsw.kernels.smoothing import KERNEL_IDS
from parsw.scenes import SCENES
from parsw import sections as _sections


class CaseError(ValueError):
    """A case file is wrong; the message names the file, the key and what was expected."""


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
        "shock_onset": (nonneg, 0.02, "hybrid form: the sensor (the larger of the Froude "
                        "number and l max(-div v, 0) / c) below which a particle takes the "
                        "eta-gradient form alone"),
        "shock_full": (positive, 0.1, "hybrid form: the sensor from which a particle takes "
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
    "sections": (_sections.line, "cross section [m] (parsw/sections.py): its discharge "
                 "[m^3/s] over time in sections.csv, positive to the right of the line's "
                 "direction (normal (dy, -dx)), and the volume that crossed it in run.json"),
    "obstacles": (polygon, "solid polygon [[x, y], [x, y], [x, y], ...] (at least 3 vertices, "
                  "2D only) [m]: a building or wall inside the domain"),
    # a table inside [friction] (raw["friction"]["zones"]), not a section of its own
    "sources": (source_check, "a discharge into the domain: {center = [x, y] (1D: x), radius = r} "
                "(a disc; 1D: the interval x +- r) or {polygon = [[x, y], ...]}, with discharge = "
                "Q [m^3/s] (1D: m^2/s), a number, [[t, Q], ...] or a file relative to the case "
                "file, and optionally new_depth [m], the depth of the particles it makes on dry "
                "ground (default [particles] wet_depth) (parsw/sources.py)"),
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


class _CaseMethods:
    """A validated case: one frozen section object per table of the file (the scene sections of
    the other scenes are None), gauges {name: (x, y)}, obstacles {name: ((x, y), ...)} and
    friction_zones {name: (n, ((x, y), ...))} ([friction.zones], in the file's order)."""

    def replace(self, section, **values):
        """A copy with some keys of one section changed (checked like the file). The keys also
        join the case's own tables (`source`), as if written in the file, so that overrides made
        later (with_overrides) start from them."""
        raw = self.as_dict()
        raw[section].update(values)
        source = _merged(self.source, [((section, k), v) for k, v in values.items()])
        return from_dict(raw, self.path, source=source)

    def as_dict(self):
        """The case as TOML-like tables (every key, defaults filled in)."""
        raw = {s: dataclasses.asdict(getattr(self, s)) for s in SCHEMA if getattr(self, s) is not None}
        raw["gauges"] = {k: list(v) for k, v in self.gauges.items()}
        raw["obstacles"] = {k: [list(p) for p in v] for k, v in self.obstacles.items()
                            if k not in self.derived}
        if self.sections:
            raw["sections"] = {k: v[0][0] if self.case.dim == 1 else [list(p) for p in v]
                               for k, v in self.sections.items()}
        if self.boundary:
            raw["boundary"] = {k: dict(v) for k, v in self.boundary.items()}
        if self.sources:
            raw["sources"] = {k: dict(v) for k, v in self.sources.items()}
        if self.friction_zones:
            zones = {}
            for k, (n, v) in self.friction_zones.items():
                if k in self.zone_files:          # the polygons of a file: the file's key
                    name, file = self.zone_files[k]
                    zones[name] = {"n": n, "file": file}
                else:
                    zones[k] = {"n": n, "polygon": [list(p) for p in v]}
            raw["friction"]["zones"] = zones
        return raw


Case = dataclasses.make_dataclass(
    "Case", [("path", str)] + [(name, object) for name in SCHEMA]
    + [("gauges", dict), ("obstacles", dict, dataclasses.field(default_factory=dict)),
       ("boundary", dict, dataclasses.field(default_factory=dict)),
       ("friction_zones", dict, dataclasses.field(default_factory=dict)),
       # read from files: friction zone -> (its name in the case, its file); the united building
       # footprints {name: ((x, y), ...)}; the names of the obstacles the case did not write
       # (solid buildings, NODATA walls)
       ("zone_files", dict, dataclasses.field(default_factory=dict)),
       ("footprints", dict, dataclasses.field(default_factory=dict)),
       ("derived", frozenset, dataclasses.field(default_factory=frozenset)),
       ("sections", dict, dataclasses.field(default_factory=dict)),
       ("sources", dict, dataclasses.field(default_factory=dict)),
       # the tables as the file wrote them (defaults not filled in): --set edits these and the
       # case is validated anew, so an override is the key written in the file
       ("source", object, dataclasses.field(default=None, compare=False, repr=False)),
       # the settings parsw/needs.py chose for keys the file left unset: {"section.key":
       # (value, why)}
       ("chosen", dict, dataclasses.field(default_factory=dict, compare=False, repr=False))],
    bases=(_CaseMethods,), frozen=True)
Case.__doc__ = _CaseMethods.__doc__


def _err(path, where, msg):
    return CaseError(f"{path}: {where}: {msg}")


def from_dict(raw, path="<case>", source=None):
    """Validate a parsed TOML table and build the Case. source: the tables the user wrote, where
    `raw` has defaults filled in (Case.replace); default `raw` itself."""
    if not isinstance(raw, dict):
        raise _err(path, "file", "expected a TOML table")
    source = copy.deepcopy(raw if source is None else source)
    known = list(SCHEMA) + [s for s in FREE_SECTIONS if "." not in s] + ["boundary"]
    for section in raw:
        if section not in known:
            raise _err(path, f"[{section}]", f"unknown section; expected one of {', '.join(known)}")
    zones = {}
    if isinstance(raw.get("friction"), dict) and "zones" in raw["friction"]:
        # [friction.zones] is a table inside [friction]: read apart from its keys
        zones = raw["friction"]["zones"]
        raw = {**raw, "friction": {k: v for k, v in raw["friction"].items() if k != "zones"}}
    values = {}
    scene = raw.get("case", {}).get("scene") if isinstance(raw.get("case"), dict) else None
    for section, keys in SCHEMA.items():
        if section in SCENE_SECTIONS and section != scene:
            if raw.get(section):
                raise _err(path, f"[{section}]", f"this section sets up scene {section!r}; the case's "
                           f"scene is {scene!r} (remove the section or change [case] scene)")
            values[section] = None
            continue
        table = raw.get(section, {})
        if not isinstance(table, dict):
            raise _err(path, f"[{section}]", "expected a table")
        for key in table:
            if key not in keys:
                raise _err(path, f"[{section}] {key}",
                           f"unknown key; expected one of {', '.join(keys)}")
        sec = {}
        for key, (check, default, meaning) in keys.items():
            if key in table and table[key] is not None:
                v = table[key]
                if not check(v):
                    raise _err(path, f"[{section}] {key} = {v!r}",
                               f"expected {check.expected} ({meaning})")
                sec[key] = float(v) if (check in (positive, nonneg, finite)
                                        or getattr(check, "to_float", False)) else \
                    [float(t) for t in v] if check is pair else \
                    ([float(v)] if finite(v) else [float(t) for t in v]) if check is point else v
            elif default is REQUIRED:
                raise _err(path, f"[{section}] {key}", f"missing; expected {check.expected} ({meaning})")
            else:
                sec[key] = default
        values[section] = SECTIONS[section](**sec)
    chosen = _resolve_defaults(values, raw)
    values["gauges"] = _gauges(raw.get("gauges", {}), path, values["case"].dim)
    values["obstacles"] = _obstacles(raw.get("obstacles", {}), path, values["case"].dim)
    values["sections"] = _section_lines(raw.get("sections", {}), path, values["case"].dim)
    values["boundary"] = _boundary(raw.get("boundary", {}), path, values)
    values["sources"] = _sources(raw.get("sources", {}), path, values["case"].dim)
    values["friction_zones"], values["zone_files"] = _friction_zones(zones, path,
                                                                     values["case"].dim)
    _derived_obstacles(values, path)
    if values["case"].name is None:         # the file's name, made safe for a folder name
        stem = "".join(ch if ch in SAFE else "_" for ch in Path(path).stem).lstrip(".-") or "case"
        values["case"] = dataclasses.replace(values["case"], name=stem[:64])
    case = Case(path=str(path), source=source, chosen=chosen, **values)
    _check_consistency(case)
    return case


def _set(values, section, **keys):
    values[section] = dataclasses.replace(values[section], **keys)


def _resolve_defaults(values, raw):
    """Keys whose default depends on others: the shorthand friction.dry_depth, the scene's own
    defaults (scenes/<scene>.defaults), the dimension's."""
    fr = values["friction"]
    if fr.dry_depth is not None:
        # the shorthand sets both thresholds where the file did not set them itself
        if raw.get("particles", {}).get("wet_depth") is None:
            _set(values, "particles", wet_depth=fr.dry_depth)
        if raw.get("friction", {}).get("depth_floor") is None:
            _set(values, "friction", depth_floor=fr.dry_depth)
    d = values["domain"]
    if values["case"].dim == 2:
        _set(values, "domain", y_lo=d.y_lo or d.y_sides, y_hi=d.y_hi or d.y_sides)
    scene = SCENES[values["case"].scene]
    proto = _Proto(values)
    for key, value in scene.defaults(proto).items():
        section, name = key.split(".")
        if getattr(values[section], name) is None:
            _set(values, section, **{name: value})
    chosen = {}
    for section, name, value, why in needs.choose(values, raw):
        if getattr(values[section], name) is None:
            _set(values, section, **{name: value})
            chosen[f"{section}.{name}"] = (value, why)
    if values["particles"].hsml_max_factor is None:
        _set(values, "particles", hsml_max_factor=200.0 if values["case"].dim == 1 else 20.0)
    return chosen


class _Proto:
    """The sections read so far, as attributes (what a scene's defaults() reads)."""

    def __init__(self, values):
        self.__dict__.update(values)


def _gauges(table, path, dim):
    if not isinstance(table, dict):
        raise _err(path, "[gauges]", "expected a table of name = [x, y]")
    check, meaning = FREE_SECTIONS["gauges"]
    out = {}
    for name, v in table.items():
        if not check(v) or (dim == 2 and not (isinstance(v, list) and len(v) == 2)):
            raise _err(path, f"[gauges] {name} = {v!r}", f"expected {check.expected} ({meaning})")
        v = [float(v)] if finite(v) else [float(t) for t in v]
        out[name] = (v[0], v[1] if len(v) == 2 else 0.0)
    return out


def _section_lines(table, path, dim):
    """{name: ((x, y), ...)} of [sections] (in 1D each a single point (x, 0))."""
    if not isinstance(table, dict):
        raise _err(path, "[sections]", f"expected a table of name = {_sections.line.expected}")
    out = {}
    for name, v in table.items():
        problem, pts = _sections.line_problem(v, dim)
        if problem:
            raise _err(path, f"[sections] {name} = {v!r}", problem)
        out[name] = pts
    return out


def _obstacles(table, path, dim):
    if not isinstance(table, dict):
        raise _err(path, "[obstacles]", "expected a table of name = [[x, y], [x, y], [x, y], ...]")
    check, meaning = FREE_SECTIONS["obstacles"]
    out = {}
    for name, v in table.items():
        if dim != 2:
            raise _err(path, f"[obstacles] {name}", "obstacles need a 2D case (dim = 2)")
        if not check(v):
            raise _err(path, f"[obstacles] {name} = {v!r}", f"expected {check.expected} ({meaning})")
        out[name] = _simple_polygon(v, path, f"[obstacles] {name} = {v!r}")
    return out


def _simple_polygon(v, path, where):
    """The vertices ((x, y), ...) of a checked polygon list v that is simple (no two edges cross)
    and has an area."""
    pts = tuple((float(a), float(b)) for a, b in v)
    cross = _crossing(pts)
    if cross is not None:
        raise _err(path, where, f"edges {cross[0]} and {cross[1]} cross; expected a simple "
                   "polygon (no self-intersection)")
    if _area(pts) <= 0.0:
        raise _err(path, where, "expected a polygon with an area (the vertices are collinear)")
    return pts


def _area(pts):
    """Area of polygon pts (shoelace; either orientation)."""
    n = len(pts)
    return 0.5 * abs(sum(pts[i][0] * pts[i - 1][1] - pts[i - 1][0] * pts[i][1] for i in range(n)))


# the keys of a [friction.zones] entry: key -> (check, meaning)
ZONE_KEYS = {"n": (nonneg, "the zone's Manning n [s m^-1/3]"),
             "polygon": (polygon, "the zone's outline [m], a simple polygon"),
             "file": (string, "a polygon file beside the case file (CSV x,y rows, or GeoJSON: "
                      "every polygon in it gets n)")}


def _friction_zones(table, path, dim):
    """({name: (n, ((x, y), ...))} of [friction.zones] name = {n = ..., polygon = [[x, y], ...]}
    or {n = ..., file = "..."} (a file of k > 1 polygons gives the zones name[0] .. name[k-1]),
    {zone: (name, file)} of the zones read from files)."""
    if not isinstance(table, dict):
        raise _err(path, "[friction.zones]", "expected a table of name = {n = ..., polygon = "
                   "[[x, y], [x, y], [x, y], ...]} or {n = ..., file = \"zone.csv\"}")
    check, meaning = FREE_SECTIONS["friction.zones"]
    out, files = {}, {}
    for name, v in table.items():
        where = f"[friction.zones] {name}"
        if dim != 2:
            raise _err(path, where, "friction zones need a 2D case (dim = 2); a 1D case can "
                       "take [friction] manning_map")
        if not isinstance(v, dict):
            raise _err(path, f"{where} = {v!r}", f"expected {check.expected} ({meaning})")
        for key in v:
            if key not in ZONE_KEYS:
                raise _err(path, f"{where}.{key}", f"unknown key of a zone; expected "
                           f"{', '.join(ZONE_KEYS)}")
        if ("polygon" in v) == ("file" in v):
            raise _err(path, where, "expected one of polygon = [[x, y], ...] or file = "
                       "\"zone.csv\" (CSV x,y rows, or GeoJSON)")
        for key, (kcheck, kmeaning) in ZONE_KEYS.items():
            if key not in v and key != "n":
                continue
            if key not in v:
                raise _err(path, f"{where}.{key}", f"missing; expected {kcheck.expected} "
                           f"({kmeaning})")
            if not kcheck(v[key]):
                raise _err(path, f"{where}.{key} = {v[key]!r}", f"expected {kcheck.expected} "
                           f"({kmeaning})")
        if "polygon" in v:
            out[name] = (float(v["n"]), _simple_polygon(v["polygon"], path,
                                                        f"{where}.polygon = {v['polygon']!r}"))
            continue
        from parsw.footprints import FootprintError, read_polygons
        try:
            polys = read_polygons(beside_case(path, v["file"]))
        except FootprintError as e:
            raise _err(path, f"{where}.file = {v['file']!r}", str(e)) from None
        for k, poly in enumerate(polys):
            zone_name = name if len(polys) == 1 else f"{name}[{k}]"
            out[zone_name] = (float(v["n"]), tuple((float(a), float(b)) for a, b in poly))
            files[zone_name] = (name, v["file"])
    return out, files


def _footprint_files(b, path):
    """The footprint files of [buildings] (files patterns, and a folder's polygon files)."""
    from parsw.footprints import files_of, folder_files
    out = []
    if b.files:
        out += files_of(Path(path).parent, b.files)
    if b.folder:
        for f in folder_files(beside_case(path, b.folder)):
            if f not in out:
                out.append(f)
    return out


def _derived_obstacles(values, path):
    """The obstacles a case does not write itself, joined to values["obstacles"] (their names in
    values["derived"]): the united building footprints of [buildings] (solid; all of them in
    values["footprints"]) and the NODATA cells of the DEM ([bed] nodata = "wall")."""
    import numpy as np
    from parsw.footprints import FootprintError, read_polygons, union
    dim = values["case"].dim
    b = values["buildings"]
    d = values["domain"]
    box = None
    if dim == 2 and d.y is not None:
        box = (d.x[0], d.x[1], d.y[0], d.y[1])
    extra, footprints = {}, {}
    if b.files or b.folder:
        where = "[buildings] " + (f"files = {b.files!r}" if b.files else
                                  f"folder = {b.folder!r}")
        if dim != 2:
            raise _err(path, where, "buildings need a 2D case (dim = 2)")
        if b.mode == "raised" and not values["bed"].dem:
            raise _err(path, '[buildings] mode = "raised"', "raised buildings raise the DEM's "
                       "cells; expected a [bed] dem (or mode = \"solid\")")
        try:
            names, polys = [], []
            for f in _footprint_files(b, path):
                got = read_polygons(f)
                for k, v in enumerate(got):
                    names.append(Path(f).stem + (f"[{k}]" if len(got) > 1 else ""))
                    polys.append(v)
        except FootprintError as e:
            raise _err(path, where, str(e)) from None
        if box is not None:
            inside = [k for k, v in enumerate(polys)
                      if v[:, 0].max() > box[0] and v[:, 0].min() < box[1]
                      and v[:, 1].max() > box[2] and v[:, 1].min() < box[3]]
            if not inside:
                raise _err(path, where, f"all {len(polys)} footprints lie outside the domain x "
                           f"{d.x}, y {d.y}; expected footprints in the domain's coordinates")
            names, polys = [names[k] for k in inside], [polys[k] for k in inside]
        for v, members in union(polys):
            name = "buildings:" + names[members[0]] if members else "buildings:"
            if len(members) > 1:
                name += f"+{len(members) - 1}"
            while name in footprints:
                name += "'"
            footprints[name] = tuple((float(x), float(y)) for x, y in v)
        if b.mode == "solid":
            extra.update(footprints)
    bed = values["bed"]
    if bed.dem:
        from parsw.bathymetry import BedError, check_dem, nodata_walls
        try:
            _, nodata = check_dem(beside_case(path, bed.dem))   # read through once, in bands
        except BedError as e:
            raise _err(path, f"[bed] dem = {bed.dem!r}", str(e)) from None
        from parsw.bathymetry import nodata_everywhere
        if nodata is not None and nodata_everywhere(nodata, box or (d.x[0], d.x[1], None, None)):
            raise _err(path, f"[bed] dem = {bed.dem!r}", "the DEM's NODATA cells cover the whole "
                       "domain (every cell centre in it); expected data over part of it at least")
        if nodata is not None and bed.nodata == "wall":
            if dim != 2:
                raise _err(path, f"[bed] dem = {bed.dem!r}", f"the DEM has {nodata.count} NODATA "
                           "cells, and a 1D case cannot wall them off; expected [bed] nodata = "
                           "\"fill\" (or a DEM without NODATA)")
            if box is not None:
                walls = nodata_walls(nodata, box)
                for k, v in enumerate(walls):
                    extra[f"nodata:{k}"] = tuple((float(x), float(y)) for x, y in v)
                if walls:
                    from parsw.obstacles import Obstacles
                    n = 300
                    gx = box[0] + (np.arange(n) + 0.5) * (box[1] - box[0]) / n
                    gy = box[2] + (np.arange(n) + 0.5) * (box[3] - box[2]) / n
                    X, Y = np.meshgrid(gx, gy, indexing="ij")
                    walled = Obstacles({k: v for k, v in extra.items() if k.startswith("nodata:")})
                    if not walled.clear(X.ravel(), Y.ravel(), 0.0).any():
                        raise _err(path, f"[bed] dem = {bed.dem!r}", "the DEM's NODATA cells "
                                   "cover the whole domain; expected data over part of it at least")
    values["footprints"] = footprints
    values["derived"] = frozenset(extra)
    values["obstacles"] = {**values["obstacles"], **extra}


# the keys of a [sources.<name>] table: key -> (check, meaning)
SOURCE_KEYS = {"center": (point, "the disc's centre [m] ([x, y]; 1D: x)"),
               "radius": (positive, "the disc's radius [m] (1D: half the interval)"),
               "polygon": (polygon, "the source's outline [m], a simple closed polygon (2D)"),
               "discharge": (series_value, "Q [m^3/s] (1D: m^2/s) >= 0: a number, [[t, Q], ...] "
                             "or a file name"),
               "new_depth": (positive, "depth [m] of the particles made on dry ground")}


def _sources(table, path, dim):
    """{name: {center: [x, y], radius} or {polygon: [[x, y], ...]}, with discharge (the raw
    value; read in _check_sources) and new_depth} of the [sources.<name>] tables."""
    if not isinstance(table, dict):
        raise _err(path, "[sources]", f"expected tables [sources.<name>]: {source_check.expected}")
    out = {}
    for name, v in table.items():
        where = f"[sources.{name}]"
        if not isinstance(v, dict):
            raise _err(path, f"{where} = {v!r}", f"expected {source_check.expected}")
        for key in v:
            if key not in SOURCE_KEYS:
                raise _err(path, f"{where} {key}", f"unknown key of a source; expected one of "
                           f"{', '.join(SOURCE_KEYS)}")
        for key, value in v.items():
            check, meaning = SOURCE_KEYS[key]
            if not check(value):
                expected = check.expected if key != "radius" else "a radius > 0"
                raise _err(path, f"{where} {key} = {value!r}", f"expected {expected} ({meaning})")
        if "discharge" not in v:
            raise _err(path, f"{where} discharge", f"missing; expected "
                       f"{SOURCE_KEYS['discharge'][1]}")
        disc = "center" in v or "radius" in v
        if disc == ("polygon" in v):
            raise _err(path, where, "expected either center and radius (a disc) or polygon")
        spec = {"discharge": v["discharge"]}
        if "new_depth" in v:
            spec["new_depth"] = float(v["new_depth"])
        if disc:
            for key in ("center", "radius"):
                if key not in v:
                    raise _err(path, f"{where} {key}", f"missing; expected {SOURCE_KEYS[key][1]}")
            c = [float(v["center"])] if finite(v["center"]) else [float(t) for t in v["center"]]
            if len(c) != dim:
                raise _err(path, f"{where} center = {v['center']!r}",
                           "expected [x, y] (2D)" if dim == 2 else "expected x (1D)")
            spec["center"] = [c[0], c[1]] if dim == 2 else c[0]
            spec["radius"] = float(v["radius"])
        else:
            if dim != 2:
                raise _err(path, f"{where} polygon", "a polygon source needs a 2D case (dim = 2); "
                           "a 1D source is center = x, radius = r")
            pts = [[float(a), float(b)] for a, b in v["polygon"]]
            if len(pts) > 3 and pts[0] == pts[-1]:
                pts = pts[:-1]            # closed by repeating the first vertex
            if len({tuple(q) for q in pts}) < 3:
                raise _err(path, f"{where} polygon = {v['polygon']!r}", "expected a closed "
                           "polygon of at least 3 distinct vertices")
            spec["polygon"] = [list(q) for q in _simple_polygon(pts, path,
                                                               f"{where} polygon = {v['polygon']!r}")]
        out[name] = spec
    return out


def _check_sources(c):
    """Sources inside the domain, over lattice nodes, with a discharge >= 0 over the run."""
    from parsw.series import SeriesError, check_covers, read_series
    from parsw.sources import NODES_MIN, area_of, in_area, zone_nodes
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


def _boundary(table, path, values):
    """The [boundary.<side>] tables: one per buffer side (inflow, stage, wave, outflow), with the
    keys of its kind (boundaries.SIDE_KEYS); the raw values (series are read and checked in
    _check_sides)."""
    if not isinstance(table, dict):
        raise _err(path, "[boundary]", "expected tables [boundary.x_lo], [boundary.x_hi], ...")
    d = values["domain"]
    dim = values["case"].dim
    names = ("x_lo", "x_hi") + (("y_lo", "y_hi") if dim == 2 else ())
    out = {}
    for name, sub in table.items():
        if name not in names:
            raise _err(path, f"[boundary.{name}]", f"unknown side; expected one of {', '.join(names)}")
        kind = getattr(d, name)
        if kind not in BUFFER_KINDS:
            raise _err(path, f"[boundary.{name}]", f"the side is a {kind} (no values); expected "
                       f"[domain] {name} = one of {', '.join(BUFFER_KINDS)} for a table here")
        if not isinstance(sub, dict):
            raise _err(path, f"[boundary.{name}]", "expected a table")
        keys = SIDE_KEYS[kind]
        for key in sub:
            if key not in keys:
                raise _err(path, f"[boundary.{name}] {key}", f"unknown key for a {kind} side; "
                           f"expected one of {', '.join(keys)}")
        out[name] = dict(sub)
    for name in names:
        kind = getattr(d, name)
        if kind in BUFFER_KINDS:
            for key, (required, _, meaning) in SIDE_KEYS[kind].items():
                if required and key not in out.get(name, {}):
                    raise _err(path, f"[boundary.{name}] {key}", f"missing; a {kind} side needs "
                               f"it ({meaning})")
    return out


def _check_parallel(c):
    """Strips a case can be cut into."""
    if c.case.dim == 1 and c.parallel.axis == "y":
        raise _err(c.path, "[parallel] axis = 'y'",
                   "\"x\" or \"auto\" (a 1D channel is cut along x)")


def _check_sides(c):
    """Side kinds that fit together, and buffer-side values that can be used over the run."""
    from parsw.series import SeriesError, check_covers, read_series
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
    from parsw.boundaries import sample_times
    from parsw.series import read_series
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
    from parsw.boundaries import blocking
    names, blocked = blocking(c, name)
    if blocked.all():
        raise _err(c.path, f"[obstacles] {', '.join(names)}",
                   f"the obstacle covers the whole inflow side [domain] {name} (within a "
                   f"quarter spacing): its discharge has nowhere to enter; expected at least "
                   f"part of the side open")


def _check_consistency(c):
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
    _check_sides(c)
    _check_parallel(c)
    SCENES[c.case.scene].check(c, lambda where, msg: _err(p, where, msg))
    from parsw.bathymetry import BedError, check_dem, check_shape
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
    _check_sources(c)
    from parsw.rain import check_rain
    check_rain(c, lambda where, msg: _err(p, where, msg))
    for k, poly in enumerate(c.rain.polygons or []):
        _simple_polygon(poly, p, f"[rain] polygons[{k}]")
    _check_names(c)
    _check_size(c)
    _check_output_counts(c)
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
    from parsw.integrator import INTEGRATORS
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
    from parsw.friction import FrictionMapError, check_manning_map, map_path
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
            from parsw.io.raster import RasterError, crs_conflict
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
        reach[zone] = reach.get(zone, False) or _area(_clip_to_box(pts, x0, x1, y0, y1)) > 0.0
    for (name, file), ok in reach.items():
        if not ok:
            raise _err(c.path, f"[friction.zones] {name}" + (f".file = {file!r}" if file else ""),
                       f"the zone lies outside the domain x {c.domain.x}, y {c.domain.y}; "
                       "expected one that reaches into it (it may overhang the sides)")


def _clip_to_box(pts, x0, x1, y0, y1):
    """Polygon pts clipped to the box [x0, x1] x [y0, y1] (Sutherland-Hodgman: one half-plane
    after the other; for a concave polygon the result may hold zero-width bridges, its area is
    that of the overlap)."""
    planes = [(lambda p: p[0] - x0, 0, x0), (lambda p: x1 - p[0], 0, x1),
              (lambda p: p[1] - y0, 1, y0), (lambda p: y1 - p[1], 1, y1)]
    out = list(pts)
    for inside, axis, value in planes:
        src, out = out, []
        for k, q in enumerate(src):
            p = src[k - 1]
            dp, dq = inside(p), inside(q)
            if (dp >= 0) != (dq >= 0):              # the edge p -> q crosses the line
                t = dp / (dp - dq)
                cut = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]
                cut[axis] = value
                out.append(tuple(cut))
            if dq >= 0:
                out.append(q)
        if not out:
            break
    return out


def _segments_cross(a, b, c, d):
    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    return (orient(a, b, c) * orient(a, b, d) < 0) and (orient(c, d, a) * orient(c, d, b) < 0)


def _crossing(pts):
    """(i, j) of two edges of polygon pts that cross, or None (a simple polygon)."""
    n = len(pts)
    edges = [(pts[k], pts[(k + 1) % n]) for k in range(n)]
    for i in range(n):
        for j in range(i + 2, n):
            if not (i == 0 and j == n - 1) and _segments_cross(*edges[i], *edges[j]):
                return i, j
    return None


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
        n = len(pts)
        xs, ys = [q[0] for q in pts], [q[1] for q in pts]
        if max(xs) <= x0 or min(xs) >= x1 or max(ys) <= y0 or min(ys) >= y1:
            raise _err(c.path, where, f"the obstacle lies entirely outside the domain x "
                       f"{c.domain.x}, y {c.domain.y}; expected one that reaches into it (it may "
                       "overhang the sides)")
    # room for water: some points of a grid over the domain (at most 300 x 300) are clear
    import numpy as np
    from parsw.obstacles import obstacles_of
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
            import rasterio  # noqa: F401
        except ImportError:
            raise _err(c.path, '[output] raster_format = "tif"', "GeoTIFF flood maps need "
                       "rasterio, which is not importable (pip install rasterio, or parsw[geo]); "
                       'or set raster_format = "asc" (ESRI ASCII grids)') from None


def _check_names(c):
    for name in c.sections:
        if not safe_name(name):
            raise _err(c.path, f"[sections] {name!r}", f"expected a name of {safe_name.expected} "
                       "(it becomes a CSV column)")
    problem = _sections.case_problem(c)
    if problem:
        raise _err(c.path, *problem)
    for name in c.gauges:
        if not safe_name(name):
            raise _err(c.path, f"[gauges] {name!r}", f"expected a name of {safe_name.expected} "
                       "(it becomes a CSV column and an HDF5 group)")


# memory of a run, per lattice node at set-up and per particle while running (`parsw bench`:
# about 430 B per particle; the lattice arrays of the set-up, about 100 B per node)
BYTES_PER_PARTICLE = 450
BYTES_PER_NODE = 100


def lattice_nodes(c):
    """Nodes of the initial lattice over the whole domain (the set-up builds them all)."""
    dx = c.particles.spacing
    x0, x1 = c.domain.x
    n = math.floor((x1 - x0) / dx + 1e-9)
    if c.case.dim == 2:
        y0, y1 = c.domain.y
        n *= max(round((y1 - y0) / dx), 1)
    return n


def _available_memory():
    """Bytes of memory available on this node (MemAvailable), or None where unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def launch_ranks(env=None):
    """(ranks in the job, ranks on this node) from the launcher's environment (Open MPI, MPICH /
    Intel MPI, SLURM), without MPI itself; (1, 1) outside a launcher."""
    env = os.environ if env is None else env

    def first(*names):
        for k in names:
            try:
                v = int(env[k])
            except (KeyError, ValueError):
                continue
            if v > 0:
                return v
        return None
    world = first("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE", "SLURM_NTASKS") or 1
    local = first("OMPI_COMM_WORLD_LOCAL_SIZE", "MPI_LOCALNRANKS", "SLURM_NTASKS_PER_NODE")
    return world, min(local or world, world)


def flood_cells(c):
    """Cells of the case's flood-map raster (0 without one), from the headers only."""
    if not c.output.flood_map:
        return 0
    from parsw.floodmap import grid_shape
    nx, ny, _ = grid_shape(c)
    return nx * ny


def flood_bytes_per_cell():
    """Bytes a rank holds per flood-map cell: every layer kept, the wet duration, the step's
    wet marks."""
    from parsw.floodmap import MAXIMA
    return 8 * (len(MAXIMA) + 2) + 1


def memory_need(c):
    """(bytes the whole set-up needs, its parts {what: bytes}): the initial lattice and its
    particles, and the flood-map raster (held in strips: the ranks share it)."""
    parts = {"lattice": lattice_nodes(c) * (BYTES_PER_NODE + BYTES_PER_PARTICLE),
             "flood map": flood_cells(c) * flood_bytes_per_cell()}
    return sum(parts.values()), parts


def _check_size(c):
    """Refuse a case whose set-up cannot fit in this node's memory (before allocating it): the
    initial lattice and the flood-map raster. Each rank sets up its own strip
    (parallel/initial.py) and holds its share of the raster, so this node needs its ranks' share
    of the whole: (ranks on this node) / (ranks in the job)."""
    world, local = launch_ranks()
    total, parts = memory_need(c)
    need = total * local / world
    avail = _available_memory()
    if avail is None or need <= avail:
        return
    share = f" ({local} of the job's {world} ranks on this node)" if world > 1 else ""
    what = ", ".join(f"{k} {v / 1e9:.3g} GB" for k, v in parts.items() if v)
    if parts["flood map"] > parts["lattice"]:
        nx_ny = flood_cells(c)
        cell = c.output.flood_cell or "the DEM's"
        raise _err(c.path, f"[output] flood_cell = {c.output.flood_cell:g}",
                   f"the flood map has {nx_ny:.3g} cells ({cell} m cells over the domain): "
                   f"about {need / 1e9:.3g} GB to set up on this node{share} ({what}), and "
                   f"{avail / 1e9:.3g} GB are available here; expected a coarser "
                   "output.flood_cell (or output.flood_map = false)")
    dx = c.particles.spacing
    fit = dx * math.sqrt(need / avail) if c.case.dim == 2 else dx * need / avail
    raise _err(c.path, f"[particles] spacing = {dx:g}", f"the initial lattice has "
               f"{lattice_nodes(c):.3g} nodes, about {need / 1e9:.3g} GB to set up on this "
               f"node{share} ({what}), and {avail / 1e9:.3g} GB are available here; expected a "
               f"spacing of at least {fit:.3g} m (or a smaller domain, or more nodes)")


MAX_OUTPUT_FILES = 100_000     # snapshots (or checkpoints written) in one run


def _check_output_counts(c):
    """An output interval that would write more than MAX_OUTPUT_FILES files over the run (a
    typo such as 1e-9 writes one per step until the disk fills) is refused."""
    for key in ("snapshot_every", "checkpoint_every"):
        every = getattr(c.output, key)
        if every > 0 and c.run.t_end / every > MAX_OUTPUT_FILES:
            raise _err(c.path, f"[output] {key} = {every:g}",
                       f"{c.run.t_end / every:.3g} files over [run] t_end = {c.run.t_end:g} s; "
                       f"expected at most {MAX_OUTPUT_FILES} (an interval of at least "
                       f"{c.run.t_end / MAX_OUTPUT_FILES:.3g} s), or 0 for none")


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return repr(int(v))
    if isinstance(v, (float, np.floating)):   # a plain number, also for a numpy scalar
        return repr(float(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(t) for t in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k if k.isidentifier() else _toml_value(k)} = {_toml_value(t)}"
                               for k, t in v.items()) + "}"
    raise TypeError(f"cannot write {v!r} as TOML")


def to_toml(case):
    """The effective case (every key, defaults and overrides included) as TOML text that
    from_dict reads back to an equal case."""
    def key(k):
        return k if k.isidentifier() else _toml_value(k)

    lines = []
    for section, table in case.as_dict().items():
        items = [(k, v) for k, v in table.items() if v is not None]
        if not items:
            continue
        lines.append(f"[{section}]")
        # a table inside a section ([friction.zones]) follows the section's keys as [section.key]
        lines += [f"{key(k)} = {_toml_value(v)}" for k, v in items if not isinstance(v, dict)]
        lines.append("")
        for k, sub in items:
            if isinstance(sub, dict):
                lines.append(f"[{section}.{key(k)}]")
                lines += [f"{key(name)} = {_toml_value(v)}" for name, v in sub.items()]
                lines.append("")
    return "\n".join(lines)


def _value(text):
    """A --set value as TOML reads it (numbers, booleans, strings, arrays, inline tables); a bare
    word that is not TOML is taken as a string."""
    text = text.strip()
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text.strip('"')


def _merged(source, items):
    """A deep copy of the tables `source` with ((table, ..., key), value) items set (tables
    made where missing)."""
    out = copy.deepcopy(source) if source is not None else {}
    for path, value in items:
        t = out
        for name in path[:-1]:
            if not isinstance(t.get(name), dict):
                t[name] = {}
            t = t[name]
        t[path[-1]] = value
    return out


def with_overrides(case, overrides):
    """The case with `section.key=value` overrides (command line --set; a table inside a section
    as `boundary.x_lo.discharge=...`, `friction.zones.road.n=...`): each is the key written into
    the file's tables, and the case is validated once with all of them, so their order does not
    matter and a key whose effect reaches others (friction.dry_depth) acts as in the file."""
    overrides = list(overrides)
    if not overrides:
        return case
    known = list(SCHEMA) + [s for s in FREE_SECTIONS if "." not in s] + ["boundary"]
    items = []
    for kv in overrides:
        if "=" not in kv or "." not in kv.split("=", 1)[0]:
            raise CaseError(f"--set {kv}: expected section.key=value (e.g. particles.spacing=5)")
        key, value = kv.split("=", 1)
        path = tuple(t.strip() for t in key.strip().split("."))
        if path[0] not in known:
            raise CaseError(f"--set {kv}: unknown section [{path[0]}]; expected one of "
                            f"{', '.join(known)}")
        if not all(path):
            raise CaseError(f"--set {kv}: expected section.key=value (e.g. particles.spacing=5)")
        items.append((path, _value(value)))
    source = case.source if case.source is not None else case.as_dict()
    try:
        return from_dict(_merged(source, items), case.path)
    except CaseError as e:
        raise CaseError(f"{e} (with --set {' '.join(overrides)})") from None


CASE_FILE_MAX = 16 * 2**20      # bytes: a case file is a page of text; larger is not one


def _file_kind(mode):
    import stat
    for test, kind in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return kind
    return "not a file"


def load(path):
    """Read and validate a case file: a regular file (a FIFO or a device such as /dev/zero is
    refused before it is opened: reading one may block or never end) of at most CASE_FILE_MAX
    bytes."""
    import os
    import stat
    path = Path(path)
    try:
        st = os.stat(path)
        if not stat.S_ISREG(st.st_mode):
            raise CaseError(f"{path}: not a regular file ({_file_kind(st.st_mode)}); expected a "
                            "case file (TOML)")
        if st.st_size > CASE_FILE_MAX:
            raise CaseError(f"{path}: {st.st_size / 2**20:.3g} MB; expected a case file (TOML) of "
                            f"at most {CASE_FILE_MAX // 2**20} MB")
        # opened without blocking (a FIFO put at the name after the check), read to the limit
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise CaseError(f"{path}: not a regular file; expected a case file (TOML)")
            data = f.read(CASE_FILE_MAX + 1)
    except FileNotFoundError:
        raise CaseError(f"{path}: cannot read the case file (no such file)") from None
    except OSError as e:
        raise CaseError(f"{path}: cannot read the case file ({e.strerror})") from None
    if len(data) > CASE_FILE_MAX:
        raise CaseError(f"{path}: larger than {CASE_FILE_MAX // 2**20} MB; expected a case file "
                        "(TOML)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise CaseError(f"{path}: not a text file (byte {e.start} is not UTF-8); expected a case "
                        "file (TOML)") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise CaseError(f"{path}: not valid TOML: {e}") from None
    return from_dict(raw, str(path))
