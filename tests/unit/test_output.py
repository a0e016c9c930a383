"""Run output (1 rank): snapshots read back by meshio's XDMF reader, gauges against interpolation
of the saved particles, the flood map, checkpoint/restart bit for bit, refusal of bad
checkpoints, SIGKILL leaving earlier files whole, and the progress reports."""
import io
import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from parsw import config
from parsw.cli import run_case
from parsw.io.raster import read_esri_ascii
from parsw.gauges import read_gauges_csv
from parsw.io.state import read_state
from parsw.progress import Progress
from parsw.sampling import interpolate
from tests.conftest import ROOT
from tests.output_case import write_case

meshio = pytest.importorskip("meshio")


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("full")
    case = write_case(d)
    assert run_case(case, d / "out", quiet=True) == 0
    return case, d / "out"


def test_snapshots_open_in_an_independent_xdmf_reader(full_run):
    case, out = full_run
    final, attrs = read_state(out / "final.h5")
    with meshio.xdmf.TimeSeriesReader(out / "snapshots.xdmf") as r:
        r.read_points_cells()
        times = [r.read_data(k)[0] for k in range(r.num_steps)]
        _, last, _ = r.read_data(r.num_steps - 1)
    assert times == pytest.approx([0.0, 2.5, 5.0, 7.5, 10.0])
    m = meshio.read(out / "snapshots" / "snap_000004.xdmf")     # the last one, complete
    n = final["gid"].size
    assert m.points.shape == (n, 3)
    assert m.cells[0].type == "vertex" and len(m.cells[0].data) == n
    order = np.argsort(m.point_data["gid"])
    assert np.array_equal(m.point_data["gid"][order], final["gid"])
    assert np.array_equal(m.points[order, 0], final["x"])
    assert np.array_equal(m.points[order, 1], final["y"])
    assert np.array_equal(m.point_data["depth"][order], final["depth"])
    assert np.array_equal(m.point_data["velocity"][order, 0], final["vx"])
    assert np.array_equal(m.point_data["volume"][order], final["volume"])
    assert np.array_equal(m.point_data["hsml"][order], final["hsml"])
    assert set(np.unique(m.point_data["rank"])) == {0}
    assert np.array_equal(m.point_data["speed"][order], np.hypot(final["vx"], final["vy"]))
    assert np.allclose(m.point_data["bed"], 0.0)                  # a flat bed
    assert np.array_equal(m.point_data["eta"], m.point_data["depth"] + m.point_data["bed"])
    for k in ("depth", "eta", "bed", "speed", "velocity", "rank", "gid"):
        assert last[k].shape[0] == n
    assert not list(out.rglob(".*tmp*"))


def test_final_state_opens_through_its_xdmf_index(full_run):
    case, out = full_run
    final, _ = read_state(out / "final.h5")
    m = meshio.read(out / "final.xdmf")
    n = final["gid"].size
    assert m.points.shape == (n, 3) and len(m.cells[0].data) == n
    assert np.array_equal(m.points[:, 0], final["x"]) and np.array_equal(m.points[:, 2], final["depth"])
    assert "vertex" not in final and "xyz" not in final          # read_state gives the fields
    for k in ("vx", "vy", "depth", "hsml", "volume", "gid"):
        assert np.array_equal(m.point_data[k], final[k]), k


