"""Polygons from files (parsw/footprints.py): building footprints ([buildings]) and friction
zones from files ([friction.zones] name = {n, file}): reading CSV and GeoJSON, the union of
footprints that share a wall or overlap, solid and raised buildings, and the refusals."""
import json

import numpy as np
import pytest

from parsw import config
from parsw.config import CaseError
from parsw.footprints import area, check_polygon, read_polygons, union

HOUSE_A = [[9.0, 3.0], [11.0, 3.0], [11.0, 6.0], [9.0, 6.0]]      # shares x = 11 with B
HOUSE_B = [[11.0, 3.0], [12.5, 3.0], [12.5, 6.0], [11.0, 6.0]]
SHED = [[14.0, 1.0], [15.0, 1.0], [15.5, 2.0], [14.0, 2.5]]


def write_csv(path, pts, header=True):
    path.write_text(("x,y\n" if header else "") + "".join(f"{x!r},{y!r}\n" for x, y in pts))
    return path


def write_geojson(path, polygons, kind="FeatureCollection"):
    rings = [[list(map(float, p)) for p in pts] + [list(map(float, pts[0]))] for pts in polygons]
    if kind == "FeatureCollection":
        doc = {"type": "FeatureCollection", "features": [
            {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon",
                                                               "coordinates": [r]}} for r in rings]}
    else:
        doc = {"type": "MultiPolygon", "coordinates": [[r] for r in rings]}
    path.write_text(json.dumps(doc))
    return path


def town(tmp_path, buildings=None, dem=None, **sections):
    """A 20 m x 8 m flume with walls, 0.5 m of water behind a dam at x = 6 m, the houses of
    tmp_path/houses (A and B sharing a wall, from CSV; the shed from GeoJSON)."""
    houses = tmp_path / "houses"
    houses.mkdir(exist_ok=True)
    write_csv(houses / "a.csv", HOUSE_A)
    write_csv(houses / "b.csv", HOUSE_B, header=False)
    write_geojson(houses / "shed.geojson", [SHED])
    raw = {"case": {"dim": 2, "scene": "dam_break"},
           "domain": {"x": [0.0, 20.0], "y": [0.0, 8.0], "y_sides": "wall"},
           "dam_break": {"dam_x": 6.0, "depth_upstream": 0.5},
           "particles": {"spacing": 0.25}, "run": {"t_end": 1.5},
           "buildings": buildings if buildings is not None else {"folder": "houses"}}
    if dem is not None:
        raw["bed"] = {"dem": dem}
    raw.update(sections)
    return config.from_dict(raw, str(tmp_path / "town.toml"))


def test_csv_and_geojson_read_equal(tmp_path):
    a = read_polygons(write_csv(tmp_path / "s.csv", SHED))
    b = read_polygons(write_geojson(tmp_path / "s.geojson", [SHED]))
    c = read_polygons(write_geojson(tmp_path / "m.json", [SHED, HOUSE_A], kind="Multi"))
    closed = read_polygons(write_csv(tmp_path / "c.csv", SHED + [SHED[0]], header=False))
    assert len(a) == len(b) == len(closed) == 1 and len(c) == 2
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[0], c[0])
    assert np.array_equal(a[0], closed[0])
    assert area(a[0]) == pytest.approx(1.625, rel=1e-12)      # shoelace, counter-clockwise


def test_union_of_houses_sharing_a_wall_is_one_polygon_with_their_area():
    a, b = check_polygon(HOUSE_A, "a"), check_polygon(HOUSE_B[::-1], "b")   # either orientation
    (v, members), = union([a, b])
    assert members == [0, 1] and len(v) == 4           # the shared wall and its ends are gone
    assert area(v) == pytest.approx(3.5 * 3.0, rel=1e-12)
    assert sorted(map(tuple, v.tolist())) == [(9.0, 3.0), (9.0, 6.0), (12.5, 3.0), (12.5, 6.0)]


