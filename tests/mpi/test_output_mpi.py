"""Run output at N ranks: collective snapshots read by meshio, gauges and flood maps equal to the
1-rank run, restart at N ranks bit for bit, and the gather-to-rank-0 fallback writing the same
file as the mpio driver."""
import tempfile
from pathlib import Path

import h5py
import numpy as np
import pytest
from mpi4py import MPI

from parsw.cli import run_case
from parsw.io.raster import read_esri_ascii
from parsw.io.parallel_h5 import has_mpio, write_blocks
from parsw.io.state import read_state
from tests.output_case import write_case

pytestmark = pytest.mark.mpi(min_size=2)
meshio = pytest.importorskip("meshio")
COMM = MPI.COMM_WORLD


def shared_dir():
    d = tempfile.mkdtemp(prefix="parsw-mpi-") if COMM.rank == 0 else None
    return Path(COMM.bcast(d, root=0))


@pytest.fixture(scope="module")
def runs():
    d = shared_dir()
    case = d / "case.toml"
    if COMM.rank == 0:
        write_case(d)
    COMM.Barrier()

    def gathered(*a, **k):
        raise AssertionError("a run gathered all particles to one rank")
    with pytest.MonkeyPatch.context() as mp:      # no step of a run gathers the particles
        mp.setattr("parsw.parallel.domain.Domain.gather_to_root", gathered)
        assert run_case(case, d / "par", comm=COMM, quiet=True) == 0
    if COMM.rank == 0:
        assert run_case(case, d / "ser", comm=MPI.COMM_SELF, quiet=True) == 0
    COMM.Barrier()
    return case, d


def test_snapshots_collective_and_readable(runs):
    case, d = runs
    if COMM.rank != 0:
        return
    final, _ = read_state(d / "par" / "final.h5")
    m = meshio.read(d / "par" / "snapshots" / "snap_000004.xdmf")
    assert m.points.shape[0] == final["gid"].size
    assert set(np.unique(m.point_data["rank"])) == set(range(COMM.size))
    order = np.argsort(m.point_data["gid"])
    assert np.array_equal(m.point_data["gid"][order], final["gid"])
    assert np.array_equal(m.point_data["depth"][order], final["depth"])
    with meshio.xdmf.TimeSeriesReader(d / "par" / "snapshots.xdmf") as r:
        r.read_points_cells()
        assert [r.read_data(k)[0] for k in range(r.num_steps)] == pytest.approx([0, 2.5, 5, 7.5, 10])


def test_final_state_written_by_every_rank_equals_one_rank(runs):
    """final.h5 is written collectively (each rank its rows, no gather): the same particles as
    the 1-rank run once sorted by global id, and its XDMF index reads."""
    case, d = runs
    if COMM.rank != 0:
        return
    par, _ = read_state(d / "par" / "final.h5")
    ser, _ = read_state(d / "ser" / "final.h5")
    assert np.array_equal(par["gid"], ser["gid"])
    for k in ("x", "y", "depth", "vx", "vy", "volume"):
        np.testing.assert_allclose(par[k], ser[k], rtol=0, atol=1e-10 * max(1, np.abs(ser[k]).max()))
    with h5py.File(d / "par" / "final.h5") as f:
        assert np.array_equal(f["particles/vertex"][...], np.arange(par["gid"].size))
    m = meshio.read(d / "par" / "final.xdmf")
    assert m.points.shape[0] == par["gid"].size


def test_gauges_and_flood_map_equal_one_rank(runs):
    case, d = runs
    if COMM.rank != 0:
        return
    with h5py.File(d / "par" / "gauges.h5") as fp, h5py.File(d / "ser" / "gauges.h5") as fs:
        assert np.allclose(fp["time"][...], fs["time"][...], rtol=1e-12)
        for g in ("reservoir", "front", "edge", "dry"):
            for q in ("eta", "depth", "vx", "vy"):
                assert np.allclose(fp[g][q][...], fs[g][q][...], rtol=1e-10, atol=1e-10), (g, q)
        assert np.max(fp["front/depth"][...]) > 1.0
    with h5py.File(d / "par" / "flood.h5") as fp, h5py.File(d / "ser" / "flood.h5") as fs:
        assert set(fp) == set(fs) and {"arrival_time", "wet_duration"} <= set(fp)
        for name in fs:               # every layer, the arrival time included (a max of -t)
            a, b = fp[name][...], fs[name][...]
            assert np.array_equal(np.isnan(a), np.isnan(b)), name
            assert np.allclose(a[~np.isnan(a)], b[~np.isnan(b)], rtol=1e-10, atol=1e-12), name
    assert read_esri_ascii(d / "par" / "flood_max_depth.asc")[0].shape == (100, 3)


def test_restart_at_n_ranks_bit_for_bit(runs):
    case, d = runs
    ckpt = sorted((d / "par" / "checkpoints").glob("ckpt_*.h5"))[0]
    assert run_case(case, d / "restarted", comm=COMM, restart_path=ckpt, quiet=True) == 0
    if COMM.rank == 0:
        a, aa = read_state(d / "par" / "final.h5")
        b, ab = read_state(d / "restarted" / "final.h5")
        assert aa["step"] == ab["step"]
        for k in a:
            assert np.array_equal(a[k], b[k]), k
        with h5py.File(d / "par" / "flood.h5") as fa, h5py.File(d / "restarted" / "flood.h5") as fb:
            assert "wet_duration" in fa
            for name in fa:           # the maxima and the wet duration continue bit for bit
                assert np.array_equal(fa[name][...], fb[name][...], equal_nan=True), name