def test_gauges_read_the_interpolated_particles(full_run):
    case_path, out = full_run
    case = config.load(case_path)
    names, t, val = read_gauges_csv(out / "gauges.csv")
    assert names == ["reservoir", "front", "edge", "dry"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(10.0) and np.all(np.diff(t) > 0)
    final, _ = read_state(out / "final.h5")
    px = np.array([case.gauges[g][0] for g in names])
    py = np.array([case.gauges[g][1] for g in names])
    h, u, v = interpolate(case, final, px, py)
    with h5py.File(out / "gauges.h5") as f:
        exact = np.array([[f[g]["depth"][-1], f[g]["vx"][-1]] for g in names])
    assert exact[:, 0] == pytest.approx(h, rel=1e-12, abs=1e-14)
    assert exact[:, 1] == pytest.approx(u, rel=1e-12, abs=1e-14)
    assert val[-1, :, 1] == pytest.approx(h, rel=1e-9, abs=1e-12)     # the CSV: 10 digits
    assert val[0, 0, 1] == pytest.approx(10.0, rel=1e-6)            # still reservoir at t = 0
    assert np.all(val[:, 3, 1] == 0.0) and np.all(val[:, 3, 0] == 0.0)   # the dry gauge
    assert val[0, 1, 1] == 0.0 and val[-1, 1, 1] > 1.0                 # the front arrives
    assert val[-1, 1, 2] > 5.0
    with h5py.File(out / "gauges.h5") as f:
        assert np.allclose(f["time"][...], t, rtol=1e-9)
        assert np.allclose(f["front/depth"][...], val[:, 1, 1], rtol=1e-9, atol=1e-12)
        assert f["front"].attrs["x"] == 1100.0


def test_flood_map_holds_the_maxima(full_run):
    case_path, out = full_run
    a, x0, y0, cell = read_esri_ascii(out / "flood_max_depth.asc")
    e, *_ = read_esri_ascii(out / "flood_max_eta.asc")
    assert cell == 20.0 and (x0, y0) == (0.0, 0.0) and a.shape == (100, 3)
    xc = x0 + (np.arange(a.shape[0]) + 0.5) * cell
    assert np.allclose(a[xc < 600], 10.0, rtol=1e-3)          # the reservoir, never higher
    assert np.all(np.isnan(a[xc > 1400]))                     # never wet at t <= 10 s
    # flooded below the dam: a cell's maximum is Ritter's depth at its upstream edge at t = 10 s
    from parsw.analytic import stoker
    below = (xc > 1000) & (xc < 1100)
    ritter, _ = stoker(xc[below] - 0.5 * cell, 10.0, 1000.0, 10.0, 0.0)
    assert np.allclose(a[below].max(axis=1), ritter, rtol=0.1)
    assert np.array_equal(np.isnan(a), np.isnan(e))
    with h5py.File(out / "flood.h5") as f:
        full = f["max_depth"][...].T                  # full precision; the grid has 6 digits
    assert np.array_equal(np.isnan(full), np.isnan(a))
    assert np.allclose(full[~np.isnan(a)], a[~np.isnan(a)], rtol=1e-5)
    a = full
    # the maximum over the run is at least the depth any snapshot puts in the cell
    for k in range(5):
        with h5py.File(out / "snapshots" / f"snap_{k:06d}.h5") as f:
            x, d = f["particles/xyz"][:, 0], f["particles/depth"][...]
        ix = np.minimum((x / cell).astype(int), a.shape[0] - 1)
        iy = np.minimum((f_y(out, k) / cell).astype(int), a.shape[1] - 1)
        assert np.all(d <= a[ix, iy] + 1e-12)


def f_y(out, k):
    with h5py.File(out / "snapshots" / f"snap_{k:06d}.h5") as f:
        return f["particles/xyz"][:, 1]


def _finals_equal(a, b):
    fa, aa = read_state(a)
    fb, ab = read_state(b)
    assert aa["step"] == ab["step"] and aa["time"] == ab["time"]
    for k in fa:
        assert np.array_equal(fa[k], fb[k]), k


def test_flood_map_speed_hazard_and_arrival(full_run):
    # Ritter below the dam at t <= 10 s: the front arrives at x when 2 c0 t = x - 1000 (a cell
    # reads the first time its depth exceeded 1 cm, a little after the tip), upstream cells are
    # wet from t = 0; speed and depth x speed are the maxima of the particles' own values
    case_path, out = full_run
    arr, x0, _, cell = read_esri_ascii(out / "flood_arrival_time.asc")
    sp, *_ = read_esri_ascii(out / "flood_max_speed.asc")
    hz, *_ = read_esri_ascii(out / "flood_max_depth_speed.asc")
    d, *_ = read_esri_ascii(out / "flood_max_depth.asc")
    xc = x0 + (np.arange(arr.shape[0]) + 0.5) * cell
    assert np.array_equal(np.isnan(arr), np.isnan(d))             # wet once = arrived
    assert np.all(arr[xc < 900] == 0.0)                            # the reservoir: at t = 0
    c0 = np.sqrt(9.81 * 10.0)
    front = (xc > 1000) & np.isfinite(arr).all(axis=1)
    assert front.sum() >= 5
    tip = (xc[front] - 0.5 * cell - 1000.0) / (2 * c0)              # the exact tip's arrival
    first = arr[front].min(axis=1)
    assert np.all(first >= tip) and np.all(first <= 10.0)          # not before the exact tip
    assert np.all(np.diff(first) >= 0) and first[-1] > first[0] + 5.0    # later downstream
    assert np.nanmax(sp) < 2.5 * c0 and np.nanmax(sp) > c0         # the front runs at ~2 c0
    assert np.all(hz[np.isfinite(hz)] <= (d * sp)[np.isfinite(hz)] * (1 + 1e-5) + 1e-6)
    with h5py.File(out / "flood.h5") as f:
        assert set(f) == {"max_depth", "max_eta", "max_speed", "max_depth_speed", "arrival_time",
                          "wet_duration", "hazard_aidr", "hazard_rating", "hazard_rating_class"}
        assert f["arrival_time"].attrs["unit"] == "s"


def test_flood_map_wet_duration(full_run):
    # the reservoir is wet the whole run: t_end (the sum of every step's dt); below the dam a cell
    # is wet from the front's passage on (Ritter: it never dries by 10 s), so its duration is
    # shorter downstream, about t_end less the arrival (the wet mask reaches a smoothing length
    # around the wet particles, the arrival's footprint half a spacing: at most a cell ahead)
    case_path, out = full_run
    with h5py.File(out / "flood.h5") as f:
        dur, arr = f["wet_duration"][...].T, f["arrival_time"][...].T
        assert f["wet_duration"].attrs["unit"] == "s"
        assert "arrival_depth" in f["wet_duration"].attrs["meaning"]
    asc, x0, _, cell = read_esri_ascii(out / "flood_wet_duration.asc")
    assert np.array_equal(np.isnan(asc), np.isnan(arr))            # NODATA where never arrived
    assert np.allclose(asc[~np.isnan(asc)], dur[~np.isnan(dur)], rtol=1e-5)
    xc = x0 + (np.arange(dur.shape[0]) + 0.5) * cell
    assert np.all(dur[xc < 900] == pytest.approx(10.0, rel=1e-12))  # the reservoir: all of t_end
    front = (xc > 1000) & np.isfinite(arr).all(axis=1)
    assert front.sum() >= 5
    d, a = dur[front], arr[front]
    assert np.all(d > 0) and np.all(d <= 10.0 * (1 + 1e-12))
    first = d.max(axis=1)
    assert np.all(np.diff(first) <= 1e-12) and first[0] > first[-1] + 5.0     # later downstream
    # no holes behind the front: the duration is the time since the front came, within a cell's
    # passage (the front runs at about 2 c0: a 20 m cell in 0.3 s; a step is at most 0.66 s)
    prev = np.concatenate([[0.0], a.min(axis=1)[:-1]])             # the upstream cell's arrival
    assert np.all(first >= 10.0 - a.min(axis=1) - 1e-9)
    assert np.all(first <= 10.0 - prev + 0.7)


def vtk_read(path):
    """VTK's own XDMF reader (what ParaView uses): the dataset it makes of an index."""
    xdmf2 = pytest.importorskip("vtkmodules.vtkIOXdmf2")
    r = xdmf2.vtkXdmfReader()
    r.SetFileName(str(path))
    r.Update()
    return r.GetOutputDataObject(0)


def test_xdmf_indexes_open_in_vtk(full_run):
    # snapshots.xdmf (a time series), final.xdmf and flood.xdmf open in VTK's XDMF reader with
    # their fields and sizes; flood.xdmf: the raster's cells as quadrilaterals, a layer per cell
    from vtkmodules.util.numpy_support import vtk_to_numpy
    case, out = full_run
    final, _ = read_state(out / "final.h5")
    n = final["gid"].size
    for name, fields in (("final.xdmf", set(final) - {"bed"}),     # (bed: read_state derives it)
                         ("snapshots.xdmf", {"depth", "eta", "bed", "speed", "velocity", "gid"})):
        o = vtk_read(out / name)
        pd = o.GetPointData()
        got = {pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())}
        assert fields <= got, name
        if name == "final.xdmf":
            assert o.GetNumberOfPoints() == n and o.GetNumberOfCells() == n
            gid = vtk_to_numpy(pd.GetArray("gid"))
            assert np.array_equal(np.sort(gid), np.sort(final["gid"]))
    o = vtk_read(out / "flood.xdmf")
    assert o.GetClassName() == "vtkUnstructuredGrid"
    with h5py.File(out / "flood.h5") as f:
        ny, nx = f["max_depth"].shape
        x0, y0, cell = f.attrs["x0"], f.attrs["y0"], f.attrs["cell"]
        assert o.GetNumberOfCells() == nx * ny and (nx, ny) == (100, 3)
        assert o.GetBounds() == pytest.approx((x0, x0 + nx * cell, y0, y0 + ny * cell, 0, 0))
        cd = o.GetCellData()
        assert {cd.GetArrayName(i) for i in range(cd.GetNumberOfArrays())} == set(f)
        for name in f:                # cell j nx + i: the (ny, nx) dataset in C order
            assert np.array_equal(vtk_to_numpy(cd.GetArray(name)), f[name][...].ravel(),
                                  equal_nan=True), name