def test_union_of_overlapping_footprints_and_a_t_junction():
    a = check_polygon([[0, 0], [4, 0], [4, 2], [0, 2]], "a")
    b = check_polygon([[3, 1], [6, 1], [6, 5], [3, 5]], "b")              # overlaps a corner
    c = check_polygon([[6, 2], [7, 2], [7, 3], [6, 3]], "c")              # on b's east wall
    d = check_polygon([[20, 0], [21, 0], [21, 1], [20, 1]], "d")          # apart
    out = union([a, b, c, d])
    assert len(out) == 2
    (v, members), (w, other) = out
    assert members == [0, 1, 2] and other == [3]
    assert area(v) == pytest.approx(8 + 12 - 1 + 1, rel=1e-12)
    from parsw.obstacles import inside_polygon
    x, y = np.array([3.5, 6.5, 1.0, 5.0, 4.5]), np.array([1.5, 2.5, 1.0, 0.5, 0.5])
    assert inside_polygon(v, x, y).tolist() == [True, True, True, False, False]


def test_solid_buildings_are_united_obstacles_kept_out_of_the_case_text(tmp_path):
    case = town(tmp_path)
    assert len(case.footprints) == 2 and case.derived == frozenset(case.footprints)
    block = next(v for k, v in case.footprints.items() if k.endswith("+1"))
    assert area(np.array(block)) == pytest.approx(10.5, rel=1e-12)
    assert set(case.obstacles) == set(case.footprints)
    again = config.from_dict(config.tomllib.loads(config.to_toml(case)), case.path)
    assert again == case                                 # round trip: not doubled


@pytest.mark.slow
def test_no_particle_inside_a_solid_building_ever(tmp_path):
    from parsw.obstacles import inside_polygon
    from parsw.simulation import Simulation
    case = town(tmp_path)
    sim = Simulation(case)
    polys = [np.array(p, float) for p in (HOUSE_A, HOUSE_B, SHED)]

    def inside(s, dt=None):
        p = s.state
        return sum(int(inside_polygon(v, p.x, p.y).sum()) for v in polys)
    assert inside(sim) == 0
    seen = []
    sim.run(t_end=3.0, hooks=[lambda s, dt: seen.append(inside(s))])
    assert len(seen) > 100 and max(seen) == 0
    assert sim.state.x.max() > 12.5                      # the water went past the houses


def write_dem(path, z, x0=0.0, y0=0.0, cell=1.0, nodata=-9999.0):
    """ESRI ASCII grid of z[ix, iy] (NaN: NODATA), (x0, y0) its lower-left corner."""
    nx, ny = z.shape
    rows = [" ".join(repr(float(nodata if np.isnan(v) else v)) for v in z[:, iy])
            for iy in range(ny - 1, -1, -1)]
    path.write_text(f"ncols {nx}\nnrows {ny}\nxllcorner {x0!r}\nyllcorner {y0!r}\n"
                    f"cellsize {cell!r}\nNODATA_value {nodata!r}\n" + "\n".join(rows) + "\n")
    return path


def test_raised_buildings_raise_the_dem_under_the_footprints(tmp_path):
    from parsw.bathymetry import bed_of
    from parsw.obstacles import inside_polygon
    nx, ny = 40, 16
    X, Y = np.meshgrid((np.arange(nx) + 0.5) * 0.5, (np.arange(ny) + 0.5) * 0.5, indexing="ij")
    z = 0.01 * X + 0.002 * Y
    write_dem(tmp_path / "dem.asc", z, cell=0.5)
    case = town(tmp_path, {"folder": "houses", "mode": "raised", "height": 2.5}, dem="dem.asc")
    assert case.derived == frozenset() and len(case.footprints) == 2
    bed = bed_of(case)
    b = bed(X.ravel(), Y.ravel()).reshape(X.shape)
    under = np.zeros(X.shape, bool)
    for v in (HOUSE_A, HOUSE_B, SHED):
        under |= inside_polygon(np.array(v, float), X, Y)
    assert under.sum() > 30
    assert np.allclose(b[under], z[under] + 2.5, rtol=0, atol=1e-12)
    assert np.allclose(b[~under], z[~under], rtol=0, atol=1e-12)
    default = town(tmp_path, {"folder": "houses", "mode": "raised"}, dem="dem.asc")
    assert default.buildings.height == 3.0


