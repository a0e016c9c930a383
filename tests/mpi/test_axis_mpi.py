"""Strips along y ([parallel] axis = "y"): N ranks equal the 1-rank run with ghosts, rings,
buffer sides, obstacles, well-balancing rasters, a DEM, redistribution, the flood map and
checkpoints all cut by rows instead of columns."""
import tempfile
from pathlib import Path

import h5py
import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.simulation import Simulation
from tests.conftest import CASES
from tests.mpi.test_parallel import on_root, same_particles

pytestmark = pytest.mark.mpi(min_size=2)
COMM = MPI.COMM_WORLD


def along_y(case, **changes):
    case = config.with_overrides(case, ['parallel.axis="y"'])
    for section, values in changes.items():
        case = case.replace(section, **values)
    return case


def _compare(case, t_end=None, max_steps=None, tol=1e-9):
    """The run at N ranks along y equals the 1-rank run along y (same ids: numbered row by row),
    particles crossed strips, the ledger closes; returns the parallel run."""
    par = Simulation(case, comm=COMM.Dup())
    assert par.domain.axis == 1
    start = par.state.gid.copy()
    par.run(t_end=t_end, max_steps=max_steps)
    moved = par.domain.sum(int(np.setdiff1d(par.state.gid, start).size))
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(t_end=t_end, max_steps=max_steps)
    assert par.step == ser.step and par.count() == ser.state.n
    assert abs(par.volume_ledger()["balance"]) < 1e-12
    same_particles(COMM, par.gather(), ser.gather(), tol)
    assert moved > 0 or par.redistribution.count > 0     # particles went from strip to strip
    assert par.domain.sum(par.physics.stats["halo"]) > 0
    return par


def test_a_column_collapsing_across_row_strips_with_a_periodic_ring_in_y():
    """The cylindrical dam break by the periodic y seam: the row strips form a ring (ghosts
    across the seam shifted by the period, particles migrating over it), the x walls image on
    every strip; the elliptic kernel and redistribution (lattice rows per strip)."""
    if COMM.size > 3:
        pytest.skip("4 row strips of the 1.2 m column are narrower than its ghost layer")
    raw = config.load(CASES / "column_2d.toml").as_dict()
    raw["domain"].update(x=[-2.0, 2.0], y=[-3.0, 3.0], y_lo="periodic", y_hi="periodic", x_lo="wall",
                         x_hi="wall")
    raw["column"].update(center=[0.0, 2.2], radius=0.6)
    raw["particles"]["spacing"] = 0.06
    raw["numerics"]["kernel_shape"] = "elliptic"
    raw["redistribution"]["every"] = 8
    raw["parallel"] = {"axis": "y"}
    case = config.from_dict(raw, "/tmp/ring_y.toml")
    par = _compare(case, t_end=0.25)
    assert par.domain.ring and par.redistribution.count >= 1
    y = np.concatenate(COMM.allgather(par.state.y))
    assert y.min() < -2.9                     # the water went over the seam at y = 3 -> -3


def test_a_wave_side_across_the_row_strips_and_walls_along_them():
    """A wave entering through y_lo (its buffer on the first row strip only), an outflow side
    at y_hi (the last), walls at the x ends on every strip, a plane bed with its well-balancing
    raster held by rows."""
    raw = {"case": {"dim": 2, "scene": "lake", "name": "w"},
           "domain": {"x": [0.0, 2.0], "y": [0.0, 4.0], "x_lo": "wall", "x_hi": "wall",
                      "y_lo": "wave", "y_hi": "outflow"},
           "boundary": {"y_lo": {"wave": [[0.0, 0.0], [0.5, 0.02], [1.0, 0.0]], "level": 0.3},
                        "y_hi": {"level": 0.3}},
           "lake": {"eta": 0.3},
           "bed": {"shapes": [{"type": "plane", "z0": 0.0, "slope": [0.01, 0.02]}]},
           "parallel": {"axis": "auto"},                 # the longer extent: y
           "particles": {"spacing": 0.1}, "run": {"t_end": 1.5}}
    par = _compare(config.from_dict(raw, "/tmp/w.toml"), 1.5, tol=1e-10)
    assert par.volume_ledger()["inflow"] > 0.0
    assert par.well_balancing["state"] == "on"


def test_the_conical_island_cut_by_rows():
    """The conical island cut by rows: the solitary wave runs along every strip, the elliptic
    kernel's shapes cross the row edges as the wave wraps round the island."""
    case = along_y(config.load(CASES / "conical_island.toml"), particles=dict(spacing=0.25),
                   redistribution=dict(every=0))
    _compare(case, t_end=4.0)


