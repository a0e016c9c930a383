"""The end of a run at N ranks: the scenes' errors and profile from every rank's own particles
equal rank 0 alone's (no rank reads final.h5 back), the picture's sample is bounded and the same
at any rank count, the flood rasters written over the ranks equal rank 0 alone's, and an ASCII
DEM is parsed once (one rank, into the grid cache) and never again after set-up."""
import json
import tempfile
from pathlib import Path
from types import SimpleNamespace

import h5py
import numpy as np
import pytest
from mpi4py import MPI

from parsw.cli import run_case
from tests.conftest import CASES
from tests.output_case import write_case

pytestmark = pytest.mark.mpi(min_size=2)
COMM = MPI.COMM_WORLD


def shared_dir():
    d = tempfile.mkdtemp(prefix="parsw-mpi-") if COMM.rank == 0 else None
    return Path(COMM.bcast(d, root=0))


def _no_read_back(mp):
    def read_state(*a, **k):
        raise AssertionError("the end of the run read final.h5 back")
    mp.setattr("parsw.io.state.read_state", read_state)


def _both(case, d, overrides=()):
    """The case at N ranks (par/) and on rank 0 alone (ser/), neither reading final.h5 back."""
    with pytest.MonkeyPatch.context() as mp:
        _no_read_back(mp)
        assert run_case(case, d / "par", comm=COMM, quiet=True, overrides=overrides) == 0
        if COMM.rank == 0:
            assert run_case(case, d / "ser", comm=MPI.COMM_SELF, quiet=True,
                            overrides=overrides) == 0
    COMM.Barrier()


ERRORS = ("l1_depth_over_h0", "l1_velocity_over_c0", "mean_surface_error_over_z0",
          "mean_velocity_error", "max_velocity_error", "max_speed", "max_surface_deviation")


@pytest.mark.parametrize("which", ["dam_break", "thacker", "lake"])
def test_end_of_run_errors_equal_one_rank(which):
    d = shared_dir()
    if which == "dam_break":
        case = d / "case.toml"
        if COMM.rank == 0:
            write_case(d, t_end=8.0, ckpt=0.0)
        COMM.Barrier()
        overrides = ["output.snapshot_every=0"]
    elif which == "thacker":
        case = CASES / "thacker_2d.toml"
        overrides = ["particles.spacing=300.0", "run.t_end=300.0", "output.snapshot_every=0"]
    else:
        case = CASES / "island_lake.toml"
        overrides = ["particles.spacing=0.1", "particles.hsml_max_factor=2.0", "run.t_end=0.05",
                     "output.snapshot_every=0"]
    _both(case, d, overrides + ["output.picture=true"])
    if COMM.rank != 0:
        return
    par = json.loads((d / "par" / "run.json").read_text())
    ser = json.loads((d / "ser" / "run.json").read_text())
    found = [k for k in ERRORS if k in ser]
    assert found, ser
    for k in found:
        assert par[k] == pytest.approx(ser[k], rel=1e-9, abs=1e-14), k
    if which == "dam_break":
        a = np.loadtxt(d / "par" / "profile.csv", delimiter=",", skiprows=1)
        b = np.loadtxt(d / "ser" / "profile.csv", delimiter=",", skiprows=1)
        assert np.allclose(a, b, rtol=1e-9, atol=1e-12)
    assert (d / "par" / "depth.png").is_file() or pytest.importorskip("matplotlib") is None


def test_the_picture_sample_is_bounded_and_the_same_at_any_rank_count():
    from parsw.plot import particle_sample
    n = 1003
    gid = np.arange(n)
    mine = gid % COMM.size == COMM.rank
    p = SimpleNamespace(n=int(mine.sum()), gid=gid[mine], x=gid[mine] * 1.0, y=gid[mine] * 2.0,
                        depth=gid[mine] * 0.5, vx=gid[mine] * 0.0, vy=gid[mine] * 0.0)
    s = particle_sample(p, COMM, bed=lambda x, y: x + y, limit=100)
    if COMM.rank != 0:
        assert s is None
        return
    whole = SimpleNamespace(n=n, gid=gid, x=gid * 1.0, y=gid * 2.0, depth=gid * 0.5,
                            vx=gid * 0.0, vy=gid * 0.0)
    one = particle_sample(whole, MPI.COMM_SELF, bed=lambda x, y: x + y, limit=100)
    assert s["n"] == one["n"] == n and s["x"].size <= 150
    for k in ("gid", "x", "y", "depth", "bed"):
        assert np.array_equal(s[k], one[k]), k
    assert np.array_equal(s["gid"], np.arange(0, n, 11))


DEM_CASE = """
[case]
name = "dem_flood"
dim = 2
scene = "dam_break"
[domain]
x = [0.0, 100.0]
y = [0.0, 20.0]
[dam_break]
dam_x = 40.0
level_upstream = 2.0
[bed]
dem = "bed.asc"
[particles]
spacing = 1.0
[parallel]
rebalance_every = 3
[run]
t_end = 2.0
[output]
snapshot_every = 0
raster_format = "{fmt}"
"""