def test_restart_continues_bit_for_bit(full_run, tmp_path):
    case, out = full_run
    ckpts = sorted((out / "checkpoints").glob("ckpt_*.h5"))
    assert len(ckpts) == 2          # t = 4 and 8
    res = tmp_path / "restarted"
    assert run_case(case, res, restart_path=ckpts[0], quiet=True) == 0
    _finals_equal(out / "final.h5", res / "final.h5")
    # gauges and flood map continue too
    assert np.array_equal(np.loadtxt(out / "gauges.csv", delimiter=",", skiprows=1),
                          np.loadtxt(res / "gauges.csv", delimiter=",", skiprows=1))
    assert (out / "flood_max_depth.asc").read_text() == (res / "flood_max_depth.asc").read_text()
    with h5py.File(out / "flood.h5") as a, h5py.File(res / "flood.h5") as b:
        for name in a:
            assert np.array_equal(a[name][...], b[name][...], equal_nan=True), name


def test_restart_reads_checkpoints_written_before_the_volume_rename(full_run, tmp_path):
    # the particle field `volume` was called `mass` in older files: they restart the same
    import shutil
    case, out = full_run
    old = tmp_path / "old.h5"
    shutil.copy(sorted((out / "checkpoints").glob("ckpt_*.h5"))[0], old)
    with h5py.File(old, "r+") as f:
        f.move("fields/volume", "fields/mass")
        names = f["_digests/names"]            # its digest under the old name
        names[...] = [b"fields/mass" if n == b"fields/volume" else n for n in names[...]]
    res = tmp_path / "restarted"
    assert run_case(case, res, restart_path=old, quiet=True) == 0
    _finals_equal(out / "final.h5", res / "final.h5")