def test_a_building_by_a_row_strip_edge():
    """The dam break against a rotated building (y 1.35 .. 2.25 m) in a flume twice as wide
    (7.2 m), cut into row strips: the building lies within the deep ghost layer of the edge at
    y = 3.6 m (its corner images), no particle enters it and N ranks equal 1 rank. (An edge
    through the building leaves the strip by the wall narrower than the thin front's supports,
    2.1 m: refused, as it must be.)"""
    from parsw.obstacles import Obstacles
    if COMM.size > 2:
        pytest.skip("3 row strips of the flume are narrower than the layer by the building")
    case = along_y(config.load(CASES / "building_2d.toml"), particles=dict(spacing=0.25),
                   parallel=dict(balance="count", axis="y"))
    case = config.with_overrides(case, ["domain.y=[0.0, 7.2]"])
    ob = Obstacles(dict(case.obstacles))
    par = Simulation(case, comm=COMM.Dup())
    assert par.domain.axis == 1 and par.domain.obstacles.near(1, par.domain.edges[1], 3.0)
    start = par.state.gid.copy()
    par.run(t_end=1.5)
    assert not par.domain.any(ob.inside(par.state.x, par.state.y).any())
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(t_end=1.5)
    gp, gs = par.gather(), ser.gather()
    assert par.step == ser.step
    assert par.domain.sum(int(np.setdiff1d(par.state.gid, start).size)) > 0
    same_particles(COMM, gp, gs, 1e-9, keys=("x", "y", "vx", "vy", "depth"))


@pytest.mark.parametrize("axis", ["x", "y"])
def test_a_dem_case_holds_only_its_strip_of_the_dem(axis):
    """Monai valley cut by columns or by rows: each rank reads only the DEM's columns (rows)
    under its strip and the band along the wave side, and the run equals the 1-rank run."""
    case = config.with_overrides(config.load(CASES / "monai.toml"),
                                 ["particles.spacing=0.07", "redistribution.every=0",
                                  'numerics.kernel_shape="circular"', f'parallel.axis="{axis}"'])
    par = Simulation(case, comm=COMM.Dup()).run(max_steps=20)
    assert par.domain.axis == "xy".index(axis)
    dem = par.physics.bed.raster
    held = COMM.allgather(dem.cells_held)
    assert max(held) < 0.85 * dem.nx * dem.ny, (held, dem.nx * dem.ny)
    g = par.gather()
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(max_steps=20)
    gs = ser.gather()
    same_particles(COMM, g, gs, 1e-10, keys=("x", "y", "vx", "vy", "depth"))


COLUMN = """
[case]
name = "col"
dim = 2
scene = "column"
[domain]
x = [-2.0, 2.0]
y = [-4.0, 4.0]
y_sides = "wall"
[column]
center = [0.0, -1.0]
radius = 1.0
depth = 1.0
[particles]
spacing = 0.08
[parallel]
axis = "y"
rebalance_every = 4
[run]
t_end = 0.6
[output]
snapshot_every = 0.3
checkpoint_every = 0.3
progress_every = 1e9
[gauges]
centre = [0.0, -1.0]
up = [0.0, 0.5]
"""


def test_flood_map_and_checkpoints_by_rows_equal_one_rank_and_restart_across_rank_counts():
    """The flood map held by rows (each rank its own rows and a margin, rebalanced every 4
    steps) equals the 1-rank map; a checkpoint written at N ranks continues on 1 rank and one
    written on 1 rank continues at N ranks (strips along y kept, the flood rows read by their
    owners) to the same final state and map."""
    if COMM.size > 2:
        pytest.skip("3 row strips of the 2 m column are narrower than its spreading front's "
                    "ghost layer")
    from parsw.cli import run_case
    from parsw.io.state import read_state
    d = Path(COMM.bcast(tempfile.mkdtemp(prefix="parsw-axis-") if COMM.rank == 0 else None))
    case = d / "case.toml"
    if COMM.rank == 0:
        case.write_text(COLUMN)
    COMM.Barrier()
    assert run_case(case, d / "par", comm=COMM, quiet=True) == 0
    if COMM.rank == 0:
        assert run_case(case, d / "ser", comm=MPI.COMM_SELF, quiet=True) == 0
        ck = sorted((d / "par" / "checkpoints").glob("ckpt_*.h5"))[0]
        with h5py.File(ck) as f:
            assert int(f.attrs["axis"]) == 1
        assert run_case(case, d / "res1", comm=MPI.COMM_SELF, quiet=True, restart_path=ck) == 0
    COMM.Barrier()
    ck = sorted((d / "ser" / "checkpoints").glob("ckpt_*.h5"))[0]
    assert run_case(case, d / "resN", comm=COMM, quiet=True, restart_path=ck) == 0
    COMM.Barrier()
    if COMM.rank != 0:
        return
    ref, _ = read_state(d / "ser" / "final.h5")             # rows sorted by id
    for other in ("par", "res1", "resN"):
        got, _ = read_state(d / other / "final.h5")
        assert np.array_equal(got["gid"], ref["gid"])
        for k in ("x", "y", "depth"):
            assert np.allclose(got[k], ref[k], rtol=0, atol=1e-9), (other, k)
        with h5py.File(d / other / "flood.h5") as fp, h5py.File(d / "ser" / "flood.h5") as fs:
            for name in fs:
                a, b = fp[name][...], fs[name][...]
                assert a.shape == b.shape
                assert np.array_equal(np.isnan(a), np.isnan(b)), (other, name)
                assert np.allclose(a[~np.isnan(a)], b[~np.isnan(b)], rtol=1e-9, atol=1e-9), \
                    (other, name)