def _write_dem(path):
    nx, ny = 102, 22
    x = -0.5 + np.arange(nx)
    y = -0.5 + np.arange(ny)[::-1]                   # rows from the north
    X, Y = np.meshgrid(x, y)
    z = 0.3 + 0.004 * X + 0.05 * np.sin(Y / 3.0) * np.cos(X / 7.0)
    lines = [f"ncols {nx}", f"nrows {ny}", "xllcorner -1.0", "yllcorner -1.0", "cellsize 1.0",
             "NODATA_value -9999"] + [" ".join(f"{v:.6f}" for v in row) for row in z]
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("fmt", ["asc", "tif"])
def test_flood_rasters_written_over_the_ranks_equal_one_rank_and_the_dem_is_parsed_once(
        fmt, monkeypatch):
    from parsw.io import raster
    if fmt == "tif":
        pytest.importorskip("rasterio")
    d = shared_dir()
    monkeypatch.setenv("PARSW_CACHE_DIR", str(d / "cache"))   # a fresh cache, shared
    monkeypatch.setattr(raster, "CACHE_MIN_BYTES", 0)
    if COMM.rank == 0:
        (d / "case.toml").write_text(DEM_CASE.format(fmt=fmt))
        _write_dem(d / "bed.asc")
    COMM.Barrier()
    parses = []
    real_rows = raster._ascii_rows

    def counted(*a, **k):
        parses.append(1)
        return real_rows(*a, **k)
    with pytest.MonkeyPatch.context() as mp:
        _no_read_back(mp)
        mp.setattr(raster, "_ascii_rows", counted)
        mp.setattr(raster.np, "loadtxt",
                   lambda *a, **k: pytest.fail("a window parsed the ASCII DEM"))
        assert run_case(d / "case.toml", d / "par", comm=COMM, quiet=True) == 0
        assert COMM.allreduce(len(parses)) == 1       # one rank, once, for the whole run
        if COMM.rank == 0:
            assert run_case(d / "case.toml", d / "ser", comm=MPI.COMM_SELF, quiet=True) == 0
            assert len(parses) <= 1                   # the cache serves the second run too
    COMM.Barrier()
    if COMM.rank != 0:
        return
    names = ["max_depth", "max_eta", "max_speed", "max_depth_speed", "arrival_time",
             "hazard_aidr", "hazard_rating", "wet_duration", "hazard_rating_class"]
    for name in names:
        a, _, _, _ = raster.read_raster(d / "par" / f"flood_{name}.{fmt}")
        b, _, _, _ = raster.read_raster(d / "ser" / f"flood_{name}.{fmt}")
        assert np.array_equal(np.isnan(a), np.isnan(b)), name
        assert np.allclose(a[~np.isnan(a)], b[~np.isnan(b)], rtol=1e-9, atol=1e-9), name
    assert np.isfinite(a).any()
    with h5py.File(d / "par" / "flood.h5") as fp, h5py.File(d / "ser" / "flood.h5") as fs:
        assert sorted(fp) == sorted(fs)
        for name in fs:
            a, b = fp[name][...], fs[name][...]
            assert np.array_equal(np.isnan(a), np.isnan(b)), name
            assert np.allclose(a[~np.isnan(a)], b[~np.isnan(b)], rtol=1e-9, atol=1e-9), name
    with h5py.File(d / "par" / "flood_mesh.h5") as fp, h5py.File(d / "ser" / "flood_mesh.h5") as fs:
        assert np.array_equal(fp["xy"][...], fs["xy"][...])
        assert np.array_equal(fp["quad"][...], fs["quad"][...])
    assert not list((d / "par").glob(".*tmp*"))


def test_the_flood_window_is_the_strip_and_what_its_particles_reach():
    """The margin of a rank's flood-map window is what its own particles' footprints reach across
    its strip edges, not a fixed band of smoothing-length caps."""
    from parsw import config
    from parsw.floodmap import FloodMap
    d = shared_dir()
    if COMM.rank == 0:
        write_case(d, t_end=4.0, ckpt=0.0)
    COMM.Barrier()
    c = config.load(d / "case.toml")
    edges = [-np.inf] + [2000.0 * (r + 1) / COMM.size for r in range(COMM.size - 1)] + [np.inf]
    fm = FloodMap(c, COMM, edges)
    lo, hi = (edges[COMM.rank], edges[COMM.rank + 1])
    x0 = max(lo, 0.0) + 5.0
    x1 = min(hi, 2000.0) - 5.0
    x = np.linspace(x0, x1, 50)
    p = SimpleNamespace(n=x.size, x=x, y=np.full(x.size, 25.0), depth=np.ones(x.size),
                        vx=np.zeros(x.size), vy=np.zeros(x.size), volume=np.full(x.size, 100.0),
                        hsml=np.full(x.size, 12.0))
    fm.update(p, None, 0.0, 0.1)
    margin = max(fm.ca - fm.wa, fm.wb - fm.cb)
    reach = int(np.ceil((12.0 - 5.0) / fm.cell)) + 1
    assert margin <= reach + fm._room(reach), (margin, reach)
    assert fm.wb - fm.wa < fm.nx
    fm.fold()
    maps = fm.own_maps()
    got = COMM.gather(maps["wet_duration"], root=0)
    if COMM.rank == 0:
        w = np.concatenate(got)
        wet = np.isfinite(w)
        assert np.all(w[wet] == 0.1)
