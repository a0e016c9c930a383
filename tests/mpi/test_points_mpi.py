"""Point results at N ranks: the peaks of a 2D dam break over a sloping bed, at gauges on the
strips' edges and inside them, equal the 1-rank run's (each rank its particles' share of the
readings, one sum over the ranks), and a restart at N ranks continues them bit for bit."""
import json

import numpy as np
import pytest
from mpi4py import MPI

from parsw.gauges import POINT_COLUMNS, read_points_csv
from tests.mpi.three_runs import three_runs

pytestmark = [pytest.mark.mpi(min_size=2), pytest.mark.slow]
COMM = MPI.COMM_WORLD

CASE = """
[case]
name = "pts2d"
dim = 2
scene = "dam_break"
[domain]
x = [0.0, 2000.0]
y = [0.0, 50.0]
[dam_break]
dam_x = 1000.0
depth_upstream = 10.0
[bed]
shapes = [{type = "plane", slope = [-0.002, 0.0]}]
[particles]
spacing = 10.0
[run]
t_end = 12.0
[output]
gauge_every = 3.0
checkpoint_every = 6.0
flood_map = false
progress_every = 1e9
[gauges]
reservoir = [900.0, 25.0]
dam = [1000.0, 0.0]
below = [1100.0, 40.0]
edge = [0.0, 10.0]
dry = [1900.0, 10.0]
"""


@pytest.fixture(scope="module")
def runs():
    return three_runs(CASE, COMM)      # restarted from t = 6 s


def test_points_equal_one_rank(runs):
    d = runs
    if COMM.rank != 0:
        return
    par, ser = read_points_csv(d / "par" / "points.csv"), read_points_csv(d / "ser" / "points.csv")
    assert list(par) == list(ser) == ["reservoir", "dam", "below", "edge", "dry"]
    # at the wall, before the rarefaction arrives, the speed is round-off: its peak's time is
    # any step's
    assert ser["edge"]["peak_speed"] < 1e-9 and par["edge"]["peak_speed"] < 1e-9
    for name in par:
        for c in POINT_COLUMNS[1:]:
            a, b = par[name][c], ser[name][c]
            if name == "edge" and c.endswith("speed"):
                continue
            if c.startswith("t_") or b is None:
                assert a == b, (name, c)
            else:
                assert a == pytest.approx(b, rel=1e-10, abs=1e-10), (name, c)
    assert par["below"]["peak_depth"] > 0.1 and par["dry"]["peak_depth"] is None
    # the surface over the bed: stage = depth + bed at the point, the bed -0.002 x
    b = par["reservoir"]
    assert b["peak_stage"] == pytest.approx(b["peak_depth"] - 0.002 * 900.0, abs=0.05)
    jp = json.loads((d / "par" / "run.json").read_text())
    assert jp["ranks"] == COMM.size and jp["points"]["dam"]["peak_speed"] == \
        pytest.approx(par["dam"]["peak_speed"], rel=1e-9)


def test_restart_at_n_ranks_continues_the_points(runs):
    d = runs
    if COMM.rank != 0:
        return
    assert (d / "res" / "points.csv").read_text() == (d / "par" / "points.csv").read_text()
    ts = np.array([r["t_peak_depth"] for r in read_points_csv(d / "par" / "points.csv").values()
                   if r["t_peak_depth"] is not None])
    assert (ts < 6.0).any()           # a peak the checkpoint had to carry