def test_restart_continues_bit_for_bit_through_redistributions(tmp_path):
    # redistribution every 7 steps changes the particle count and the ids mid-run; a restart
    # from a checkpoint between two redistributions ends in the same state
    case = write_case(tmp_path)
    case.write_text(case.read_text() + "[redistribution]\nevery = 7\n")
    out = tmp_path / "out"
    assert run_case(case, out, quiet=True) == 0
    summary = json.loads((out / "run.json").read_text())
    assert summary["redistributions"] >= 2
    ckpts = sorted((out / "checkpoints").glob("ckpt_*.h5"))
    res = tmp_path / "restarted"
    assert run_case(case, res, restart_path=ckpts[0], quiet=True) == 0
    _finals_equal(out / "final.h5", res / "final.h5")


def _cli(*args, cwd):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "parsw", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def test_bad_checkpoints_are_refused(full_run, tmp_path):
    case, out = full_run
    good = sorted((out / "checkpoints").glob("ckpt_*.h5"))[0]
    truncated = tmp_path / "truncated.h5"
    truncated.write_bytes(good.read_bytes()[:5000])
    other = write_case(tmp_path, name="other.toml")
    other.write_text(other.read_text().replace("spacing = 10.0", "spacing = 12.5"))
    missing = tmp_path / "missing.h5"
    missing.write_bytes(good.read_bytes())
    with h5py.File(missing, "a") as f:
        del f["fields/depth"]
    for ckpt, case_file, words in [
            (truncated, case, ["truncated.h5", "not a readable checkpoint"]),
            (good, other, ["made for another case", "[particles] spacing = 10.0 in the checkpoint, 12.5 here"]),
            (missing, case, ["incompatible checkpoint", "missing depth"]),
            (tmp_path / "nope.h5", case, ["no such checkpoint"])]:
        res = tmp_path / f"res_{ckpt.stem}_{case_file.stem}"
        r = _cli("run", str(case_file), "--out", str(res), "--restart", str(ckpt), "--quiet", cwd=tmp_path)
        assert r.returncode == 2, r.stderr
        assert "Traceback" not in r.stderr
        for w in words:
            assert w in r.stderr, r.stderr
        assert not (res / "final.h5").exists()


