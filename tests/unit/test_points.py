"""Point results (points.csv, run.json "points"): the peaks of the 1D dam break's gauges against
Ritter's solution, read at every step whatever gauge_every is, a point never wet reported as
null, a restart continuing the peaks, the readings of the particles near the gauges equal to
those of all the particles, and still water's peak stage over a bed."""
import json

import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.analytic import ritter
from parsw.cli import run_case
from parsw.gauges import POINT_COLUMNS, Gauges, read_points_csv
from parsw.sampling import interpolate_global
from parsw.simulation import Simulation

G, H0, DAM, T_END = 9.81, 10.0, 1000.0, 30.0
C0 = np.sqrt(G * H0)

CASE = """
[case]
name = "points1d"
dim = 1
scene = "dam_break"
[domain]
x = [0.0, 2000.0]
[dam_break]
dam_x = 1000.0
depth_upstream = 10.0
[particles]
spacing = 2.0
[run]
t_end = 30.0
[output]
gauge_every = {every}
checkpoint_every = 10.0
flood_map = false
progress_every = 1e9
[gauges]
reservoir = 800.0
behind = 950.0
below = 1200.0
dry = 1900.0
"""


def _run(folder, every, capsys=None):
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "case.toml"
    path.write_text(CASE.format(every=every))
    assert run_case(path, folder / "out", comm=MPI.COMM_SELF, quiet=True) == 0
    printed = capsys.readouterr().out if capsys is not None else ""
    return path, folder / "out", printed


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("points")
    every_step = _run(d / "every", 0.0)
    coarse = _run(d / "coarse", 7.0)
    return every_step, coarse


@pytest.mark.slow
def test_points_csv_and_run_json_hold_one_row_per_gauge(runs):
    (_, out, _), _ = runs
    assert (out / "points.csv").read_text().splitlines()[0] == ",".join(POINT_COLUMNS)
    pts = read_points_csv(out / "points.csv")
    assert list(pts) == ["reservoir", "behind", "below", "dry"]
    table = json.loads((out / "run.json").read_text())["points"]
    assert list(table) == list(pts)
    for name, row in pts.items():
        for c in POINT_COLUMNS[1:]:
            if row[c] is None:
                assert table[name][c] is None
            else:
                assert table[name][c] == pytest.approx(row[c], rel=1e-9, abs=1e-12), (name, c)
    assert pts["below"]["x"] == 1200.0 and pts["below"]["y"] == 0.0


@pytest.mark.slow
def test_peaks_follow_ritter(runs):
    """Behind the dam the speed only rises and below it the depth only rises (Ritter: u =
    2/3 (c0 + xi / t), h = (2 c0 - xi / t)^2 / 9g, xi = x - x0), so those peaks are the exact
    solution at t_end, reached at t_end: within 1 % at dx = 2 m (measured 0.2 % and 0.2 %). In the
    reservoir the depth only falls, from h0, once the rarefaction arrives at (x0 - x) / c0: its
    peak is h0, reached before then, within 3 % (a ripple of about 2 % runs ahead of the
    rarefaction head at this spacing). The front never reaches x = 1900 m in 30 s: null."""
    (_, out, _), _ = runs
    pts = read_points_csv(out / "points.csv")
    h_below, _ = ritter(np.array([1200.0]), T_END, DAM, H0)
    _, u_behind = ritter(np.array([950.0]), T_END, DAM, H0)
    b = pts["below"]
    assert b["peak_depth"] == pytest.approx(float(h_below[0]), rel=0.01)
    assert b["t_peak_depth"] == pytest.approx(T_END, abs=1e-9)
    assert b["peak_stage"] == b["peak_depth"]                 # a flat bed: stage = depth
    assert b["t_peak_speed"] < T_END / 2                      # the speed falls after the front
    assert pts["behind"]["peak_speed"] == pytest.approx(float(u_behind[0]), rel=0.01)
    assert pts["behind"]["t_peak_speed"] == pytest.approx(T_END, abs=1e-9)
    r = pts["reservoir"]
    assert r["peak_depth"] == pytest.approx(H0, rel=0.03)
    assert r["t_peak_depth"] <= (DAM - 800.0) / C0
    assert all(pts["dry"][c] is None for c in POINT_COLUMNS[3:])
    assert pts["dry"]["x"] == 1900.0


@pytest.mark.slow
def test_peaks_are_read_at_every_step_not_only_at_gauge_samples(runs):
    """Sampled every 7 s, the series misses the peaks (the ripples ahead of the rarefaction in
    the reservoir and behind the dam), the points do not: the same peaks as when every step is sampled."""
    (_, every, _), (_, coarse, _) = runs
    a, b = read_points_csv(every / "points.csv"), read_points_csv(coarse / "points.csv")
    assert a == b
    t = np.loadtxt(coarse / "gauges.csv", delimiter=",", skiprows=1, ndmin=2)
    assert t.shape[0] <= 6
    header = (coarse / "gauges.csv").read_text().splitlines()[0].split(",")
    series_max = lambda name, q: t[:, header.index(f"{name}_{q}")].max()  # noqa: E731
    assert series_max("reservoir", "depth") < b["reservoir"]["peak_depth"] - 0.05
    assert series_max("behind", "depth") < b["behind"]["peak_depth"] - 0.05


