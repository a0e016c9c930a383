"""Polygons from files (building footprints, friction zones) and their union.

Files:
  CSV      one polygon: rows "x,y" (metres; one header line allowed; the ring is closed
           implicitly, a last row repeating the first is dropped);
  GeoJSON  (.geojson, .json) any number of polygons: a Polygon, a MultiPolygon, a Feature of
           one, a FeatureCollection or GeometryCollection of them. Each ring must be closed (its
           last position equal to its first, as RFC 7946 says); holes are refused.
Every polygon needs at least 3 distinct vertices, an area, and no two edges that cross.

Union (`union`): footprints that overlap or share a wall become one polygon, so that no slit is
left between them. The edges of a group of polygons whose boxes touch are cut at every crossing
and at every vertex of another polygon lying on them (within TOL); a piece is on the union's
outline when the point EPS outside it (to its right, the polygons being counter-clockwise) is
inside no polygon of the group; a piece repeated by another polygon is kept once. The pieces are
linked into loops, at a vertex shared by several loops taking the sharpest left turn (the loop
hugging its own interior); counter-clockwise loops are the union's outlines, clockwise loops
its holes (a courtyard closed on all sides, the data enclosed by a DEM's NODATA cells). A hole
is joined to the outline around it by a bridge walked there and back (`_bridged`), so that each
outline stays one polygon whose inside (even-odd) leaves the hole out, the bridge's two edges
lying inside the solid. Collinear vertices left by the cuts are removed."""
import glob
import json
from pathlib import Path

import numpy as np

from parsw.obstacles import inside_polygon

TOL = 1e-6      # [m] points closer than this are one point
EPS = 1e-4      # [m] offset of the outside test of an edge piece (> TOL)


class FootprintError(ValueError):
    """A polygon file cannot be used; the message names the file and what was expected."""


def files_of(base, patterns):
    """The files named by `patterns` (paths or glob patterns, relative to the folder `base`),
    sorted within each pattern, each once. A pattern matching no file is refused."""
    out = []
    for pat in patterns:
        p = Path(pat)
        full = str(p if p.is_absolute() else Path(base) / p)
        hits = sorted(glob.glob(full)) if glob.has_magic(full) else [full]
        hits = [h for h in hits if not glob.has_magic(full) or Path(h).is_file()]
        if not hits:
            raise FootprintError(f"{pat!r} matches no file (looked in {Path(base)}); "
                                 "expected CSV or GeoJSON polygon files")
        for h in hits:
            if h not in out:
                out.append(h)
    return out


def folder_files(folder):
    """The CSV and GeoJSON files of a folder, sorted; a folder without any is refused."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FootprintError(f"{folder}: no such folder; expected a folder of CSV or "
                             "GeoJSON polygon files")
    hits = sorted(str(f) for f in folder.iterdir()
                  if f.suffix.lower() in (".csv", ".geojson", ".json") and f.is_file())
    if not hits:
        raise FootprintError(f"{folder}: no .csv, .geojson or .json file in it; expected "
                             "polygon files")
    return hits


def read_polygons(path):
    """[(k, 2) float64 vertex arrays] of a polygon file (module docstring), each checked
    (check_polygon). Raises FootprintError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise FootprintError(f"{path}: " + ("not a regular file" if path.exists() else
                                            "no such file") + "; expected a polygon file "
                             "(CSV x,y rows or GeoJSON)")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise FootprintError(f"{path}: cannot be read ({getattr(e, 'strerror', None) or e}); "
                             "expected a polygon file (CSV x,y rows or GeoJSON)") from None
    if path.suffix.lower() in (".geojson", ".json"):
        rings = _geojson_rings(path, text)
    else:
        rings = [_csv_ring(path, text)]
    if not rings:
        raise FootprintError(f"{path}: no polygon in it; expected at least one")
    return [check_polygon(r, f"{path}" + (f" (polygon {k})" if len(rings) > 1 else ""))
            for k, r in enumerate(rings)]


