"""The binary cache of an ESRI ASCII grid (io/raster.py): windows and scans read from it equal
the grid's own parse, it is made once and remade when the grid changes, a lock left by a process
that died is taken over, and an unwritable cache folder leaves the grid parsed where it is read."""
import os
import time

import numpy as np
import pytest

from parsw.io import raster


def _grid(path, nx=37, ny=23, nodata=True, seed=0):
    rng = np.random.default_rng(seed)
    z = np.round(rng.normal(size=(ny, nx)), 6)
    if nodata:
        z[3, 5:9] = -9999.0
    lines = [f"ncols {nx}", f"nrows {ny}", "xllcorner 10.0", "yllcorner -4.0", "cellsize 0.5",
             "NODATA_value -9999"] + [" ".join(f"{v:.6g}" for v in row) for row in z]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def cached(tmp_path, monkeypatch):
    """Cache every grid (no size threshold) into a folder of the test's own."""
    monkeypatch.setenv("PARSW_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(raster, "CACHE_MIN_BYTES", 0)
    return tmp_path / "cache" / "grids"


def _parsed(path, monkeypatch, *window):
    """read_raster_window from the text itself (no cache)."""
    with monkeypatch.context() as m:
        m.setattr(raster, "CACHE_MIN_BYTES", 1 << 60)
        return raster.read_raster_window(path, *window), raster.scan(path)


@pytest.mark.parametrize("window", [(0, 37, 0, 23), (4, 11, 2, 19), (0, 37, 20, 23), (36, 37, 0, 1)])
def test_windows_and_scan_from_the_cache_equal_the_parse(tmp_path, cached, monkeypatch, window):
    p = _grid(tmp_path / "g.asc")
    want, found = _parsed(p, monkeypatch, *window)
    assert raster.scan(p) == found and found["nodata"]          # the scan made the cache
    assert len(list(cached.glob("*.npy"))) == 1
    with monkeypatch.context() as m:          # from now on the text is never parsed again
        m.setattr(raster, "_ascii_rows", lambda *a: pytest.fail("parsed again"))
        m.setattr(raster.np, "loadtxt", lambda *a, **k: pytest.fail("parsed again"))
        got = raster.read_raster_window(p, *window)
        assert raster.scan(p) == found
    assert got.shape == want.shape and np.array_equal(got, want, equal_nan=True)


def test_a_changed_grid_is_parsed_anew(tmp_path, cached, monkeypatch):
    p = _grid(tmp_path / "g.asc")
    first = raster.read_raster_window(p, 0, 37, 0, 23)
    time.sleep(0.01)
    _grid(p, seed=1)
    st = p.stat()
    os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))   # a later modification time
    again = raster.read_raster_window(p, 0, 37, 0, 23)
    want, _ = _parsed(p, monkeypatch, 0, 37, 0, 23)
    assert np.array_equal(again, want, equal_nan=True)
    assert not np.array_equal(again, first, equal_nan=True)


def test_a_stale_lock_is_taken_over(tmp_path, cached, monkeypatch):
    p = _grid(tmp_path / "g.asc")
    raster.read_raster_window(p, 0, 1, 0, 1)
    name = next(cached.glob("*.npy")).stem
    for f in cached.glob(f"{name}.*"):
        f.unlink()
    lock = cached / f"{name}.lock"
    lock.write_text("")
    old = time.time() - 2 * raster.CACHE_STALE_S
    os.utime(lock, (old, old))
    got = raster.read_raster_window(p, 0, 37, 0, 23)
    want, _ = _parsed(p, monkeypatch, 0, 37, 0, 23)
    assert np.array_equal(got, want, equal_nan=True) and not lock.exists()


def test_an_unwritable_cache_folder_leaves_the_grid_parsed_where_read(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("PARSW_CACHE_DIR", str(blocker))
    monkeypatch.setattr(raster, "CACHE_MIN_BYTES", 0)
    p = _grid(tmp_path / "g.asc")
    assert raster.grid_cache(p) is None
    want, found = _parsed(p, monkeypatch, 2, 9, 1, 5)
    assert np.array_equal(raster.read_raster_window(p, 2, 9, 1, 5), want, equal_nan=True)
    assert raster.scan(p) == found


def test_a_bad_grid_gives_the_scans_message_and_no_cache(tmp_path, cached, monkeypatch):
    p = _grid(tmp_path / "g.asc")
    p.write_text(p.read_text() + "1 2 3\n")          # a row too many, and too short
    with monkeypatch.context() as m:
        m.setattr(raster, "CACHE_MIN_BYTES", 1 << 60)
        with pytest.raises(raster.RasterError) as plain:
            raster.scan(p)
    with pytest.raises(raster.RasterError) as via_cache:
        raster.scan(p)
    assert str(via_cache.value) == str(plain.value)
    assert not list(cached.glob("*.npy")) and not list(cached.glob("*.json"))
