"""Cross sections at N ranks: the discharge series and the crossed volumes equal the 1-rank run's
(each rank its particles' share of the interpolation sums, one sum over the ranks), on a 2D dam
break whose lines straddle the strips, both follow Ritter's solution, and a restart at N ranks
continues them bit for bit."""
import json

import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.analytic import ritter
from parsw.sections import read_sections_csv, sample_points
from tests.mpi.three_runs import three_runs

pytestmark = [pytest.mark.mpi(min_size=2), pytest.mark.slow]
COMM = MPI.COMM_WORLD
G, H0 = 9.81, 10.0

CASE = """
[case]
name = "sec2d"
dim = 2
scene = "dam_break"
[domain]
x = [0.0, 2000.0]
y = [0.0, 50.0]
[dam_break]
dam_x = 1000.0
depth_upstream = 10.0
[particles]
spacing = 10.0
[numerics]
momentum = "vila"
[run]
t_end = 12.0
[output]
gauge_every = 0.5
checkpoint_every = 6.0
flood_map = false
progress_every = 1e9
[gauges]
mid = [1000.0, 25.0]
[sections]
dam = [[1000.0, 0.0], [1000.0, 50.0]]
slant = [[1050.0, 50.0], [950.0, 0.0]]
"""


@pytest.fixture(scope="module")
def runs():
    return three_runs(CASE, COMM)      # restarted from t = 6 s


def ritter_discharge(pts, t, dx):
    """Q of Ritter's solution through polyline pts at time t (midpoint rule on the same pieces)."""
    px, _, wx, _ = sample_points(pts, dx)
    h, u = ritter(px, t, 1000.0, H0)
    return float(np.sum(h * u * wx))


def test_sections_equal_one_rank(runs):
    d = runs
    if COMM.rank != 0:
        return
    names, tp, qp = read_sections_csv(d / "par" / "sections.csv")
    _, ts, qs = read_sections_csv(d / "ser" / "sections.csv")
    assert names == ["dam", "slant"] and tp.size == ts.size >= 20
    np.testing.assert_allclose(tp, ts, rtol=1e-12)
    np.testing.assert_allclose(qp, qs, rtol=1e-10, atol=1e-10 * np.abs(qs).max())
    vp = json.loads((d / "par" / "run.json").read_text())
    vs = json.loads((d / "ser" / "run.json").read_text())
    assert vp["ranks"] == COMM.size and vs["ranks"] == 1
    for k in names:
        assert vp["section_volumes"][k] == pytest.approx(vs["section_volumes"][k], rel=1e-10)


def test_sections_follow_ritter(runs):
    """Through the dam line (drawn in +y: the flow in +x counts positive) Q = 8/27 h0 sqrt(g h0)
    times the width; through the slanted line, drawn the other way, minus Ritter's flux over it.
    At this coarse spacing (the kernel spans a quarter of the fan's width at t = 5 s) the
    tolerances are loose early and tighten once the fan is wide."""
    d = runs
    if COMM.rank != 0:
        return
    case = config.load(d / "case.toml")
    dx = case.particles.spacing
    _, t, q = read_sections_csv(d / "par" / "sections.csv")
    q_dam = 8.0 / 27.0 * H0 * np.sqrt(G * H0) * 50.0
    late = t >= 10.0
    assert np.all(np.abs(q[t >= 1.0, 0] / q_dam - 1) < 0.08)
    assert np.all(np.abs(q[late, 0] / q_dam - 1) < 0.015)
    exact = np.array([ritter_discharge(case.sections["slant"], s, dx) for s in t[late]])
    assert np.all(exact < -0.5 * q_dam)
    assert np.all(np.abs(q[late, 1] / exact - 1) < 0.03)
    vol = json.loads((d / "par" / "run.json").read_text())["section_volumes"]
    # steps of about half a second: the trapezoid rule's first step misses the jump at t = 0
    assert abs(vol["dam"] / (q_dam * 12.0) - 1) < 0.1


def test_restart_at_n_ranks_continues_the_sections(runs):
    d = runs
    if COMM.rank != 0:
        return
    assert (d / "res" / "sections.csv").read_text() == (d / "par" / "sections.csv").read_text()
    vp = json.loads((d / "par" / "run.json").read_text())["section_volumes"]
    vr = json.loads((d / "res" / "run.json").read_text())["section_volumes"]
    assert vr == vp
