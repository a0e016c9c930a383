"""The tables of a case whose entries the user names, read into the case's records: [gauges],
[sections], [obstacles], [friction.zones], [sources.<name>] and the buffer sides'
[boundary.<side>] (each entry checked against its keys: parsw/schema.py), and the obstacles a
case does not write itself (the united building footprints of [buildings], the walls round a
DEM's NODATA cells). Every problem raises CaseError naming the file and the entry."""
from pathlib import Path

import numpy as np

from parsw import sections
from parsw.bathymetry import BedError, check_dem, nodata_everywhere, nodata_walls
from parsw.boundaries import BUFFER_KINDS, SIDE_KEYS
from parsw.checks import beside_case, finite
from parsw.checks import case_error as _err
from parsw.footprints import FootprintError, files_of, folder_files, read_polygons, union
from parsw.obstacles import Obstacles
from parsw.polygons import area, crossing
from parsw.schema import FREE_SECTIONS, SOURCE_KEYS, ZONE_KEYS
from parsw.sources import source_check


def read_gauges(table, path, dim):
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


def read_sections(table, path, dim):
    """{name: ((x, y), ...)} of [sections] (in 1D each a single point (x, 0))."""
    if not isinstance(table, dict):
        raise _err(path, "[sections]", f"expected a table of name = {sections.line.expected}")
    out = {}
    for name, v in table.items():
        problem, pts = sections.line_problem(v, dim)
        if problem:
            raise _err(path, f"[sections] {name} = {v!r}", problem)
        out[name] = pts
    return out


def read_obstacles(table, path, dim):
    if not isinstance(table, dict):
        raise _err(path, "[obstacles]", "expected a table of name = [[x, y], [x, y], [x, y], ...]")
    check, meaning = FREE_SECTIONS["obstacles"]
    out = {}
    for name, v in table.items():
        if dim != 2:
            raise _err(path, f"[obstacles] {name}", "obstacles need a 2D case (dim = 2)")
        if not check(v):
            raise _err(path, f"[obstacles] {name} = {v!r}", f"expected {check.expected} ({meaning})")
        out[name] = simple_polygon(v, path, f"[obstacles] {name} = {v!r}")
    return out


def simple_polygon(v, path, where):
    """The vertices ((x, y), ...) of a checked polygon list v that is simple (no two edges cross)
    and has an area."""
    pts = tuple((float(a), float(b)) for a, b in v)
    cross = crossing(pts)
    if cross is not None:
        raise _err(path, where, f"edges {cross[0]} and {cross[1]} cross; expected a simple "
                   "polygon (no self-intersection)")
    if area(pts) <= 0.0:
        raise _err(path, where, "expected a polygon with an area (the vertices are collinear)")
    return pts


def read_friction_zones(table, path, dim):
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
            out[name] = (float(v["n"]), simple_polygon(v["polygon"], path,
                                                        f"{where}.polygon = {v['polygon']!r}"))
            continue
        try:
            polys = read_polygons(beside_case(path, v["file"]))
        except FootprintError as e:
            raise _err(path, f"{where}.file = {v['file']!r}", str(e)) from None
        for k, poly in enumerate(polys):
            zone_name = name if len(polys) == 1 else f"{name}[{k}]"
            out[zone_name] = (float(v["n"]), tuple((float(a), float(b)) for a, b in poly))
            files[zone_name] = (name, v["file"])
    return out, files


def footprint_files(b, path):
    """The footprint files of [buildings] (files patterns, and a folder's polygon files)."""
    out = []
    if b.files:
        out += files_of(Path(path).parent, b.files)
    if b.folder:
        for f in folder_files(beside_case(path, b.folder)):
            if f not in out:
                out.append(f)
    return out


def derived_obstacles(values, path):
    """The obstacles a case does not write itself, joined to values["obstacles"] (their names in
    values["derived"]): the united building footprints of [buildings] (solid; all of them in
    values["footprints"]) and the NODATA cells of the DEM ([bed] nodata = "wall")."""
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
            for f in footprint_files(b, path):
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
        try:
            _, nodata = check_dem(beside_case(path, bed.dem))   # read through once, in bands
        except BedError as e:
            raise _err(path, f"[bed] dem = {bed.dem!r}", str(e)) from None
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


def read_sources(table, path, dim):
    """{name: {center: [x, y], radius} or {polygon: [[x, y], ...]}, with discharge (the raw
    value; read in consistency.check_sources) and new_depth} of the [sources.<name>] tables."""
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
            spec["polygon"] = [list(q) for q in simple_polygon(pts, path,
                                                               f"{where} polygon = {v['polygon']!r}")]
        out[name] = spec
    return out


def read_boundary(table, path, values):
    """The [boundary.<side>] tables: one per buffer side (inflow, stage, wave, outflow), with the
    keys of its kind (boundaries.SIDE_KEYS); the raw values (series are read and checked in
    consistency.check_sides)."""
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