def test_raised_needs_a_dem_and_buildings_need_2d(tmp_path):
    with pytest.raises(CaseError, match=r'town.toml: \[buildings\] mode = "raised".*\[bed\] dem'):
        town(tmp_path, {"folder": "houses", "mode": "raised"})
    raw = {"case": {"dim": 1, "scene": "dam_break"}, "domain": {"x": [0.0, 20.0]},
           "dam_break": {"dam_x": 6.0, "depth_upstream": 0.5}, "particles": {"spacing": 0.25},
           "run": {"t_end": 1.0}, "buildings": {"folder": "houses"}}
    with pytest.raises(CaseError, match=r"\[buildings\] folder = 'houses': buildings need a 2D"):
        config.from_dict(raw, str(tmp_path / "one.toml"))


def test_zone_files_set_n_inside_their_polygons(tmp_path):
    from parsw.friction import friction_of
    write_csv(tmp_path / "road.csv", [[-5.0, 3.5], [25.0, 3.5], [25.0, 4.5], [-5.0, 4.5]])
    write_geojson(tmp_path / "parks.geojson", [[[1, 1], [3, 1], [3, 2], [1, 2]],
                                               [[15, 6], [18, 6], [18, 7.5], [15, 7.5]]])
    case = town(tmp_path, {}, friction={"manning": 0.04, "zones": {
        "road": {"n": 0.02, "file": "road.csv"}, "parks": {"n": 0.1, "file": "parks.geojson"}}})
    assert list(case.friction_zones) == ["road", "parks[0]", "parks[1]"]
    fm = friction_of(case)
    x = np.array([10.0, 10.0, 2.0, 16.0, 16.0, 0.5])
    y = np.array([4.0, 5.0, 1.5, 7.0, 4.0, 4.0])
    assert fm.n_at(x, y).tolist() == [0.02, 0.04, 0.1, 0.1, 0.02, 0.02]
    again = config.from_dict(config.tomllib.loads(config.to_toml(case)), case.path)
    assert again == case


@pytest.mark.parametrize("make, key, expected", [
    (lambda d: None, "files", "no such file"),
    (lambda d: (d / "houses" / "a.csv").write_text("1,2\n3,4\n"), "files",
     "2 vertices; expected a polygon of at least 3"),
    (lambda d: write_csv(d / "houses" / "a.csv", [[0, 0], [2, 2], [2, 0], [0, 2]]), "files",
     "edges 0 and 2 cross; expected a simple polygon"),
    (lambda d: (d / "houses" / "a.csv").write_text("1,2\n3,x\n5,6\n"), "files",
     "line 2 .*expected two numbers"),
    (lambda d: (d / "houses" / "a.csv").write_bytes(b"\xff\xfe1,2\n"), "files", "cannot be read"),
])
def test_bad_footprint_files_are_refused_naming_file_and_key(tmp_path, make, key, expected):
    (tmp_path / "houses").mkdir()
    make(tmp_path)
    with pytest.raises(CaseError, match=rf"town.toml: \[buildings\] {key} .*houses/a.csv.*"
                                        rf"{expected}"):
        _town_files(tmp_path)


def _town_files(tmp_path):
    raw = {"case": {"dim": 2, "scene": "dam_break"},
           "domain": {"x": [0.0, 20.0], "y": [0.0, 8.0], "y_sides": "wall"},
           "dam_break": {"dam_x": 6.0, "depth_upstream": 0.5},
           "particles": {"spacing": 0.25}, "run": {"t_end": 1.0},
           "buildings": {"files": ["houses/a.csv"]}}
    return config.from_dict(raw, str(tmp_path / "town.toml"))