def _csv_ring(path, text):
    rows = []
    for k, line in enumerate(text.splitlines()):
        line = line.strip()
        if not line:
            continue
        parts = [t.strip() for t in line.replace(";", ",").split(",")]
        try:
            xy = [float(t) for t in parts]
        except ValueError:
            if not rows and k == 0:
                continue                     # a header line
            raise FootprintError(f"{path}: line {k + 1} {line!r}: expected two numbers x,y") \
                from None
        if len(xy) != 2 or not all(np.isfinite(xy)):
            raise FootprintError(f"{path}: line {k + 1} {line!r}: expected two finite numbers x,y")
        rows.append(xy)
    v = np.array(rows, dtype=float).reshape(-1, 2)
    if len(v) > 1 and np.array_equal(v[0], v[-1]):
        v = v[:-1]                           # written closed
    return v


def _geojson_rings(path, text):
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise FootprintError(f"{path}: not valid JSON ({e.msg}, line {e.lineno}); expected "
                             "GeoJSON polygons") from None
    rings = []

    def ring(coords, where):
        try:
            v = np.array(coords, dtype=float)
        except (TypeError, ValueError):
            v = None
        if v is None or v.ndim != 2 or v.shape[1] < 2 or not np.all(np.isfinite(v)):
            raise FootprintError(f"{path}: {where}: expected a ring of [x, y] positions")
        v = v[:, :2]
        if len(v) < 2 or not np.array_equal(v[0], v[-1]):
            raise FootprintError(f"{path}: {where}: the ring is not closed (its last position "
                                 "differs from its first); expected a closed ring (RFC 7946)")
        return v[:-1]

    def polygon(coords, where):
        if not isinstance(coords, list) or not coords:
            raise FootprintError(f"{path}: {where}: expected a Polygon's list of rings")
        if len(coords) > 1:
            raise FootprintError(f"{path}: {where}: the polygon has holes; expected polygons "
                                 "without interior rings")
        rings.append(ring(coords[0], where))

    def geometry(g, where):
        t = g.get("type") if isinstance(g, dict) else None
        if t == "Polygon":
            polygon(g.get("coordinates"), where)
        elif t == "MultiPolygon":
            for k, c in enumerate(g.get("coordinates") or []):
                polygon(c, f"{where} polygon {k}")
        elif t == "GeometryCollection":
            for k, s in enumerate(g.get("geometries") or []):
                geometry(s, f"{where} geometry {k}")
        elif t == "Feature":
            geometry(g.get("geometry"), where)
        elif t == "FeatureCollection":
            for k, f in enumerate(g.get("features") or []):
                geometry(f, f"feature {k}")
        else:
            raise FootprintError(f"{path}: {where}: a {t or type(g).__name__}; expected GeoJSON "
                                 "polygons (Polygon, MultiPolygon, or a Feature / "
                                 "FeatureCollection of them)")
    geometry(doc, "the document")
    return rings


def crossing(v):
    """(i, j) of two edges of polygon v ((k, 2)) that cross or touch away from their shared
    vertex, or None where the polygon is simple."""
    a, b = v, np.roll(v, -1, axis=0)
    n = len(v)
    for i in range(n):
        j = np.arange(i + 2, n) if i > 0 else np.arange(2, n - 1)
        if j.size == 0:
            continue
        hit = _segments_meet(a[i], b[i], a[j], b[j])
        if hit.any():
            return i, int(j[np.argmax(hit)])
    return None


def _orient(p, q, r):
    return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - \
        (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])


def _segments_meet(p, q, c, d):
    """Whether segment p-q meets each segment c[k]-d[k] (crossing, or touching: collinear
    overlaps and a vertex on the other segment included)."""
    o1, o2 = _orient(p, q, c), _orient(p, q, d)
    o3, o4 = _orient(c, d, p), _orient(c, d, q)
    proper = (o1 * o2 < 0) & (o3 * o4 < 0)

    def on(a, b, r, o):      # r on segment a-b (collinear within the tolerance)
        lo, hi = np.minimum(a, b) - TOL, np.maximum(a, b) + TOL
        length = np.hypot(*(np.asarray(b) - np.asarray(a)).T)
        return (np.abs(o) <= TOL * np.maximum(length, TOL)) & np.all((r >= lo) & (r <= hi), axis=-1)
    return proper | on(p, q, c, o1) | on(p, q, d, o2) | on(c, d, p, o3) | on(c, d, q, o4)


def area(v):
    """Signed area of polygon v (shoelace; > 0 counter-clockwise)."""
    return 0.5 * float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))