def test_a_damaged_checkpoint_is_refused_by_the_rank_checking_that_share(runs):
    """Every rank checks a share of a checkpoint (digests of its blocks, invariants of its rows,
    ids by their owner): a flipped byte in the last rank's block, or in the flood map's last
    columns, is found at N ranks, every rank exits 2 naming the dataset."""
    import shutil
    case, d = runs
    good = sorted((d / "par" / "checkpoints").glob("ckpt_*.h5"))[0]
    for name in ("fields/depth", "output/flood_max_depth"):
        bad = d / f"bad_{name.replace('/', '_')}.h5"
        if COMM.rank == 0:
            shutil.copy(good, bad)
            with h5py.File(bad, "r") as f:
                ds = f[name]
                at = ds.id.get_offset() + ds.dtype.itemsize * (int(np.prod(ds.shape)) - 2) + 3
            raw = bytearray(bad.read_bytes())
            raw[at] ^= 0x10
            bad.write_bytes(bytes(raw))
        COMM.Barrier()
        assert run_case(case, d / f"res_{bad.stem}", comm=COMM, restart_path=bad, quiet=True) == 2


@pytest.mark.skipif(not has_mpio(), reason="h5py without MPI: only the fallback exists")
def test_fallback_writes_the_same_file():
    d = shared_dir()
    rng = np.random.default_rng(COMM.rank)
    n = 5 + 3 * COMM.rank
    blocks = {"particles/depth": rng.random(n), "particles/xyz": rng.random((n, 3)),
              "particles/gid": np.arange(n, dtype=np.int64) + 100 * COMM.rank}
    for mode in (True, False):
        write_blocks(d / f"f{mode}.h5", COMM, blocks, attrs=dict(time=1.5),
                     extra={"particles/vertex": np.arange(3)}, parallel=mode)
    allb = COMM.gather(blocks, root=0)
    if COMM.rank == 0:
        with h5py.File(d / "fTrue.h5") as a, h5py.File(d / "fFalse.h5") as b:
            for k in blocks:
                want = np.concatenate([x[k] for x in allb])
                assert np.array_equal(a[k][...], want) and np.array_equal(b[k][...], want)
            assert a.attrs["time"] == b.attrs["time"] == 1.5
            assert np.array_equal(a["particles/vertex"][...], b["particles/vertex"][...])
        assert not list(d.glob(".*tmp*"))


def test_flood_map_in_strips_follows_rebalancing_and_restarts_at_another_rank_count():
    """The flood map held in strips (each rank its own columns and a margin): with the strips
    rebalanced every 3 steps it equals the 1-rank map, no rank holds the whole raster, and a
    checkpoint written at N ranks continues on 1 rank to the same map (each rank reads its own
    columns of the checkpoint)."""
    from parsw import config
    from parsw.floodmap import FloodMap
    d = shared_dir()
    case = d / "case.toml"
    if COMM.rank == 0:
        write_case(d, t_end=12.0, ckpt=6.0)
        text = case.read_text().replace("[run]", "[parallel]\nrebalance_every = 3\n[run]")
        case.write_text(text.replace("spacing = 10.0", "spacing = 5.0"))
    COMM.Barrier()
    c = config.load(case)
    fm = FloodMap(c, COMM, [-np.inf] + [2000.0 * (r + 1) / COMM.size for r in range(COMM.size - 1)] + [np.inf])
    held = COMM.allgather(fm.layers.shape[1])
    assert max(held) < fm.nx, (held, fm.nx)               # a window, not the whole raster
    assert run_case(case, d / "par", comm=COMM, quiet=True) == 0
    if COMM.rank == 0:
        assert run_case(case, d / "ser", comm=MPI.COMM_SELF, quiet=True) == 0
        ck = sorted((d / "par" / "checkpoints").glob("ckpt_*.h5"))[0]
        assert run_case(case, d / "res", comm=MPI.COMM_SELF, quiet=True, restart_path=ck) == 0
    COMM.Barrier()
    if COMM.rank != 0:
        return
    for other in ("ser", "res"):
        with h5py.File(d / "par" / "flood.h5") as fp, h5py.File(d / other / "flood.h5") as fs:
            for name in fs:
                a, b = fp[name][...], fs[name][...]
                assert np.array_equal(np.isnan(a), np.isnan(b)), (other, name)
                assert np.allclose(a[~np.isnan(a)], b[~np.isnan(b)], rtol=1e-9, atol=1e-9), (other, name)


def test_a_lake_over_a_bed_finishes_with_its_errors_at_n_ranks():
    """The scene's errors on rank 0 use the bed the state file carries (rank 0 holds only its
    strip of the well-balancing raster: evaluating it at every particle failed, Monai at 2 ranks)."""
    import json
    from tests.conftest import CASES
    d = shared_dir()
    code = run_case(CASES / "island_lake.toml", d / "lake", comm=COMM, quiet=True,
                    overrides=["particles.spacing=0.1", "particles.hsml_max_factor=2.0",
                               "run.t_end=0.05", "output.snapshot_every=0"])
    assert code == 0
    if COMM.rank == 0:
        s = json.loads((d / "lake" / "run.json").read_text())
        assert s["max_speed"] < 1e-10 and s["max_surface_deviation"] < 1e-10, s
