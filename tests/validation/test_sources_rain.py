"""Water entering inside the domain (parsw/sources.py, parsw/rain.py): sources and rain.

Physics against exact facts: a disc source on a flat dry bed keeps its volume (Q t, to round-off)
and its water spreads radially (centroid at the centre, the depth on rings around it the same
in every direction); rain on a dry tilted plane drains at the rate it falls (outflow -> i L, the
discharge per width at x -> i x); rain on MacDonald's long channel (SWASHES 1 2 4 2) reaches
SWASHES' steady depth and discharge. The ledger closes to round-off throughout; a restart
continues bit for bit; bad input is refused before any work; a case without them has none."""
import json

import numpy as np
import pytest

from parsw import config
from parsw.cli import run_case
from parsw.simulation import Simulation


def disc_case(t_end=2.0, **extra):
    raw = {"case": {"dim": 2, "scene": "lake", "name": "disc"},
           "domain": {"x": [0.0, 8.0], "y": [0.0, 8.0], "x_lo": "wall", "x_hi": "wall",
                      "y_sides": "wall"},
           "lake": {"eta": -1.0},                                  # dry everywhere
           "sources": {"spring": {"center": [4.0, 4.0], "radius": 1.0, "discharge": 0.2}},
           "particles": {"spacing": 0.1}, "run": {"t_end": t_end}}
    for k, v in extra.items():
        raw.setdefault(k, {}).update(v)
    return config.from_dict(raw, "/tmp/disc.toml")


@pytest.fixture(scope="module")
def disc():
    sim = Simulation(disc_case())
    assert sim.state.n == 0
    return sim.run()


def test_a_disc_source_keeps_its_volume_to_round_off(disc):
    led = disc.volume_ledger()
    q_t = 0.2 * disc.t
    assert led["initial"] == 0.0
    assert led["sources"] == pytest.approx(q_t, rel=1e-12)
    assert led["stored"] + led["held"] == pytest.approx(q_t, rel=1e-12)
    assert abs(led["balance"]) < 1e-12
    assert disc.state.n > 316                # the 316 nodes of the disc, and more made since


def test_a_disc_source_spreads_radially(disc):
    """The centroid at the centre; the depth on rings around it the same in every direction
    (24 directions, not only the lattice's 4-fold symmetry) and falling outwards; the front at
    the same radius in 16 sectors."""
    from parsw.sampling import interpolate_global
    p = disc.state
    m = p.volume.sum()
    assert abs((p.volume * p.x).sum() / m - 4.0) < 1e-9
    assert abs((p.volume * p.y).sum() / m - 4.0) < 1e-9
    angles = np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False)
    means = []
    # inside the disc and just beyond it within 3 % (measured 0.1-2.5 %); nearer the front
    # (at 2.2 m), within 10 % (measured 5.3 % at 1.5 m)
    for radius, tol in ((0.25, 0.03), (0.5, 0.03), (0.75, 0.03), (1.0, 0.03), (1.25, 0.03),
                        (1.5, 0.1)):
        px, py = 4.0 + radius * np.cos(angles), 4.0 + radius * np.sin(angles)
        h = interpolate_global(disc.case, disc.domain.comm, p, px, py)[0]
        assert np.ptp(h) / np.mean(h) < tol, (radius, h)
        means.append(np.mean(h))
    assert all(a > b for a, b in zip(means, means[1:]))        # deepest at the source
    r = np.hypot(p.x - 4.0, p.y - 4.0)
    sector = (((np.arctan2(p.y - 4.0, p.x - 4.0) + np.pi) / (2 * np.pi)) * 16).astype(int) % 16
    fronts = np.array([r[sector == k].max() for k in range(16)])
    assert 1.5 < fronts.min() and fronts.max() - fronts.min() < 4 * 0.1, fronts


def plane_case(t_end):
    """A 1D plane 100 m long of slope 0.01, dry, Manning n = 0.03, walled at the top and open
    (transmissive) at the foot, under i = 3600 mm/h: the steady discharge per width at x is i x
    (kinematic wave: equilibrium after (n L / sqrt(S))^0.6 i^-0.4 = 120 s)."""
    raw = {"case": {"dim": 1, "scene": "lake", "name": "plane"},
           "domain": {"x": [0.0, 100.0], "x_lo": "wall", "x_hi": "outflow"},
           "lake": {"eta": -1.0},
           "bed": {"shapes": [{"type": "plane", "z0": 1.0, "slope": -0.01}]},
           "friction": {"manning": 0.03}, "numerics": {"kernel": "wendland_c2"},
           "rain": {"rate": 3600.0},
           "particles": {"spacing": 1.0, "hsml_min_factor": 0.2}, "run": {"t_end": t_end}}
    return config.from_dict(raw, "/tmp/plane.toml")


