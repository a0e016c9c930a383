"""Spatially varying Manning n (parsw/friction.py): the per-particle kernel against the scalar one
and the exact decay, the map's sampling and the precedence scalar < map < zones, the case checks
of the new keys, and runs where a rough zone slows the flow and a map equal to the scalar changes
nothing."""
import tomllib

import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.friction import FrictionMap, friction_of
from parsw.kernels.friction import apply_manning, apply_manning_field
from parsw.obstacles import inside_polygon
from parsw.simulation import Simulation

G = 9.81


# ---------------------------------------------------------------- the kernel

def test_field_kernel_with_a_constant_n_is_the_scalar_kernel_bit_for_bit():
    rng = np.random.default_rng(3)
    vx, vy = rng.normal(size=50), rng.normal(size=50)
    vx[0] = vy[0] = 0.0                                # at rest
    depth = rng.uniform(1e-5, 2.0, 50)                 # some below the depth floor
    a = (vx.copy(), vy.copy())
    b = (vx.copy(), vy.copy())
    n = np.full(50, 0.035)
    for dt in (0.01, 0.3, 2.0):
        apply_manning(a[0], a[1], depth, 50, dt, G, 0.035, 1e-3)
        apply_manning_field(b[0], b[1], depth, 50, dt, G, n, 1e-3)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], vx)                # friction acted


def decay(v0, t, n, h):
    """Speed s of dv/dt = -g n^2 |v| v / h^(4/3) at fixed h obeys s' = -(g n^2 / h^(4/3)) s^2,
    and the direction holds: v(t) = v0 / (1 + g n^2 |v0| t / h^(4/3)), per particle."""
    return v0 / (1.0 + G * n ** 2 * np.hypot(v0[0], v0[1]) * t / h ** (4.0 / 3.0))


@pytest.mark.parametrize("nsteps", [1, 40])
def test_field_kernel_follows_the_exact_decay_of_each_particles_own_n(nsteps):
    # the same four particles (deep, shallow, below the floor, at rest) twice, once with a smooth
    # n = 0.015 and once with a rough n = 0.08: each follows its own exact decay (the semi-implicit
    # update is the exact flow map, so to round-off at any step), and the rough copies are slower
    vx = np.tile([1.5, -0.8, 0.4, 0.0], 2)
    vy = np.tile([0.0, 0.6, -0.3, 0.0], 2)
    depth = np.tile([1.2, 0.1, 1e-5, 0.5], 2)
    n = np.repeat([0.015, 0.08], 4)
    v0 = np.array([vx.copy(), vy.copy()])
    t, floor = 5.0, 1e-3
    for _ in range(nsteps):
        apply_manning_field(vx, vy, depth, 8, t / nsteps, G, n, floor)
    expect = decay(v0, t, n, np.maximum(depth, floor))
    assert np.allclose(vx, expect[0], rtol=1e-13, atol=0.0)
    assert np.allclose(vy, expect[1], rtol=1e-13, atol=0.0)
    speed = np.hypot(vx, vy)
    assert np.all(speed[4:7] < 0.8 * speed[:3])        # n 5.3x larger: slower (deep: 0.74x)
    assert vx[3] == vy[3] == vx[7] == vy[7] == 0.0
    # n_owned: particles past it are not touched
    w = np.array([1.0, 1.0])
    apply_manning_field(w, np.zeros(2), np.ones(2), 1, 1.0, G, np.array([0.1, 0.1]), floor)
    assert w[0] < 1.0 and w[1] == 1.0


# ---------------------------------------------------------------- the map and the zones

# 3 x 2 cells of 10 m from (0, 0): rows from the top; the middle top cell is NODATA
MAP = """ncols 3
nrows 2
xllcorner 0.0
yllcorner 0.0
cellsize 10.0
NODATA_value -9999
0.04 -9999 0.06
0.01 0.02 0.03
"""
SCALAR = 0.025