def _damaged(good, path, how):
    """A copy of checkpoint `good` damaged by how(h5py file) (digests recomputed if asked)."""
    import shutil
    from parsw.io.parallel_h5 import crc32
    shutil.copy(good, path)
    with h5py.File(path, "r+") as f:
        name, a, redigest = how(f)
        if name is not None:
            f[name][...] = a
            if redigest:                  # a consistent file that breaks an invariant
                counts = f["ranks/counts"][...]
                edges = np.concatenate([[0], np.cumsum(counts)])
                f[name].attrs["crc32"] = np.array([crc32(a[edges[r]:edges[r + 1]])
                                                   for r in range(len(counts))], dtype=np.int64)
    return path


def test_damaged_checkpoints_are_refused_naming_the_dataset(full_run, tmp_path):
    from parsw.io.checkpoint import CheckpointError, check_checkpoint
    case, out = full_run
    good = sorted((out / "checkpoints").glob("ckpt_*.h5"))[0]
    check_checkpoint(good, config.load(case))
    # one flipped byte inside the data of fields/depth (found through its file offset)
    flipped = tmp_path / "flipped.h5"
    flipped.write_bytes(good.read_bytes())
    with h5py.File(flipped, "r") as f:
        at = f["fields/depth"].id.get_offset() + 8 * 7 + 3
    raw = bytearray(flipped.read_bytes())
    raw[at] ^= 0x10
    flipped.write_bytes(bytes(raw))

    def dup_gid(f):
        g = f["fields/gid"][...]
        g[1] = g[0]
        return "fields/gid", g, True

    def nan_depth(f):
        d = f["fields/depth"][...]
        d[3] = np.nan
        return "fields/depth", d, True

    def negative_volume(f):
        v = f["fields/volume"][...]
        v[2] = -v[2]
        return "fields/volume", v, True

    def swapped_counts(f):
        c = f["ranks/counts"][...]
        return "ranks/counts", c + 1, False

    cases = [(flipped, ["fields/depth", "do not match their digests"]),
             (_damaged(good, tmp_path / "gid.h5", dup_gid), ["fields/gid", "duplicate global ids"]),
             (_damaged(good, tmp_path / "nan.h5", nan_depth), ["fields/depth", "not finite at row 3"]),
             (_damaged(good, tmp_path / "vol.h5", negative_volume), ["fields/volume", "expected > 0"]),
             (_damaged(good, tmp_path / "counts.h5", swapped_counts), ["do not hold the"])]
    for path, words in cases:
        with pytest.raises(CheckpointError) as e:
            check_checkpoint(path, config.load(case))
        for w in words:
            assert w in str(e.value), str(e.value)
    # and through the command line: exit 2, no traceback, nothing written
    r = _cli("run", str(case), "--out", str(tmp_path / "res"), "--restart", str(flipped), "--quiet",
             cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "fields/depth" in r.stderr, r.stderr
    assert not (tmp_path / "res" / "final.h5").exists()


def test_sigkill_leaves_earlier_checkpoints_whole(tmp_path):
    case = write_case(tmp_path, t_end=200.0, ckpt=1.0)
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "parsw", "run", str(case), "--out", str(out),
                             "--quiet"], cwd=tmp_path, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 240
        while time.time() < deadline and len(list((out / "checkpoints").glob("ckpt_*.h5"))) < 3:
            time.sleep(0.05)
        time.sleep(0.3)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    ckpts = sorted((out / "checkpoints").glob("ckpt_*.h5"))
    assert len(ckpts) >= 3
    from parsw.io.checkpoint import check_checkpoint
    c = config.load(case)
    for p in ckpts:                 # every file under its final name is complete and usable
        check_checkpoint(p, c)
    for p in sorted((out / "snapshots").glob("snap_*.h5")):
        with h5py.File(p) as f:
            assert f["particles/depth"].shape[0] == f["particles/gid"].shape[0] > 0
    # and the run goes on from the latest one
    res = tmp_path / "again"
    short = write_case(tmp_path, t_end=float(h5py.File(ckpts[-1])["/"].attrs["time"]) + 1.0,
                       ckpt=1.0, name="short.toml")
    assert run_case(short, res, restart_path=ckpts[-1], quiet=True) == 0