@pytest.mark.slow
def test_rain_on_a_dry_tilted_plane_drains_at_the_rate_it_falls():
    """The outflow rises to i L by the equilibrium time and drains at i L over the next 50 s;
    the discharge per width then i x. (Known limit: kept on for several equilibrium times, the
    rain-fed sheet surges; docs/physics.md 6.)"""
    i, length = 3600.0 / 3.6e6, 100.0
    sim = Simulation(plane_case(200.0))
    out = []
    for t in (25.0, 50.0, 150.0, 200.0):
        sim.run(t_end=t)
        out.append(sim.volume_ledger()["outflow"])
    rising = (out[1] - out[0]) / 25.0
    assert 0.0 < rising < 0.3 * i * length           # still rising (measured 0.13 i L)
    steady = (out[3] - out[2]) / 50.0
    assert steady == pytest.approx(i * length, rel=0.05), steady / (i * length)   # +3.3 %
    p = sim.state
    low = (p.x > 50.0) & (p.x < 95.0)
    q = p.depth[low] * p.vx[low]
    assert np.mean(q) / np.mean(i * p.x[low]) == pytest.approx(1.0, abs=0.1)   # -3.8 %
    led = sim.volume_ledger()
    assert led["rain"] == pytest.approx(i * length * 200.0, rel=1e-12)   # over the 100 nodes
    assert abs(led["balance"]) < 1e-12


def _swashes_steady(*args):
    from tests.validation.test_boundaries import _swashes_steady as steady
    return steady(*args)


@pytest.mark.slow
def test_rain_on_macdonalds_long_channel_against_swashes(tmp_path):
    """MacDonald's long channel with rain (SWASHES 1 2 4 2): q = 1 m^2/s in, 0.748 m out,
    Manning n = 0.033, rain 0.001 m/s (3600 mm/h) so that q(x) = 1 + 0.001 x. The channel
    fills from the inflow first, the rain starts at 2000 s (ramped over 100 s): the steady state
    does not depend on the way to it, and the rain then falls on wet ground. L1 of the depth
    and the discharge outside the boundaries' relaxation layers (4 l0 = 26 m at dx = 5 m)."""
    x, h, u, topo = _swashes_steady(1, 2, 4, 2, 1000)
    q = h * u
    dem = tmp_path / "macdonald.asc"
    dem.write_text(f"ncols {x.size}\nnrows 1\nxllcenter {x[0]}\nyllcenter 0\ncellsize "
                   f"{x[1] - x[0]}\nNODATA_value -9999\n" + " ".join(f"{z:.9g}" for z in topo) + "\n")
    end = 4500.0
    raw = {"case": {"dim": 1, "scene": "lake", "name": "macdonald_rain"},
           "domain": {"x": [0.0, 1000.0], "x_lo": "inflow", "x_hi": "outflow"},
           "boundary": {"x_lo": {"discharge": 1.0},
                        "x_hi": {"stage": float(h[-1] + topo[-1])}},
           "lake": {"eta": -10.0}, "bed": {"dem": str(dem), "outside": "clamp"},
           "friction": {"manning": 0.033},
           "rain": {"rate": [[0.0, 0.0], [2000.0, 0.0], [2100.0, 3600.0], [end, 3600.0]]},
           "particles": {"spacing": 5.0, "hsml_min_factor": 0.2}, "run": {"t_end": end}}
    sim = Simulation(config.from_dict(raw, str(tmp_path / "m.toml"))).run()
    p = sim.state
    inside = (p.x > 26.0) & (p.x < 974.0)
    ref_h, ref_q = np.interp(p.x[inside], x, h), np.interp(p.x[inside], x, q)
    l1_h = np.sum(np.abs(p.depth[inside] - ref_h)) / np.sum(ref_h)
    l1_q = np.sum(np.abs(p.depth[inside] * p.vx[inside] - ref_q)) / np.sum(ref_q)
    assert l1_h < 0.005, l1_h
    assert l1_q < 0.005, l1_q
    assert abs(sim.volume_ledger()["balance"]) < 1e-12