def test_bad_geojson_glob_and_zone_files_are_refused(tmp_path):
    (tmp_path / "houses").mkdir()
    unclosed = {"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [1, 1], [0, 1]]]}
    (tmp_path / "houses" / "u.geojson").write_text(json.dumps(unclosed))
    with pytest.raises(CaseError,
                       match=r"\[buildings\] folder = 'houses': .*u.geojson.*not closed"):
        _folder(tmp_path)
    line = {"type": "LineString", "coordinates": [[0, 0], [1, 0]]}
    (tmp_path / "houses" / "u.geojson").write_text(json.dumps(line))
    with pytest.raises(CaseError, match=r"u.geojson.*a LineString; expected GeoJSON polygons"):
        _folder(tmp_path)
    (tmp_path / "houses" / "u.geojson").write_text("{not json")
    with pytest.raises(CaseError, match=r"u.geojson: not valid JSON"):
        _folder(tmp_path)
    with pytest.raises(CaseError,
                       match=r"\[buildings\] files = .*'nowhere/\*.csv' matches no file"):
        town(tmp_path, {"files": ["nowhere/*.csv"]})
    with pytest.raises(CaseError, match=r"\[friction.zones\] road.file = 'road.csv'.*road.csv: "
                                        "no such file"):
        town(tmp_path, {}, friction={"zones": {"road": {"n": 0.02, "file": "road.csv"}}})
    with pytest.raises(CaseError, match=r"\[friction.zones\] road: expected one of polygon"):
        town(tmp_path, {}, friction={"zones": {"road": {"n": 0.02}}})
    write_csv(tmp_path / "far.csv", [[100, 100], [101, 100], [101, 101]])
    with pytest.raises(CaseError, match=r"\[friction.zones\] far.file = 'far.csv': the zone lies "
                                        "outside the domain"):
        town(tmp_path, {}, friction={"zones": {"far": {"n": 0.02, "file": "far.csv"}}})
    with pytest.raises(CaseError, match=r"\[buildings\] files = \['far.csv'\]: all 1 "
                                        "footprints lie outside"):
        town(tmp_path, {"files": ["far.csv"]})


def _folder(tmp_path):
    raw = {"case": {"dim": 2, "scene": "dam_break"},
           "domain": {"x": [0.0, 20.0], "y": [0.0, 8.0], "y_sides": "wall"},
           "dam_break": {"dam_x": 6.0, "depth_upstream": 0.5},
           "particles": {"spacing": 0.25}, "run": {"t_end": 1.0},
           "buildings": {"folder": "houses"}}
    return config.from_dict(raw, str(tmp_path / "town.toml"))


def test_cli_refuses_a_bad_footprint_with_exit_2_and_no_output(tmp_path):
    import subprocess
    import sys
    (tmp_path / "houses").mkdir()
    (tmp_path / "houses" / "a.csv").write_text("0,0\n1,1\n")
    (tmp_path / "town.toml").write_text(
        '[case]\ndim = 2\nscene = "dam_break"\n[domain]\nx = [0.0, 20.0]\ny = [0.0, 8.0]\n'
        '[dam_break]\ndam_x = 6.0\ndepth_upstream = 0.5\n[particles]\nspacing = 0.5\n'
        '[run]\nt_end = 1.0\n[buildings]\nfiles = ["houses/*.csv"]\n')
    r = subprocess.run([sys.executable, "-m", "parsw", "run", "town.toml", "--out", "out",
                        "--quiet"], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    assert "[buildings] files" in r.stderr and "a.csv" in r.stderr and "at least 3" in r.stderr
    assert not (tmp_path / "out").exists()


def test_box_pruned_obstacle_queries_equal_every_edge_looked_at():
    """A town of many small buildings: the queries that look only at the polygons near the
    points (Obstacles._near_box) give what looking at every edge of every polygon gives."""
    from parsw.images import mirror
    from parsw.obstacles import Obstacles, inside_polygon
    rng = np.random.default_rng(7)
    polys = {}
    for k in range(40):
        c = rng.uniform(2, 48, 2)
        a = rng.uniform(0, np.pi)
        w, h = rng.uniform(0.5, 2.0, 2)
        r = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        polys[f"h{k}"] = (c + np.array([[-w, -h], [w, -h], [w, h], [0.2 * w, 1.5 * h],
                                        [-w, h]]) @ r.T).tolist()
    ob = Obstacles(polys)
    assert len(ob.polygons) >= ob.SORT_FROM
    x, y = rng.uniform(0, 50, 20000), rng.uniform(0, 50, 20000)
    width, gap = 0.7, 0.1
    # every edge, every point
    e = ob.edges
    inside = np.zeros(x.size, bool)
    for v in ob.polygons:
        inside |= inside_polygon(v, x, y)
    assert np.array_equal(ob.inside(x, y), inside) and inside.any()
    ref = []
    dist = np.full(x.size, np.inf)
    for ax, ay, bx, by, nx, ny, length, k in e:
        d = (x - ax) * nx + (y - ay) * ny
        tx, ty = (bx - ax) / length, (by - ay) / length
        s = (x - ax) * tx + (y - ay) * ty
        near = np.flatnonzero((np.abs(d) < width) & (s > -width) & (s < length + width))
        ix, iy = mirror((ax, ay, nx, ny), x[near], y[near])
        poly = ob.polygons[int(k)]
        keep = np.where(d[near] > 0, inside_polygon(poly, ix, iy),
                        inside_polygon(poly, x[near], y[near]))
        if keep.any():
            ref.append(((ax, ay, nx, ny), near[keep]))
        sc = np.clip(s, 0.0, length)
        dist = np.minimum(dist, np.hypot(x - ax - sc * tx, y - ay - sc * ty))
    for block in (ob.BLOCK, 1):           # whole polygons at once, and edge by edge
        ob.BLOCK = block
        got = ob.image_groups(x, y, width)
        assert len(got) == len(ref) > 50
        for (l1, s1), (l2, s2) in zip(got, ref):
            assert np.allclose(l1, l2, rtol=0, atol=0) and np.array_equal(s1, s2)
        _, full, _ = ob.nearest_edge(x, y)
        assert np.allclose(full, dist, rtol=0, atol=1e-12)
        assert np.array_equal(ob.clear(x, y, gap), ~inside & (dist >= gap))
    ob.BLOCK = Obstacles.BLOCK
    px, py, vx, vy = x.copy(), y.copy(), np.ones_like(x), np.zeros_like(x)
    moved = ob.push_out(px, py, vx, vy, gap)
    which, _, d = ob.nearest_edge(x, y)                  # every edge: the reference
    bad = np.flatnonzero(((dist < gap) & (d < gap)) | inside)
    n = e[which[bad]][:, 4:6]
    assert moved == bad.size > inside.sum()
    assert np.allclose(px[bad], x[bad] + 2 * (gap - d[bad]) * n[:, 0], rtol=0, atol=1e-12)
    assert np.allclose(py[bad], y[bad] + 2 * (gap - d[bad]) * n[:, 1], rtol=0, atol=1e-12)
    rest = np.setdiff1d(np.arange(x.size), bad)
    assert np.array_equal(px[rest], x[rest]) and np.array_equal(py[rest], y[rest])


def test_houses_round_a_courtyard_keep_it_open():
    from parsw.obstacles import Obstacles
    def sq(x0, y0, x1, y1):
        return check_polygon([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], "h")
    houses = [sq(0, 0, 10, 2), sq(0, 8, 10, 10), sq(0, 2, 2, 8), sq(8, 2, 10, 8)]
    (v, members), = union(houses)
    assert members == [0, 1, 2, 3] and area(v) == pytest.approx(100 - 36, rel=1e-12)
    ob = Obstacles({"block": v})
    x, y = np.array([5.0, 1.0, 9.0, 5.0, 5.0, 11.0]), np.array([5.0, 5.0, 5.0, 1.0, 9.0, 5.0])
    assert ob.inside(x, y).tolist() == [False, True, True, True, True, False]