class _Sim:
    class domain:
        rank, size, comm = 0, 1, None

        class boundaries:           # no buffer side: the last line carries no ledger
            buffers = ()

    def __init__(self):
        self.t, self.step = 0.0, 0

    def count(self):
        return 7


def test_progress_reports_every_few_seconds_not_every_step():
    buf = io.StringIO()
    p = Progress(10.0, every=0.05, stream=buf, live=False)
    sim = _Sim()
    start = time.perf_counter()
    while time.perf_counter() - start < 0.3:
        sim.t += 0.001
        sim.step += 1
        p(sim, 0.001)
    p.close(sim)
    lines = buf.getvalue().splitlines()
    assert sim.step > 100 and 3 <= len(lines) <= 9
    assert "ETA" in lines[-1] and "7 particles" in lines[-1] and "\r" not in buf.getvalue()
    live = io.StringIO()
    q = Progress(10.0, every=0.0, stream=live, live=True)
    q(sim, 0.001)
    q.close(sim)
    assert live.getvalue().startswith("\r[") and live.getvalue().endswith("\n")


def test_measured_record_reader_and_pictures(full_run, tmp_path):
    from parsw.io.measured import read_gauge_table
    names, t, v = read_gauge_table(ROOT / "cases/data/conical_island_bp6/ts2b.txt")
    assert names == ["G1", "G2", "G3", "G4", "G6", "G9", "G16", "G22"]
    assert t[0] == 20.0 and t[-1] == pytest.approx(80.0, abs=0.05)
    assert np.allclose(np.diff(t), 0.04, atol=1e-6) and v.shape == (t.size, 8)
    assert 0.01 < v[:, 4].max() < 0.2            # G6 peak of the order of H = 3 cm (metres)
    bad = tmp_path / "bad.txt"
    bad.write_text("no table here\n1 2 3\n")
    with pytest.raises(ValueError, match="bad.txt.*Time"):
        read_gauge_table(bad)
    case, out = full_run
    r = _cli("plot", str(out / "snapshots" / "snap_000002.h5"), "--out", str(tmp_path / "map.png"),
             cwd=tmp_path)
    assert r.returncode == 0 and (tmp_path / "map.png").stat().st_size > 10000, r.stderr
    r = _cli("plot-gauges", str(out / "gauges.csv"), "--measured",
             str(ROOT / "cases/data/conical_island_bp6/ts2b.txt"), "--shift", "22",
             "--out", str(tmp_path / "g.png"), cwd=tmp_path)
    assert r.returncode == 0 and (tmp_path / "g.png").stat().st_size > 10000, r.stderr
    r = _cli("plot-gauges", str(out / "gauges.csv"), "--measured", str(bad), cwd=tmp_path)
    assert r.returncode == 2 and "Time" in r.stderr and "Traceback" not in r.stderr


def test_eta_does_not_count_the_first_step(monkeypatch):
    # a first step that takes 1 s (JIT compilation), then 0.1 s of simulated time per 10 ms of
    # wall: the ETA to t = 10 s is ~1 s, not the ~10 s a rate from the start would give
    clock = [0.0]
    monkeypatch.setattr(time, "perf_counter", lambda: clock[0])
    buf = io.StringIO()
    p = Progress(10.0, every=1e9, stream=buf, live=False)
    sim = _Sim()
    clock[0] += 1.0
    sim.t, sim.step = 0.1, 1
    p(sim, 0.1)
    for _ in range(9):
        clock[0] += 0.01
        sim.t += 0.1
        sim.step += 1
        p(sim, 0.1)
    p.report(sim, 0.1)
    eta = float(buf.getvalue().split("ETA")[-1].split()[0])
    assert eta == pytest.approx(0.1 * (10.0 - sim.t) / 1.0 * 1.0, rel=0.05) and eta < 2.0, eta