RAIN_TOML = """
[case]
dim = 2
scene = "lake"
name = "rainy"
[domain]
x = [0.0, 4.0]
y = [0.0, 2.0]
x_lo = "wall"
x_hi = "outflow"
y_sides = "wall"
[lake]
eta = -1.0
[bed]
shapes = [{type = "plane", z0 = 0.2, slope = [-0.02, 0.0]}]
[friction]
manning = 0.03
[particles]
spacing = 0.25
[rain]
rate = "rain.csv"
polygons = [[[0.0, 0.0], [3.0, 0.0], [3.0, 2.0], [0.0, 2.0]]]
infiltration = 36.0
[sources.pipe]
polygon = [[0.5, 0.5], [1.5, 0.5], [1.5, 1.5], [0.5, 1.5]]
discharge = [[0.0, 0.0], [1.0, 0.05], [10.0, 0.05]]
[run]
t_end = 4.0
[output]
checkpoint_every = 2.0
snapshot_every = 0.0
"""


@pytest.mark.slow
def test_a_restart_with_sources_and_rain_continues_bit_for_bit(tmp_path):
    from parsw.io.state import read_state
    (tmp_path / "rain.csv").write_text("t,mm/h\n0,0\n1,720\n10,720\n")
    case = tmp_path / "rainy.toml"
    case.write_text(RAIN_TOML)
    assert run_case(str(case), tmp_path / "full", quiet=True) == 0
    ckpt = sorted((tmp_path / "full" / "checkpoints").glob("ckpt_*.h5"))[0]
    assert run_case(str(case), tmp_path / "again", restart_path=str(ckpt), quiet=True) == 0
    fa, aa = read_state(tmp_path / "full" / "final.h5")
    fb, ab = read_state(tmp_path / "again" / "final.h5")
    assert aa["step"] == ab["step"] and aa["time"] == ab["time"]
    for k in fa:
        assert np.array_equal(fa[k], fb[k]), k
    la = json.loads((tmp_path / "full" / "run.json").read_text())["volume_ledger"]
    lb = json.loads((tmp_path / "again" / "run.json").read_text())["volume_ledger"]
    assert la == lb
    assert la["sources"] == pytest.approx(0.05 * 3.5, rel=1e-12)       # int Q dt over 4 s
    assert la["rain"] == pytest.approx(720.0 / 3.6e6 * 6.0 * 3.5, rel=1e-12)    # 3 m x 2 m
    assert la["infiltration"] > 0.0 and abs(la["balance"]) < 1e-12


def test_a_case_without_sources_or_rain_has_none():
    from tests.conftest import CASES
    case = config.load(CASES / "dambreak_1d.toml")
    sim = Simulation(case)
    assert sim.feeds is None
    sim.run(max_steps=2)
    assert "sources" not in sim.volume_ledger() and "held" not in sim.volume_ledger()


SOURCE_TOML = """
[case]
dim = {dim}
scene = "lake"
[domain]
x = [0.0, 10.0]
{y}
[lake]
eta = -1.0
[particles]
spacing = 0.5
[run]
t_end = 1.0
{extra}
"""


