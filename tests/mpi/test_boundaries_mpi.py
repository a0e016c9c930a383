"""Water through the boundaries on strips: N ranks equal 1 rank (inflow, outflow and a wave side
whose buffer spans every strip), the ledger closing across ranks."""
import numpy as np
import pytest
from parsw.parallel.mpi import MPI

from parsw import config
from parsw.simulation import Simulation
from tests.conftest import CASES
from tests.mpi.test_parallel import on_root

pytestmark = pytest.mark.mpi(min_size=2)


def _compare(case, t_end, edges=None):
    comm = MPI.COMM_WORLD
    par = Simulation(case, comm=comm.Dup(), edges=edges).run(t_end=t_end)
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(t_end=t_end)
    assert par.step == ser.step
    lp, ls = par.volume_ledger(), ser.volume_ledger()
    assert abs(lp["balance"]) < 1e-12
    assert lp["inflow"] == pytest.approx(ls["inflow"], rel=1e-12)
    assert lp["outflow"] == pytest.approx(ls["outflow"], rel=1e-12)
    gp, gs = par.gather(), ser.gather()

    def check():
        assert np.array_equal(gp["gid"], gs["gid"])
        for k in ("x", "y", "vx", "vy", "depth"):
            scale = max(1.0, float(np.max(np.abs(gs[k]))))
            assert float(np.max(np.abs(gp[k] - gs[k]))) / scale < 1e-10, k
    on_root(comm, check)
    return par


def test_inflow_and_outflow_in_1d_equal_one_rank():
    raw = {"case": {"dim": 1, "scene": "lake", "name": "bump"},
           "domain": {"x": [0.0, 25.0], "x_lo": "inflow", "x_hi": "outflow"},
           "boundary": {"x_lo": {"discharge": [[0.0, 0.0], [2.0, 4.42], [100.0, 4.42]]},
                        "x_hi": {"stage": 2.0}},
           "lake": {"eta": 2.0},
           "bed": {"shapes": [{"type": "cap", "center": 10.0, "radius": 2.0, "height": 0.2}]},
           "particles": {"spacing": 0.1}, "run": {"t_end": 4.0}}
    par = _compare(config.from_dict(raw, "/tmp/b.toml"), 4.0)
    assert par.volume_ledger()["inflow"] > 5.0


def test_wave_side_across_every_strip_equals_one_rank():
    """A wave entering through y_lo: its buffer runs across all strip edges."""
    raw = {"case": {"dim": 2, "scene": "lake", "name": "w"},
           "domain": {"x": [0.0, 3.0], "y": [0.0, 2.0], "x_lo": "wall", "x_hi": "wall",
                      "y_lo": "wave", "y_hi": "outflow"},
           "boundary": {"y_lo": {"wave": [[0.0, 0.0], [0.5, 0.02], [1.0, 0.0]], "level": 0.3},
                        "y_hi": {"level": 0.3}},
           "lake": {"eta": 0.3},
           "bed": {"shapes": [{"type": "plane", "z0": 0.0, "slope": [0.02, 0.0]}]},
           "particles": {"spacing": 0.1}, "run": {"t_end": 1.5}}
    size = MPI.COMM_WORLD.Get_size()
    edges = np.concatenate([[-np.inf], np.linspace(0.0, 3.0, size + 1)[1:-1], [np.inf]])
    par = _compare(config.from_dict(raw, "/tmp/w.toml"), 1.5, edges)
    led = par.volume_ledger()
    assert led["inflow"] > 0.0            # the wave came in across every strip


def test_steady_bump_and_absorbing_side_hold_on_strips():
    """The SWASHES bump steady within 1 % and a solitary wave leaving an absorbing side with
    under 3 % reflection, on 2 and 3 ranks (the serial figures: 0.4 %, 0.7 %)."""
    from tests.validation.test_boundaries import _solitary, _swashes_steady, bump_case
    comm = MPI.COMM_WORLD
    sim = Simulation(bump_case(t_end=90.0), comm=comm.Dup()).run()
    g = sim.gather()
    led = sim.volume_ledger()
    assert abs(led["balance"]) < 1e-12
    ref_long, _ = _solitary("wall", 60.0, 11.0, comm=comm)
    short, _ = _solitary("outflow", 30.0, 11.0, {"level": 1.0}, comm=comm)

    def check():
        x, h, _, _ = _swashes_steady(1, 1, 1, 1, 250)
        inside = (g["x"] > 0.3) & (g["x"] < 24.7)
        ref = np.interp(g["x"][inside], x, h)
        assert np.max(np.abs(g["depth"][inside] - ref) / ref) < 0.01
        assert np.max(np.abs(short - ref_long)) / 0.1 < 0.03
    on_root(comm, check)


def test_a_dem_case_holds_only_its_strip_of_the_dem_and_equals_one_rank():
    """Monai valley (a DEM, a wave side, gauges) at N ranks: each rank reads only the DEM's
    columns under its strip and the band along the wave side (bathymetry.DemRaster), the
    gauges' bed comes from their strips' ranks, and the run equals the 1-rank run."""
    comm = MPI.COMM_WORLD
    case = config.with_overrides(config.load(CASES / "monai.toml"),
                                 ["particles.spacing=0.07", "redistribution.every=0",
                                  'numerics.kernel_shape="circular"'])
    par = Simulation(case, comm=comm.Dup()).run(max_steps=25)
    dem = par.physics.bed.raster
    held = comm.allgather(dem.cells_held)
    whole = dem.nx * dem.ny
    assert max(held) < 0.85 * whole, (held, whole)
    gauges_par = par.bed_points(np.array([4.521, 4.521, 4.521]), np.array([1.196, 1.696, 2.196]))
    g = par.gather()
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(max_steps=25)
    gs = ser.gather()
    np.testing.assert_allclose(gauges_par, ser.bed_points(np.array([4.521, 4.521, 4.521]),
                                                          np.array([1.196, 1.696, 2.196])),
                               rtol=0, atol=1e-14)
    if comm.rank == 0:
        assert np.array_equal(g["gid"], gs["gid"])
        for k in ("x", "y", "vx", "vy", "depth"):
            assert np.max(np.abs(g[k] - gs[k])) < 1e-10 * max(1.0, np.max(np.abs(gs[k]))), k