def check_polygon(v, where):
    """v ((k, 2)) counter-clockwise after checking that it has at least 3 vertices, an area and no
    crossing edges. Raises FootprintError naming `where`."""
    v = np.asarray(v, dtype=float)
    if v.shape[0] < 3:
        raise FootprintError(f"{where}: {v.shape[0]} vertices; expected a polygon of at least 3")
    c = crossing(v)
    if c is not None:
        raise FootprintError(f"{where}: edges {c[0]} and {c[1]} cross; expected a simple polygon "
                             "(no self-intersection)")
    a = area(v)
    if abs(a) <= 0.0:
        raise FootprintError(f"{where}: the polygon has no area (collinear vertices)")
    return np.ascontiguousarray(v if a > 0 else v[::-1])


def inside(v, x, y):
    """Points strictly inside polygon v (even-odd ray casting; parsw.obstacles.inside_polygon)."""
    return inside_polygon(v, np.asarray(x, dtype=float), np.asarray(y, dtype=float))


def groups(polygons, reach=TOL):
    """Lists of indices of the polygons whose bounding boxes (grown by `reach`) touch, directly
    or through others (union-find over the boxes sorted by x)."""
    n = len(polygons)
    box = np.array([[p[:, 0].min(), p[:, 0].max(), p[:, 1].min(), p[:, 1].max()]
                    for p in polygons]).reshape(-1, 4)
    parent = list(range(n))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i
    order = np.argsort(box[:, 0])
    for a, i in enumerate(order):
        for j in order[a + 1:]:
            if box[j, 0] > box[i, 1] + reach:
                break
            if box[j, 2] <= box[i, 3] + reach and box[i, 2] <= box[j, 3] + reach:
                parent[root(i)] = root(j)
    out = {}
    for i in range(n):
        out.setdefault(root(i), []).append(i)
    return sorted(out.values(), key=lambda g: g[0])


def union(polygons):
    """The union of simple counter-clockwise polygons [(k, 2) arrays] as a list of simple
    counter-clockwise polygons (module docstring), each with the indices of the inputs it
    covers: [(vertices, [input indices])]."""
    out = []
    for box_group in groups(polygons):
        for g in _touching(polygons, box_group):
            if len(g) == 1:
                out.append((polygons[g[0]], g))
                continue
            out += _united(polygons, g)
    return sorted(out, key=lambda t: t[1][0] if t[1] else len(polygons))


def _touching(polygons, group):
    """The polygons of a group split into the sets that touch, overlap or contain one another
    (directly or through others)."""
    parent = {i: i for i in group}

    def root(i):
        while parent[i] != i:
            i = parent[i]
        return i
    for a, i in enumerate(group):
        vi = polygons[i]
        ai, bi = vi, np.roll(vi, -1, axis=0)
        for j in group[a + 1:]:
            vj = polygons[j]
            if root(i) == root(j):
                continue
            if (vi[:, 0].min() > vj[:, 0].max() + TOL or vj[:, 0].min() > vi[:, 0].max() + TOL
                    or vi[:, 1].min() > vj[:, 1].max() + TOL
                    or vj[:, 1].min() > vi[:, 1].max() + TOL):
                continue
            cj, dj = vj, np.roll(vj, -1, axis=0)
            meet = any(_segments_meet(ai[k], bi[k], cj, dj).any() for k in range(len(vi)))
            if meet or inside(vj, vi[:1, 0], vi[:1, 1])[0] or inside(vi, vj[:1, 0], vj[:1, 1])[0]:
                parent[root(i)] = root(j)
    out = {}
    for i in group:
        out.setdefault(root(i), []).append(i)
    return list(out.values())


def _united(polygons, g):
    """union() of the polygons g that touch one another."""
    out = []
    for loop in _group_union([polygons[i] for i in g]):
        lx, hx, ly, hy = loop[:, 0].min(), loop[:, 0].max(), loop[:, 1].min(), loop[:, 1].max()
        members = [i for i in g if polygons[i][:, 0].min() >= lx - TOL and
                   polygons[i][:, 0].max() <= hx + TOL and polygons[i][:, 1].min() >= ly - TOL
                   and polygons[i][:, 1].max() <= hy + TOL]
        out.append((loop, members))
    return out


