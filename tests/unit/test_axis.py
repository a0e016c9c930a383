"""[parallel] axis: which way the strips are cut ("auto": the longer extent of the wet area), and
that cutting by rows changes nothing but the order of the particles (1 rank along y equals 1
rank along x to round-off)."""
import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.config import CaseError
from parsw.parallel.initial import line_counts, strip_axis
from parsw.simulation import Simulation
from tests.conftest import CASES


def _column(axis, center=(0.0, 0.0), radius=0.6, x=(-2.0, 2.0), y=(-2.0, 2.0), **more):
    raw = config.load(CASES / "column_2d.toml").as_dict()
    raw["domain"].update(x=list(x), y=list(y))
    raw["column"].update(center=list(center), radius=radius)
    raw["particles"]["spacing"] = 0.08
    raw["parallel"] = {"axis": axis}
    for section, values in more.items():
        raw.setdefault(section, {}).update(values)
    return config.from_dict(raw, "/tmp/axis.toml")


@pytest.mark.parametrize("where,expected", [
    (dict(x=(-4.0, 4.0), y=(-1.0, 1.0)), 0),                   # a wide domain, a round column
    (dict(x=(-1.0, 1.0), y=(-4.0, 4.0)), 0),                   # tall, but the water is round: x
    (dict(x=(-4.0, 4.0), y=(-4.0, 4.0), center=(0.0, 0.0)), 0),
])
def test_auto_takes_x_on_a_tie(where, expected):
    case = _column("auto", **where)
    assert strip_axis(case, *line_counts(case, MPI.COMM_SELF)) == expected


def test_auto_cuts_a_north_south_valley_by_rows():
    """A lake filling a valley that runs north-south (a bed rising away from x = 0): the wet
    area is 8 times taller than wide, so "auto" cuts it by rows; "x" and "y" are obeyed."""
    raw = {"case": {"dim": 2, "scene": "lake"},
           "domain": {"x": [-10.0, 10.0], "y": [0.0, 40.0], "y_sides": "wall"},
           "lake": {"eta": 1.5},                  # flat floor b = 1 on |x| < 2, 1:2 sides
           "bed": {"shapes": [{"type": "plane", "z0": 0.0, "slope": [-0.5, 0.0]},
                              {"type": "ramp", "x0": -2.0, "slope": 0.5},
                              {"type": "ramp", "x0": 2.0, "slope": 0.5}]},
           "particles": {"spacing": 0.5}, "run": {"t_end": 1.0}}
    for axis, expected in (("auto", 1), ("x", 0), ("y", 1)):
        raw["parallel"] = {"axis": axis}
        case = config.from_dict(raw, "/tmp/valley.toml")
        columns, rows = line_counts(case, MPI.COMM_SELF)
        wet_x = np.flatnonzero(columns[0])
        assert columns[1][wet_x[-1]] - columns[1][wet_x[0]] < 7.0        # 6 m wide, 40 m long
        assert strip_axis(case, columns, rows) == expected
        assert Simulation(case, comm=MPI.COMM_SELF.Dup()).domain.axis == expected


def test_a_1d_channel_refuses_strips_along_y():
    raw = config.load(CASES / "dambreak_1d.toml").as_dict()
    raw["parallel"] = {"axis": "y"}
    with pytest.raises(CaseError, match=r"\[parallel\] axis"):
        config.from_dict(raw, "/tmp/c1.toml")
    raw["parallel"] = {"axis": "auto"}
    assert Simulation(config.from_dict(raw, "/tmp/c1.toml"), comm=MPI.COMM_SELF.Dup()).domain.axis == 0


def test_rows_instead_of_columns_change_only_the_order():
    """One rank cutting by rows numbers and orders the particles row by row, and makes its
    wall and obstacle images in another order: the run equals the column-ordered one to
    round-off (particles matched by their lattice node at t = 0)."""
    obstacles = {"block": [[0.9, -0.3], [1.3, -0.3], [1.3, 0.2], [0.9, 0.2]]}
    runs = {}
    for axis in ("x", "y"):
        case = _column(axis, center=(-0.6, 0.3), x=(-2.0, 2.0), y=(-1.5, 1.5),
                       numerics={"kernel_shape": "elliptic"}, obstacles=obstacles)
        sim = Simulation(case, comm=MPI.COMM_SELF.Dup())
        assert sim.domain.axis == "xy".index(axis)
        start = {g: (x, y) for g, x, y in zip(sim.state.gid, sim.state.x, sim.state.y)}
        sim.run(t_end=0.3)
        runs[axis] = (start, sim.gather(), sim.step)
    (sx, gx, nx), (sy, gy, ny) = runs["x"], runs["y"]
    assert nx == ny
    node_of_x = {v: g for g, v in sx.items()}
    to_x = np.array([node_of_x[sy[g]] for g in gy["gid"]])
    order = np.argsort(to_x)
    assert np.array_equal(to_x[order], gx["gid"])
    assert not np.array_equal(gy["gid"], to_x)           # the ids really differ
    for k in ("x", "y", "vx", "vy", "depth", "hsml", "mxx", "mxy", "myy"):
        err = np.max(np.abs(gy[k][order] - gx[k])) / max(1.0, np.max(np.abs(gx[k])))
        assert err < 1e-10, (k, err)