CASE = """
[case]
dim = {dim}
scene = "dam_break"
[domain]
x = [0.0, 30.0]
{y}
[dam_break]
dam_x = 15.0
depth_upstream = 1.0
[particles]
spacing = 1.0
[friction]
manning = 0.025
{friction}
[run]
t_end = 1.0
"""


def case_file(tmp_path, friction="", dim=2, grid=MAP, name="case.toml"):
    if grid is not None:
        (tmp_path / "n.asc").write_text(grid)
    path = tmp_path / name
    path.write_text(CASE.format(dim=dim, y="y = [0.0, 20.0]" if dim == 2 else "",
                                friction=friction))
    return path


def test_nearest_takes_the_holding_cells_value_and_the_scalar_where_no_data(tmp_path):
    fm = friction_of(config.load(case_file(tmp_path, 'manning_map = "n.asc"')))
    assert fm.uniform is None and fm.sampling == "nearest"
    x = np.array([1.0, 9.9, 14.0, 29.0, 25.0, 5.0, 15.0, 31.0, -1.0, 5.0])
    y = np.array([1.0, 9.9, 3.0, 19.0, 12.0, 10.5, 15.0, 5.0, 5.0, 21.0])
    expect = [0.01, 0.01, 0.02, 0.06, 0.06, 0.04,
              SCALAR,                           # the NODATA cell
              SCALAR, SCALAR, SCALAR]           # outside the map
    assert fm.n_at(x, y).tolist() == expect


def test_bilinear_interpolates_between_cell_centres(tmp_path):
    path = case_file(tmp_path, 'manning_map = "n.asc"\nmanning_map_sampling = "bilinear"')
    fm = friction_of(config.load(path))
    s = SCALAR                                  # the NODATA cell (15, 15) counts as the scalar
    pts = [((5.0, 5.0), 0.01), ((25.0, 15.0), 0.06),                 # centres: the cell values
           ((10.0, 5.0), 0.015),                                      # halfway along x
           ((5.0, 12.5), 0.75 * 0.04 + 0.25 * 0.01),                 # three quarters up
           ((7.5, 7.5), 0.5625 * 0.01 + 0.1875 * 0.02 + 0.1875 * 0.04 + 0.0625 * s),
           ((20.0, 10.0), (0.02 + 0.03 + s + 0.06) / 4),
           ((2.0, 5.0), 0.01), ((28.0, 18.0), 0.06),                 # within half a cell: edge
           ((35.0, 5.0), s)]                                          # outside: the scalar
    x = np.array([p[0][0] for p in pts])
    y = np.array([p[0][1] for p in pts])
    got = fm.n_at(x, y)
    for (xy, want), n in zip(pts, got):
        assert n == pytest.approx(want, rel=1e-12, abs=0.0), xy


ZONE_A = "a = {n = 0.1, polygon = [[0.0, 0.0], [12.0, 0.0], [12.0, 12.0], [0.0, 12.0]]}"
ZONE_B = "b = {n = 0.2, polygon = [[8.0, 0.0], [20.0, 0.0], [20.0, 12.0], [8.0, 12.0]]}"


@pytest.mark.parametrize("order", ["ab", "ba"])
def test_zones_over_the_map_over_the_scalar_and_the_last_zone_wins(tmp_path, order):
    zones = "\n".join({"a": ZONE_A, "b": ZONE_B}[k] for k in order)
    path = case_file(tmp_path, f'manning_map = "n.asc"\n[friction.zones]\n{zones}')
    case = config.load(path)
    assert list(case.friction_zones) == list(order)
    fm = friction_of(case)
    x = np.array([3.0, 10.0, 15.0, 25.0, 15.0, 5.0])
    y = np.array([3.0, 5.0, 5.0, 5.0, 15.0, 15.0])
    n = fm.n_at(x, y)
    assert n[0] == 0.1                          # zone a only (the map says 0.01)
    assert n[1] == (0.2 if order == "ab" else 0.1)      # both zones: the last listed
    assert n[2] == 0.2                          # zone b only (the map: 0.02)
    assert n[3] == 0.03                         # no zone: the map
    assert n[4] == SCALAR                       # no zone, map NODATA: the scalar
    assert n[5] == 0.04
    # zones without a map: the scalar elsewhere
    bare = friction_of(config.load(case_file(tmp_path, f"[friction.zones]\n{zones}", grid=None,
                                             name="bare.toml")))
    assert bare.n_at(x, y).tolist() == [0.1, n[1], 0.2, SCALAR, SCALAR, SCALAR]