def test_plot_takes_an_xdmf_index(full_run, tmp_path):
    case, out = full_run
    r = _cli("plot", str(out / "snapshots.xdmf"), "--out", str(tmp_path / "last.png"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "last.png").stat().st_size > 1000


def test_plot_draws_the_field_asked_for_and_flood_layers(full_run, tmp_path):
    """`parsw plot --field`: speed of the final state, the arrival time of flood.h5; an unknown
    field or layer is refused naming the ones there are (exit 2); the picture depends on the
    field."""
    from parsw.plot import plot_snapshot
    case, out = full_run
    for src, field in (("final.h5", "speed"), ("final.h5", "hazard"), ("flood.h5", "arrival_time")):
        png = tmp_path / f"{field}.png"
        r = _cli("plot", str(out / src), "--field", field, "--out", str(png), cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        assert png.stat().st_size > 1000
    r = _cli("plot", str(out / "flood.h5"), "--field", "nope", cwd=tmp_path)
    assert r.returncode == 2 and "max_depth" in r.stderr and "arrival_time" in r.stderr
    r = _cli("plot", str(out / "final.h5"), "--field", "nope", cwd=tmp_path)
    assert r.returncode == 2 and "depth, eta, speed" in r.stderr
    plot_snapshot(tmp_path / "d.png", out / "final.h5", "depth")
    plot_snapshot(tmp_path / "s.png", out / "final.h5", "speed")
    assert (tmp_path / "d.png").read_bytes() != (tmp_path / "s.png").read_bytes()


def test_version_and_dry_run(tmp_path):
    from parsw import __version__
    r = _cli("--version", cwd=tmp_path)
    assert r.returncode == 0 and f"parsw {__version__}" in r.stdout
    r = _cli("run", str(ROOT / "cases/conical_island.toml"), "--dry-run", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for words in ("valid", "68800 particles", "memory", "momentum: eta_gradient", "elliptic",
                  "well-balancing on", "redistribution: every 20 steps", "8 gauge(s)"):
        assert words in r.stdout, r.stdout
    assert not (tmp_path / "out").exists()                 # nothing written
    r = _cli("run", str(ROOT / "cases/conical_island.toml"), "--dry-run", "--set",
             "particles.hsml_factor=9", cwd=tmp_path)
    assert r.returncode == 2 and "hsml_factor" in r.stderr


def test_the_pictures_bed_contours_read_the_dem_a_few_columns_at_a_time(tmp_path, monkeypatch):
    # a 400 x 60 cell DEM under a 2D case: the contour grid (160 x 160 points) is read line by
    # line in tiles, so the picture never holds the whole DEM (bathymetry.DemRaster)
    from parsw.bathymetry import dem_source
    from parsw.plot import _bed_map
    nx, ny = 400, 60
    rows = "\n".join(" ".join(f"{0.001 * i + 0.01 * j:.4f}" for i in range(nx))
                     for j in range(ny - 1, -1, -1))                # rows from the north
    (tmp_path / "wide.asc").write_text(f"ncols {nx}\nnrows {ny}\nxllcorner 0\nyllcorner 0\n"
                                       f"cellsize 1\n{rows}\n")
    monkeypatch.chdir(tmp_path)
    text = ('[case]\ndim = 2\nscene = "lake"\n[domain]\nx = [0.0, 400.0]\ny = [0.0, 60.0]\n'
            '[bed]\ndem = "wide.asc"\n[lake]\neta = 0.5\n[particles]\nspacing = 2.0\n'
            '[run]\nt_end = 1.0\n')
    X, Y, B, _ = _bed_map(text)
    assert B.shape == X.shape == (160, 160)
    i, j = 80, 40
    assert B[i, j] == pytest.approx(0.001 * (X[i, j] - 0.5) + 0.01 * (Y[i, j] - 0.5), abs=1e-9)
    src = dem_source(tmp_path / "wide.asc")
    assert src.cells_held < 0.25 * nx * ny
