"""Sources and rain on strips (parsw/sources.py): N ranks equal 1 rank (the particles made on
dry ground, their global ids, the volumes given on wet ground, the particles split), with strip
edges through the source, and the ledger closing across ranks."""
import numpy as np
import pytest
from parsw.parallel.mpi import MPI

from parsw import config
from parsw.simulation import Simulation
from tests.mpi.test_parallel import on_root

pytestmark = pytest.mark.mpi(min_size=2)


def _compare(case, t_end, edges):
    comm = MPI.COMM_WORLD
    par = Simulation(case, comm=comm.Dup(), edges=edges).run(t_end=t_end)
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(t_end=t_end)
    assert par.step == ser.step
    lp, ls = par.volume_ledger(), ser.volume_ledger()
    assert abs(lp["balance"]) < 1e-12
    for k in ("sources", "rain", "held", "infiltration", "outflow", "stored"):
        assert lp[k] == pytest.approx(ls[k], rel=1e-12, abs=1e-15), k
    gp, gs = par.gather(), ser.gather()

    def check():
        assert np.array_equal(gp["gid"], gs["gid"])
        for k in ("x", "y", "vx", "vy", "depth", "volume"):
            scale = max(1.0, float(np.max(np.abs(gs[k]))))
            assert float(np.max(np.abs(gp[k] - gs[k]))) / scale < 1e-10, k
    on_root(comm, check)
    return par, ser


def _edges(lo, hi):
    size = MPI.COMM_WORLD.Get_size()
    return np.concatenate([[-np.inf], np.linspace(lo, hi, size + 1)[1:-1], [np.inf]])


def test_a_disc_source_on_strips_equals_one_rank():
    """Strip edges through the disc: particles made on both sides of them."""
    raw = {"case": {"dim": 2, "scene": "lake", "name": "disc"},
           "domain": {"x": [0.0, 6.0], "y": [0.0, 6.0], "x_lo": "wall", "x_hi": "wall",
                      "y_sides": "wall"},
           "lake": {"eta": -1.0},
           "sources": {"spring": {"center": [3.0, 3.0], "radius": 1.0,
                                  "discharge": [[0.0, 0.0], [0.5, 0.2], [5.0, 0.2]]}},
           "particles": {"spacing": 0.2}, "run": {"t_end": 1.5}}
    par, ser = _compare(config.from_dict(raw, "/tmp/disc.toml"), 1.5, _edges(1.5, 4.5))
    assert par.volume_ledger()["sources"] == pytest.approx(0.2 * 1.25, rel=1e-12)
    assert par.count() > 80                     # more than the 80 nodes of the disc


def test_rain_over_a_polygon_with_infiltration_on_strips_equals_one_rank():
    """Rain on a dry slope, over a polygon the strips cut, draining through an outflow side."""
    raw = {"case": {"dim": 2, "scene": "lake", "name": "rain"},
           "domain": {"x": [0.0, 4.0], "y": [0.0, 2.0], "x_lo": "wall", "x_hi": "outflow",
                      "y_sides": "wall"},
           "lake": {"eta": -1.0},
           "bed": {"shapes": [{"type": "plane", "z0": 0.2, "slope": [-0.05, 0.0]}]},
           "friction": {"manning": 0.03},
           "rain": {"rate": [[0.0, 0.0], [0.5, 3600.0], [5.0, 3600.0]], "infiltration": 360.0,
                    "polygons": [[[0.0, 0.0], [3.0, 0.0], [3.0, 2.0], [0.0, 2.0]]]},
           "particles": {"spacing": 0.2}, "run": {"t_end": 3.0}}
    par, _ = _compare(config.from_dict(raw, "/tmp/rain.toml"), 3.0, _edges(0.0, 4.0))
    led = par.volume_ledger()
    assert led["rain"] == pytest.approx(1e-3 * 6.0 * 2.75, rel=1e-12)
    assert led["infiltration"] > 0.0