def test_without_map_or_zones_n_is_uniform_and_the_case_round_trips(tmp_path):
    plain = config.load(case_file(tmp_path, grid=None))
    assert friction_of(plain).uniform == SCALAR
    assert FrictionMap(0.0, 2).uniform == 0.0
    assert "zones" not in plain.as_dict()["friction"]
    zoned = config.load(case_file(tmp_path, f"[friction.zones]\n{ZONE_B}\n{ZONE_A}"))
    assert friction_of(zoned).uniform is None
    again = config.from_dict(tomllib.loads(config.to_toml(zoned)), zoned.path)
    assert again == zoned and list(again.friction_zones) == ["b", "a"]


# ---------------------------------------------------------------- case checks

BAD = [
    # (friction lines, map file text or None, 1D?, words the message must contain)
    ('manning_map = "nope.asc"', None, False,
     ["[friction] manning_map = 'nope.asc'", "no such Manning map file"]),
    ('manning_map = "n.asc"\nmanning_map_sampling = "cubic"', MAP, False,
     ["[friction] manning_map_sampling = 'cubic'", "'nearest' or 'bilinear'"]),
    ('manning_map = "n.asc"', MAP.replace("0.01 0.02", "0.01 -0.02"), False,
     ["[friction] manning_map = 'n.asc'", "negative", "n >= 0"]),
    ('manning_map = "n.asc"', MAP.replace("0.01 0.02", "0.01 inf"), False,
     ["[friction] manning_map = 'n.asc'", "non-finite"]),
    ('manning_map = "n.asc"', MAP.replace("ncols 3", "ncols 2").replace("0.04 -9999 0.06", "0.04 0.05")
     .replace("0.01 0.02 0.03", "0.01 0.02"), False,
     ["[friction] manning_map = 'n.asc'", "covers x [0, 20], y [0, 20]", "not the whole domain"]),
    ('manning_map = "n.asc"', "ncols 3\nthis is no grid\n", False,
     ["[friction] manning_map = 'n.asc'", "ESRI ASCII header needs ncols, nrows, cellsize"]),
    ("[friction.zones]\nwood = {polygon = [[0.0, 0.0], [5.0, 0.0], [5.0, 5.0]]}", None, False,
     ["[friction.zones] wood.n", "missing", "number >= 0"]),
    ("[friction.zones]\nwood = {n = -0.1, polygon = [[0.0, 0.0], [5.0, 0.0], [5.0, 5.0]]}", None,
     False, ["[friction.zones] wood.n = -0.1", "number >= 0"]),
    ("[friction.zones]\nwood = {n = 0.1, polygon = [[0.0, 0.0], [5.0, 5.0], [5.0, 0.0], [0.0, 5.0]]}",
     None, False, ["[friction.zones] wood.polygon", "cross", "simple polygon"]),
    ("[friction.zones]\nwood = {n = 0.1, m = 2, polygon = [[0.0, 0.0], [5.0, 0.0], [5.0, 5.0]]}",
     None, False, ["[friction.zones] wood.m", "unknown key", "n, polygon"]),
    ("[friction.zones]\nwood = {n = 0.1, polygon = [[40.0, 0.0], [45.0, 0.0], [45.0, 5.0]]}", None,
     False, ["[friction.zones] wood", "outside the domain"]),
    ("[friction.zones]\nwood = {n = 0.1, polygon = [[0.0, 0.0], [5.0, 0.0], [5.0, 5.0]]}", None,
     True, ["[friction.zones] wood", "2D case"]),
]