@pytest.mark.slow
def test_the_summary_prints_the_points(tmp_path, capsys):
    _, _, printed = _run(tmp_path, 7.0, capsys)
    lines = printed.splitlines()
    head = [k for k, line in enumerate(lines) if line.startswith("point ")]
    assert len(head) == 1
    rows = lines[head[0] + 1:head[0] + 5]
    assert [r.split()[0] for r in rows] == ["reservoir", "behind", "below", "dry"]
    pts = read_points_csv(tmp_path / "out" / "points.csv")
    assert float(rows[2].split()[1]) == pytest.approx(pts["below"]["peak_stage"], abs=1e-4)
    assert rows[3].split()[1:] == ["-"] * 6


@pytest.mark.slow
def test_a_restart_continues_the_peaks(runs, tmp_path):
    """The checkpoint at t = 10 s holds peaks reached before it (the ripple in the reservoir at
    about 4 s behind the dam): the restarted run reports the same points, to the bit."""
    (case, out, _), _ = runs
    ckpt = sorted((out / "checkpoints").glob("ckpt_*.h5"))[0]
    assert run_case(case, tmp_path / "res", comm=MPI.COMM_SELF, restart_path=ckpt,
                    quiet=True) == 0
    assert (tmp_path / "res" / "points.csv").read_text() == (out / "points.csv").read_text()
    before = read_points_csv(out / "points.csv")["behind"]["t_peak_depth"]
    assert before < 10.0


def _sim(case_dict):
    case = config.from_dict(case_dict, "pts.toml")
    return case, Simulation(case, comm=MPI.COMM_SELF)


def test_a_checkpoint_without_peaks_takes_them_from_its_series():
    case, sim = _sim({"case": {"dim": 1, "scene": "dam_break"}, "domain": {"x": [0.0, 100.0]},
                      "dam_break": {"dam_x": 50.0, "depth_upstream": 1.0},
                      "particles": {"spacing": 1.0}, "run": {"t_end": 1.0},
                      "gauges": {"a": 20.0, "b": 90.0}})
    g = Gauges(case)
    rows = [np.array([[1.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]),
            np.array([[0.9, 0.9, 0.5, 0.0], [0.0, 0.0, 0.0, 0.0]]),
            np.array([[0.8, 0.8, -0.7, 0.0], [0.0, 0.0, 0.0, 0.0]])]
    g.restore(dict(times=[0.0, 1.0, 2.0], values=rows, next_t=3.0, peaks=None))
    a, b = g.points()["a"], g.points()["b"]
    assert (a["peak_stage"], a["t_peak_stage"], a["peak_depth"], a["t_peak_depth"]) == \
        (1.0, 0.0, 1.0, 0.0)
    assert (a["peak_speed"], a["t_peak_speed"]) == (pytest.approx(0.7), 2.0)
    assert all(b[c] is None for c in POINT_COLUMNS[3:])


@pytest.mark.parametrize("kernel_shape", ["circular", "elliptic"])
def test_the_particles_near_the_gauges_read_as_all_of_them(kernel_shape):
    """Gauges in the interior, by a wall, by a periodic side and in a corner read what the
    interpolation over every particle reads (the images at the sides included)."""
    gauges = {"mid": [1000.0, 105.0], "wall": [1.0, 130.0], "ring": [700.0, 199.5],
              "corner": [0.5, 0.5], "front": [1060.0, 90.0], "tip": [1085.0, 70.0]}
    case, sim = _sim({"case": {"dim": 2, "scene": "dam_break"},
                      "domain": {"x": [0.0, 2000.0], "y": [0.0, 200.0]},
                      "dam_break": {"dam_x": 1000.0, "depth_upstream": 10.0},
                      "particles": {"spacing": 10.0},
                      "numerics": {"kernel_shape": kernel_shape},
                      "run": {"t_end": 4.0}, "gauges": gauges})
    sim.run()
    g = Gauges(case)
    near = g._near(sim.state)
    assert 0 < near.sum() < 0.5 * near.size
    g.sample(sim, force=True)
    _, val = g.arrays()
    h, u, v = interpolate_global(case, MPI.COMM_SELF, sim.state, g.px, g.py)
    np.testing.assert_allclose(val[0, :, 1], h, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(val[0, :, 2], u, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(val[0, :, 3], v, rtol=1e-10, atol=1e-10)
    assert val[0, list(gauges).index("front"), 1] > 0.01


def test_still_water_over_a_bed_peaks_at_its_level():
    """A lake at rest over a bump: every wet gauge's peak stage is the still-water level (the
    surface interpolated as a surface), its peak speed nil; a gauge on the dry crest has none."""
    case, sim = _sim({"case": {"dim": 2, "scene": "lake"},
                      "domain": {"x": [0.0, 1.0], "y": [0.0, 1.0], "y_sides": "wall"},
                      "lake": {"eta": 0.05},
                      "bed": {"shapes": [{"type": "bump", "center": [0.5, 0.5], "radius": 0.25,
                                          "height": 0.1}]},
                      "numerics": {"momentum": "eta_gradient"},
                      "particles": {"spacing": 0.04}, "run": {"t_end": 0.3},
                      "gauges": {"flat": [0.2, 0.2], "slope": [0.5, 0.31], "crest": [0.5, 0.5]}})
    g = Gauges(case, sim.physics.bed_at, sim.bed_points)
    g.sample(sim)
    sim.run(hooks=[lambda s, dt: g.sample(s)])
    pts = g.points()
    for name in ("flat", "slope"):
        assert pts[name]["peak_stage"] == pytest.approx(0.05, abs=1e-9), name
        assert pts[name]["peak_speed"] < 1e-9, name
    assert pts["flat"]["peak_depth"] == pytest.approx(0.05, rel=1e-6)
    assert pts["crest"]["peak_stage"] is None