@pytest.mark.parametrize("dim,extra,words", [
    (2, "[sources.s]\ncenter = [9.5, 5.0]\nradius = 1.0\ndischarge = 1.0",
     ["[sources.s] center, radius", "outside the domain"]),
    (2, "[sources.s]\ncenter = [5.0, 5.0]\nradius = 0.0\ndischarge = 1.0",
     ["[sources.s] radius = 0.0", "a radius > 0"]),
    (2, "[sources.s]\ncenter = [5.0, 5.0]\nradius = 1.0\ndischarge = -1.0",
     ["[sources.s] discharge", "negative"]),
    (2, "[sources.s]\ncenter = [5.0, 5.0]\nradius = 1.0\ndischarge = [[0.0, 1.0], [0.5, -1.0], [2.0, 1.0]]",
     ["[sources.s] discharge", "negative"]),
    (2, "[sources.s]\ncenter = [5.0, 5.0]\nradius = 1.0\ndischarge = [[0.0, 1.0], [0.5, 1.0]]",
     ["[sources.s] discharge", "whole run"]),
    (2, "[sources.s]\npolygon = [[1.0, 1.0], [2.0, 1.0], [1.0, 1.0]]\ndischarge = 1.0",
     ["[sources.s] polygon", "closed polygon"]),
    (2, "[sources.s]\npolygon = [[1.0, 1.0], [2.0, 1.0]]\ndischarge = 1.0",
     ["[sources.s] polygon", "at least 3"]),
    (2, "[sources.s]\npolygon = [[1.0, 1.0], [12.0, 1.0], [2.0, 2.0]]\ndischarge = 1.0",
     ["[sources.s] polygon", "outside the domain"]),
    (2, "[sources.s]\ncenter = [5.0, 5.0]\nradius = 0.1\ndischarge = 1.0",
     ["[sources.s] center, radius", "holds 0 lattice node(s)", "at least 9"]),
    (2, "[sources.s]\ncenter = [5.0, 5.0]\nradius = 0.5\ndischarge = 1.0",
     ["[sources.s] center, radius", "holds 4 lattice node(s)", "at least 9"]),
    (2, "[sources.s]\ncenter = [5.0, 5.0]\nradius = 1.0", ["[sources.s] discharge", "missing"]),
    (2, "[sources.s]\ncenter = [5.0, 5.0]\nradius = 1.0\nQ = 1.0", ["[sources.s] Q", "unknown key"]),
    (1, "[sources.s]\npolygon = [[1.0, 1.0], [2.0, 1.0], [2.0, 2.0]]\ndischarge = 1.0",
     ["[sources.s] polygon", "2D"]),
    (2, "[rain]\nrate = -5.0", ["[rain] rate", "negative"]),
    (2, "[rain]\nrate = 5.0\ninfiltration = -1.0", ["[rain] infiltration = -1.0", ">= 0"]),
    (2, "[rain]\nrate = 5.0\npolygons = [[[20.0, 20.0], [30.0, 20.0], [30.0, 30.0]]]",
     ["[rain] polygons", "no lattice node"]),
    (2, "[rain]\nrate = 5.0\npolygons = [[[1.0, 1.0], [2.0, 1.0]]]", ["[rain] polygons", "polygons"]),
    (2, "[rain]\nrate = [[0.0, 5.0], [0.5, 5.0]]", ["[rain] rate", "whole run"]),
    (1, "[rain]\nrate = 5.0\npolygons = [[[1.0, 1.0], [2.0, 1.0], [2.0, 2.0]]]",
     ["[rain] polygons", "2D"]),
])
def test_bad_sources_and_rain_are_refused_before_any_work(tmp_path, capsys, dim, extra, words):
    from tests.unit.test_inputs import _refused
    text = SOURCE_TOML.format(dim=dim, y="y = [0.0, 10.0]" if dim == 2 else "", extra=extra)
    _refused(tmp_path, capsys, text, *words)


def test_rain_from_a_raster_falls_only_where_its_cells_say(tmp_path):
    """A raster of 3600 mm/h over the west half of a dry flat box (NODATA over the east half):
    the rain booked is 0.001 m/s over the 4 m x 2 m of wet cells, and the particles it makes are
    all in the west half."""
    rows = ["3600 3600 -9999 -9999"] * 2
    (tmp_path / "rain.asc").write_text("ncols 4\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 2\n"
                                       "NODATA_value -9999\n" + "\n".join(rows) + "\n")
    raw = {"case": {"dim": 2, "scene": "lake", "name": "raster"},
           "domain": {"x": [0.0, 8.0], "y": [0.0, 4.0], "x_lo": "wall", "x_hi": "wall",
                      "y_sides": "wall"},
           "lake": {"eta": -1.0}, "rain": {"raster": "rain.asc", "new_depth": 0.002},
           "particles": {"spacing": 0.25}, "run": {"t_end": 3.0}}
    sim = Simulation(config.from_dict(raw, str(tmp_path / "r.toml"))).run()
    led = sim.volume_ledger()
    assert led["rain"] == pytest.approx(1e-3 * 16.0 * 3.0, rel=1e-12)
    assert abs(led["balance"]) < 1e-12
    assert sim.state.n >= 256 and sim.state.x.max() < 4.5      # made on the 256 wet nodes


def test_a_source_in_a_channel_keeps_its_volume():
    """1D: a source over x = 4 +- 1 m (q = 0.1 m^2/s) into a dry channel."""
    raw = {"case": {"dim": 1, "scene": "lake", "name": "s1"},
           "domain": {"x": [0.0, 20.0], "x_lo": "wall", "x_hi": "wall"}, "lake": {"eta": -1.0},
           "sources": {"s": {"center": 4.0, "radius": 1.0, "discharge": 0.1}},
           "particles": {"spacing": 0.1}, "run": {"t_end": 3.0}}
    sim = Simulation(config.from_dict(raw, "/tmp/s1.toml")).run()
    led = sim.volume_ledger()
    assert led["stored"] + led["held"] == pytest.approx(0.3, rel=1e-12)
    assert abs(led["balance"]) < 1e-12
    assert sim.state.x.min() < 3.0 and sim.state.x.max() > 5.0          # spread both ways