def _group_union(polys):
    """The outlines of the union of polygons that touch one another (module docstring): cut the
    edges, keep the pieces on the outline, link them into loops, bridge the holes."""
    a = np.concatenate([p for p in polys])
    b = np.concatenate([np.roll(p, -1, axis=0) for p in polys])
    owner = np.concatenate([np.full(len(p), k) for k, p in enumerate(polys)])
    d = b - a
    pieces = []
    for i in range(len(a)):
        ts = [0.0, 1.0]
        other = owner != owner[i]
        c, e = a[other], b[other]
        L2 = float(d[i] @ d[i])
        # crossings
        o1, o2 = _orient(a[i], b[i], c), _orient(a[i], b[i], e)
        o3, o4 = _orient(c, e, a[i]), _orient(c, e, b[i])
        proper = (o1 * o2 < 0) & (o3 * o4 < 0)
        if proper.any():
            den = o3[proper] - o4[proper]
            ts += list(o3[proper] / den)
        # vertices of the other polygons on this edge
        for r in (c, e):
            t = ((r - a[i]) @ d[i]) / L2
            foot = a[i] + np.outer(t, d[i])
            near = (np.hypot(*(r - foot).T) <= TOL) & (t > 0) & (t < 1)
            ts += list(t[near])
        ts = np.unique(np.clip(ts, 0.0, 1.0))
        pts = a[i] + np.outer(ts, d[i])
        for p, q in zip(pts[:-1], pts[1:]):
            if np.hypot(*(q - p)) > TOL:
                pieces.append((p, q, owner[i]))
    # snap the pieces' ends to one representative per point
    ends = np.array([[p, q] for p, q, _ in pieces]).reshape(-1, 2)
    rep = np.arange(len(ends))
    for k in range(len(ends)):
        if rep[k] == k:
            close = np.flatnonzero(np.hypot(*(ends[k + 1:] - ends[k]).T) <= TOL) + k + 1
            rep[close[rep[close] == close]] = k
    keep = {}
    for k, (p, q, own) in enumerate(pieces):
        s, t = rep[2 * k], rep[2 * k + 1]
        if s == t or (s, t) in keep:
            continue
        p, q = ends[s], ends[t]
        dq = q - p
        m = 0.5 * (p + q) + EPS * np.array([dq[1], -dq[0]]) / np.hypot(*dq)
        if any(inside(poly, m[:1], m[1:])[0] for j, poly in enumerate(polys) if j != own):
            continue
        keep[(s, t)] = True
    outgoing = {}
    for s, t in keep:
        outgoing.setdefault(s, []).append(t)
    used, loops = set(), []
    for start in list(keep):
        if start in used:
            continue
        loop, (s, t) = [], start
        while (s, t) not in used:
            used.add((s, t))
            loop.append(s)
            cand = [u for u in outgoing.get(t, []) if (t, u) not in used]
            if not cand:
                break
            din = ends[t] - ends[s]

            def turn(u):
                dout = ends[u] - ends[t]
                return np.arctan2(din[0] * dout[1] - din[1] * dout[0], din @ dout)
            s, t = t, max(cand, key=turn)
        v = _simplified(ends[loop])
        if len(v) >= 3:
            loops.append(v)
    outers = [v for v in loops if area(v) > 0]
    holes = sorted((v for v in loops if area(v) < 0), key=lambda v: -v[:, 0].max())
    for h in holes:                        # each into the outline around it, by a bridge
        for k, v in enumerate(outers):
            if inside(v, h[:1, 0] + 0.0, h[:1, 1])[0] or _on_outline(v, h[0]):
                outers[k] = _bridged(v, h)
                break
    return outers


def _on_outline(v, p):
    a, b = v, np.roll(v, -1, axis=0)
    return bool(_segments_meet(p, p, a, b).any())