@pytest.mark.parametrize("friction,grid,one_d,words", BAD)
def test_bad_friction_keys_are_refused_naming_file_and_key(tmp_path, friction, grid, one_d, words):
    path = case_file(tmp_path, friction, dim=1 if one_d else 2, grid=grid)
    with pytest.raises(config.CaseError) as e:
        config.load(path)
    msg = str(e.value)
    assert msg.startswith(f"{path}: "), msg
    for w in words:
        assert w in msg, msg


def test_a_zone_overhanging_the_domain_and_nodata_cells_are_accepted(tmp_path):
    over = ("[friction.zones]\nwood = {n = 0.1, polygon = [[25.0, -5.0], [40.0, -5.0], [40.0, 5.0], "
            "[25.0, 5.0]]}")
    assert config.load(case_file(tmp_path, over)).friction_zones["wood"][0] == 0.1
    # a 1D map: its first row is the channel
    one = friction_of(config.load(case_file(tmp_path, 'manning_map = "n.asc"', dim=1,
                                            name="one.toml")))
    assert one.n_at(np.array([5.0, 15.0, 25.0]), np.zeros(3)).tolist() == [0.01, 0.02, 0.03]


def test_a_checkpoint_of_a_mapped_case_matches_it_from_any_working_folder(tmp_path, monkeypatch):
    # a restart re-reads the checkpoint's case text: its relative map is found beside the case
    from parsw.io.checkpoint import _differences
    case = config.load(case_file(tmp_path, f'manning_map = "n.asc"\n[friction.zones]\n{ZONE_A}'))
    monkeypatch.chdir(tmp_path.parent)
    assert _differences(case, config.to_toml(case)) == []
    other = case.replace("friction", manning=0.05)
    assert _differences(case, config.to_toml(other)) == [
        "[friction] manning = 0.05 in the checkpoint, 0.025 here"]


# ---------------------------------------------------------------- runs

def stoker(tmp_path, **friction):
    """A small 2D dam break on a wet bed (1 m behind x = 5, 0.5 m in front), 10 m x 1 m,
    periodic across, dx 0.1 (1000 particles), circular kernel, no redistribution."""
    raw = {"case": {"dim": 2, "scene": "dam_break"},
           "domain": {"x": [0.0, 10.0], "y": [0.0, 1.0]},
           "dam_break": {"dam_x": 5.0, "depth_upstream": 1.0, "depth_downstream": 0.5},
           "particles": {"spacing": 0.1},
           "numerics": {"kernel_shape": "circular"},
           "redistribution": {"every": 0},
           "friction": friction,
           "run": {"t_end": 1.0}}
    return config.from_dict(raw, str(tmp_path / "run.toml"))


def run(case, t_end):
    sim = Simulation(case, comm=MPI.COMM_SELF.Dup())
    while sim.t < t_end * (1 - 1e-12):
        sim.advance(min(sim.time_step(), t_end - sim.t))
    return sim.gather()


ZONE = [[5.0, -1.0], [8.0, -1.0], [8.0, 2.0], [5.0, 2.0]]     # downstream of the dam, across


def test_a_rough_zone_slows_the_flow_inside_it(tmp_path):
    # scalar n = 0: friction acts only through the zone (n = 0.5 over 5 < x < 8, where the bore
    # runs). At t = 1 s the mean speed of the particles in the zone falls from 0.90 m/s to 0.45
    # (measured; bound 0.65x); upstream of it (x < 3 m, the rarefaction) it changes by 0.5 %
    # (bound 3 %): the zone acts where it is
    smooth = run(stoker(tmp_path), 1.0)
    rough = run(stoker(tmp_path, manning=0.0, zones={"rough": {"n": 0.5, "polygon": ZONE}}), 1.0)
    poly = np.array(ZONE)

    def mean_speed(g, where):
        return float(np.hypot(g["vx"], g["vy"])[where].mean())

    in_s = inside_polygon(poly, smooth["x"], smooth["y"])
    in_r = inside_polygon(poly, rough["x"], rough["y"])
    assert in_s.sum() > 100 and in_r.sum() > 100
    s_in, r_in = mean_speed(smooth, in_s), mean_speed(rough, in_r)
    assert s_in > 0.5                                     # the flow runs through the zone
    assert r_in < 0.65 * s_in, (r_in, s_in)
    up_s, up_r = mean_speed(smooth, smooth["x"] < 3.0), mean_speed(rough, rough["x"] < 3.0)
    assert up_s > 0.05 and up_r == pytest.approx(up_s, rel=0.03)