def _bridged(v, h):
    """The counter-clockwise outline v with its clockwise hole h joined to it by a bridge: a
    segment from the midpoint M of an edge of h along +x to the first point I it meets on v,
    walked there and back (v[..], I, M, h from M round to M, M, I, v[..]). The polygon's
    inside (even-odd) is v's less h's; the bridge's two edges lie in the solid. The edge of h
    is the first, by decreasing x of its midpoint, whose ray meets v before h and away from a
    vertex."""
    a, b = v, np.roll(v, -1, axis=0)
    ha, hb = h, np.roll(h, -1, axis=0)
    for j in np.argsort(-(ha[:, 0] + hb[:, 0])):
        m = 0.5 * (ha[j] + hb[j])

        def first(p, q, skip=None):
            """(x, edge index) of the nearest crossing of the ray from m with edges p-q."""
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (m[1] - p[:, 1]) / (q[:, 1] - p[:, 1])
                x = p[:, 0] + t * (q[:, 0] - p[:, 0])
            ok = (t >= 0) & (t <= 1) & (x > m[0] + TOL) & np.isfinite(t)
            if skip is not None:
                ok[skip] = False
            if not ok.any():
                return np.inf, -1, 0.5
            i = int(np.argmin(np.where(ok, x, np.inf)))
            return x[i], i, t[i]
        xv, i, t = first(a, b)
        xh, _, _ = first(ha, hb, skip=j)
        if i < 0 or xh <= xv or not (1e-9 < t < 1 - 1e-9):
            continue
        hit = np.array([xv, m[1]])
        ring = np.concatenate([[m], h[(j + 1):], h[:j + 1], [m]])   # from M round to M
        return np.concatenate([v[:i + 1], [hit], ring, [hit], v[i + 1:]])
    return v                               # no clear bridge: the hole is filled


def _simplified(v):
    """v without the vertices where the outline runs straight on."""
    while len(v) > 3:
        prev, nxt = np.roll(v, 1, axis=0), np.roll(v, -1, axis=0)
        o = _orient(prev, v, nxt)
        span = np.hypot(*(nxt - prev).T)
        straight = (np.abs(o) <= TOL * np.maximum(span, TOL)) & \
            (np.einsum("ij,ij->i", v - prev, nxt - v) > 0)
        if not straight.any():
            break
        if straight.sum() > len(v) - 3:
            straight[np.flatnonzero(straight)[len(v) - 3:]] = False
        v = v[~straight]
    return v


def cell_outlines(rows):
    """The union of grid cells given as runs along the rows, {j: [(i0, i1), ...]} (cells i0 ..
    i1 - 1 of row j), as polygons in corner units (corner (i, j) is the lower left one of cell
    (i, j)): counter-clockwise outlines with their holes bridged (_bridged). Exact on the integer
    corners: the boundary is the cell sides between a cell of the set and one outside it (the
    bottom and top sides of a row's runs where the row below or above does not cover them, the
    ends of every run), linked as in union()."""
    def minus(runs, other):
        """The parts of the intervals `runs` that `other` (sorted, disjoint) does not cover."""
        out = []
        for a, b in runs:
            x = a
            for c, d in other:
                if d <= x or c >= b:
                    continue
                if c > x:
                    out.append((x, c))
                x = max(x, d)
            if x < b:
                out.append((x, b))
        return out
    nxt = {}                                # corner -> [next corners] of the directed sides

    def side(p, q):
        nxt.setdefault(p, []).append(q)
    for j, runs in rows.items():
        runs = sorted(runs)
        below, above = sorted(rows.get(j - 1, [])), sorted(rows.get(j + 1, []))
        for a, b in minus(runs, below):            # bottom sides, interior above: +x
            for i in range(a, b):
                side((i, j), (i + 1, j))
        for a, b in minus(runs, above):            # top sides: -x
            for i in range(b, a, -1):
                side((i, j + 1), (i - 1, j + 1))
        for a, b in runs:
            side((a, j + 1), (a, j))               # west end: down
            side((b, j), (b, j + 1))               # east end: up
    used, loops = set(), []
    for p0 in list(nxt):
        for q0 in list(nxt[p0]):
            if (p0, q0) in used:
                continue
            loop, (p, q) = [], (p0, q0)
            while (p, q) not in used:
                used.add((p, q))
                loop.append(p)
                cand = [r for r in nxt.get(q, []) if (q, r) not in used]
                if not cand:
                    break
                din = (q[0] - p[0], q[1] - p[1])

                def turn(r):
                    dout = (r[0] - q[0], r[1] - q[1])
                    return np.arctan2(din[0] * dout[1] - din[1] * dout[0],
                                      din[0] * dout[0] + din[1] * dout[1])
                p, q = q, max(cand, key=turn)
            loops.append(_simplified(np.array(loop, dtype=float)))
    outers = [v for v in loops if area(v) > 0]
    holes = sorted((v for v in loops if area(v) < 0), key=lambda v: -v[:, 0].max())
    for h in holes:
        for k, v in enumerate(outers):
            if inside(v, h[:1, 0] + 0.0, h[:1, 1])[0] or _on_outline(v, h[0]):
                outers[k] = _bridged(v, h)
                break
    return outers