def test_a_map_equal_to_the_scalar_gives_the_scalar_run(tmp_path):
    (tmp_path / "flat.asc").write_text("ncols 2\nnrows 2\nxllcorner -1.0\nyllcorner -1.0\n"
                                       "cellsize 6.0\n0.03 0.03\n0.03 0.03\n")
    scalar = run(stoker(tmp_path, manning=0.03), 0.3)
    mapped_case = stoker(tmp_path, manning=0.03, manning_map="flat.asc")
    assert friction_of(mapped_case).uniform is None       # the per-particle kernel runs
    mapped = run(mapped_case, 0.3)
    assert np.array_equal(scalar["gid"], mapped["gid"])
    for k in ("x", "y", "vx", "vy", "depth"):
        assert np.max(np.abs(scalar[k] - mapped[k])) <= 1e-12, k
    frictionless = run(stoker(tmp_path), 0.3)
    assert np.max(np.abs(frictionless["vx"] - scalar["vx"])) > 1e-4      # friction did act


@pytest.mark.parametrize("axis", [0, 1])
@pytest.mark.parametrize("sampling", ["nearest", "bilinear"])
def test_a_strip_holds_only_its_lines_and_reads_as_the_whole_map(tmp_path, sampling, axis):
    # a 60 x 7 map of random n (a NODATA cell too; 7 x 60 for strips along y) read whole, and
    # through the window of a strip in [20, 30) along the axis (+ its margin): the same n at
    # every point of the strip and around it, and beyond the window a point costs one more
    # window, not the whole map
    from parsw.friction import FrictionMap, MapColumns
    rng = np.random.default_rng(4)
    z = np.round(rng.uniform(0.01, 0.08, (60, 7)), 6)      # as the file writes them
    z[25, 3] = np.nan
    if axis == 1:
        z = np.ascontiguousarray(z.T)
    nx, ny = z.shape
    rows = "\n".join(" ".join("-9999" if np.isnan(v) else f"{v:.6f}" for v in z[:, j])
                     for j in range(ny - 1, -1, -1))
    path = tmp_path / "map.asc"
    path.write_text(f"ncols {nx}\nnrows {ny}\nxllcorner 0\nyllcorner 0\ncellsize 1\n"
                    "NODATA_value -9999\n" + rows + "\n")
    whole = FrictionMap(SCALAR, 2, (z, 0.5, 0.5, 1.0), sampling)
    cols = MapColumns(path, SCALAR)
    strip = FrictionMap(SCALAR, 2, None, sampling, source=cols)
    cols.hold(20.0 - 1.5, 30.0 + 1.5, axis)
    held = cols.cells_read
    assert held <= (10 + 3 + 2 * (MapColumns.PAD + 1)) * 7 < z.size / 2
    along, across = rng.uniform(18.5, 31.5, 400), rng.uniform(0.0, 7.0, 400)
    pts = (along, across) if axis == 0 else (across, along)
    assert np.array_equal(strip.n_at(*pts), whole.n_at(*pts))
    assert cols.cells_read == held                      # served by the held lines
    far = (np.array([45.2, 45.7]), np.array([3.1, 6.9]))[::1 if axis == 0 else -1]
    assert np.array_equal(strip.n_at(*far), whole.n_at(*far))
    assert cols.cells_read - held < z.size
