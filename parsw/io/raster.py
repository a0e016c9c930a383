"""Raster files: ESRI ASCII grids (read and write) and GeoTIFF (read and write, with rasterio). One array
convention everywhere in parsw: z[ix, iy], ix along x (west to east), iy along y (south to north),
NaN where the file says NODATA; (x0, y0) the centre of cell [0, 0].

An ESRI ASCII grid of at least CACHE_MIN_BYTES is parsed once: the first pass through it (the
case check's scan, or the first window read) writes its values as a binary .npy (rows from the
north, NaN for NODATA) and what the scan found (.json) into the cache folder (a run's: <output
folder>/cache, set by parsw run (use_cache_folder); PARSW_CACHE_DIR/grids instead where that is
set, e.g. one folder shared by the runs of a study; none: no cache), a file per grid, named by its
path and valid while the grid's size and modification time are those recorded; every later scan
and window, in this process or another, reads that: a window is its rows' runs of columns, never
the whole file. Where several processes start together one parses (a lock file beside the cache,
kept fresh while it works) and the others wait for it. Without a cache folder, or one that cannot
be written, the grid is parsed where it is read, as a GeoTIFF is always read (by windows)."""
import hashlib
import json
import os
import time
from pathlib import Path

import numpy as np

from parsw.io.atomic import atomic_path, open_for_writing

NODATA = -9999.0


def plain(v):
    """A number as text that reads back exactly in any tool: repr(float(v)), so that a numpy
    scalar (whose repr under numpy 2 is `np.float64(...)`) is written as a plain number. Used
    for every number parsw writes into a file header, an XDMF index or an override string."""
    return repr(float(v))


class RasterError(ValueError):
    """A raster file cannot be read; the message names the file and what was expected."""


def read_raster(path, what=None):
    """(z, x0, y0, cell) of an ESRI ASCII grid (.asc, any other suffix) or a GeoTIFF (.tif,
    .tiff; needs rasterio). Raises RasterError naming the file (and `what` it is: "DEM", ...)."""
    path = Path(path)
    if not path.is_file():        # a FIFO or a device is refused unopened: reading may not end
        raise RasterError(f"{path}: " + ("not a regular file; expected a " if path.exists()
                                          else "no such ") + f"{what + ' ' if what else ''}file")
    if path.suffix.lower() in (".tif", ".tiff"):
        return _read_geotiff(path)
    return _read_esri_ascii(path)


def raster_header(path, what=None):
    """(nx, ny, x0, y0, cell) of a raster file without its values (x0, y0: the centre of cell
    [0, 0]). Raises RasterError naming the file."""
    path = Path(path)
    if not path.is_file():        # a FIFO or a device is refused unopened: reading may not end
        raise RasterError(f"{path}: " + ("not a regular file; expected a " if path.exists()
                                          else "no such ") + f"{what + ' ' if what else ''}file")
    if path.suffix.lower() in (".tif", ".tiff"):
        try:
            import rasterio   # optional (parsw[geo]): GeoTIFF only
        except ImportError:
            raise RasterError(f"{path}: a GeoTIFF needs rasterio (pip install rasterio), "
                              "or convert it to an ESRI ASCII grid") from None
        try:
            with rasterio.open(path) as src:
                tr, w, h = src.transform, src.width, src.height
        except rasterio.errors.RasterioError as e:
            raise RasterError(f"{path}: not a readable GeoTIFF ({e})") from None
        if tr.b != 0.0 or tr.d != 0.0:
            raise RasterError(f"{path}: expected a north-up raster (no rotation in its transform)")
        if not (np.isfinite(tr.a) and tr.a != 0.0):
            raise RasterError(f"{path}: expected a positive cell size in its transform")
        if abs(abs(tr.a) - abs(tr.e)) > 1e-9 * abs(tr.a):
            raise RasterError(f"{path}: expected square cells")
        cell = abs(tr.a)
        y0 = (tr.f + tr.e * h if tr.e < 0 else tr.f) + 0.5 * cell
        return w, h, tr.c + 0.5 * cell, y0, cell
    head, _ = _ascii_header(path)
    nc, nr, cell = int(head["ncols"]), int(head["nrows"]), head["cellsize"]
    if not (np.isfinite(cell) and cell > 0):
        raise RasterError(f"{path}: cellsize = {cell:g}; expected a positive cell size")
    x0, y0 = _ascii_origin(path, head, cell)
    return nc, nr, x0, y0, cell


def column_span(x0, cell, nx, x_lo, x_hi, pad):
    """(a, b): the raster columns a .. b - 1 (cell centres x0 + i cell, nx of them) that cover
    [x_lo, x_hi] with a bilinear stencil, `pad` columns more either side, clipped to the raster
    (an infinite bound: to its end)."""
    a = 0 if not np.isfinite(x_lo) else int(np.floor((x_lo - x0) / cell)) - pad
    b = nx if not np.isfinite(x_hi) else int(np.floor((x_hi - x0) / cell)) + 2 + pad
    a = min(max(a, 0), nx - 1)
    return a, min(max(b, a + 1), nx)


def read_raster_window(path, ix0, ix1, iy0, iy1):
    """z[ix0:ix1, iy0:iy1] of a raster file (the z[ix, iy] convention, iy from the south), NaN
    for NODATA, reading only those rows and columns (GeoTIFF: a window; ESRI ASCII: the rows in
    the band, the columns kept)."""
    path = Path(path)
    nx, ny, *_ = raster_header(path)
    r0, r1 = ny - iy1, ny - iy0                   # file rows run from the north
    if path.suffix.lower() in (".tif", ".tiff"):
        import rasterio   # optional (parsw[geo]): GeoTIFF only
        from rasterio.windows import Window
        with rasterio.open(path) as src:
            flip = src.transform.e < 0
            row_off = r0 if flip else iy0
            band = src.read(1, window=Window(ix0, row_off, ix1 - ix0, iy1 - iy0)).astype(float)
            nodata = src.nodata
        if nodata is not None:
            band[band == nodata] = np.nan
        return (band[::-1] if flip else band).T.copy()
    cache = grid_cache(path)
    if cache is not None:
        return cache.window(ix0, ix1, r0, r1)
    head, skip = _ascii_header(path)
    try:
        with open(path) as f:
            for _ in range(skip + r0):
                f.readline()
            rows = np.loadtxt(f, ndmin=2, max_rows=r1 - r0, usecols=range(ix0, ix1))
    except (OSError, ValueError):
        raise RasterError(f"{path}: rows {r0}..{r1} cannot be read as numbers") from None
    z = rows[::-1].T.copy()
    if "nodata_value" in head:
        z[z == head["nodata_value"]] = np.nan
    return z


CACHE_MIN_BYTES = 256 * 1024    # an ASCII grid smaller than this is parsed where it is read
CACHE_STALE_S = 60.0            # a lock not refreshed for this long is abandoned: taken over
CACHE_VERSION = 1


_CACHE_FOLDER = [None]          # this process's cache folder (use_cache_folder)


def use_cache_folder(folder):
    """Make `folder` (None: none) this process's folder of grid caches; returns the one before."""
    before = _CACHE_FOLDER[0]
    _CACHE_FOLDER[0] = None if folder is None else Path(folder)
    return before


def cache_folder():
    """The folder of the grids' binary caches: PARSW_CACHE_DIR/grids where that is set, else
    use_cache_folder's (None: no cache)."""
    base = os.environ.get("PARSW_CACHE_DIR")
    return Path(base) / "grids" if base else _CACHE_FOLDER[0]


class GridCache:
    """The binary copy of an ESRI ASCII grid (module docstring): `npy` (ny, nx) float64, file
    rows from the north, NaN for NODATA; `found` scan's answer for the grid."""

    def __init__(self, npy, meta):
        self.npy = Path(npy)
        self.nx, self.ny = int(meta["nx"]), int(meta["ny"])
        self.offset = int(meta["offset"])
        self.found = dict(nodata=bool(meta["nodata"]), infinite=bool(meta["infinite"]),
                          min=np.inf if meta["min"] is None else float(meta["min"]))

    def window(self, ix0, ix1, r0, r1):
        """z[ix0:ix1, iy0:iy1] (read_raster_window's convention) of file rows r0 .. r1 - 1: one
        read of whole rows, else a read of each row's run of columns."""
        w = ix1 - ix0
        out = np.empty((r1 - r0, w))
        with open(self.npy, "rb") as f:
            if w == self.nx:
                f.seek(self.offset + 8 * r0 * self.nx)
                out[:] = np.fromfile(f, "<f8", (r1 - r0) * w).reshape(r1 - r0, w)
            else:
                for k in range(r1 - r0):
                    f.seek(self.offset + 8 * ((r0 + k) * self.nx + ix0))
                    out[k] = np.fromfile(f, "<f8", w)
        return out[::-1].T.copy()


def _stamp(path, st):
    return dict(version=CACHE_VERSION, source=str(path), size=st.st_size, mtime_ns=st.st_mtime_ns)


def _valid(meta_path, stamp):
    """The cache's record where it is complete and of the grid as it is now, else None."""
    try:
        meta = json.loads(Path(meta_path).read_text())
    except (OSError, ValueError):
        return None
    return meta if all(meta.get(k) == v for k, v in stamp.items()) else None


def grid_cache(path):
    """The GridCache of an ESRI ASCII grid of at least CACHE_MIN_BYTES, made first where it is
    missing or out of date (this process parses the grid, or waits for the one that is doing
    it); None for a smaller grid, a GeoTIFF, without a cache folder or where it cannot be
    written.
    Raises RasterError naming the file where it cannot be parsed."""
    path = Path(path).resolve()
    if path.suffix.lower() in (".tif", ".tiff"):
        return None
    try:
        st = path.stat()
    except OSError:
        return None
    folder = cache_folder()
    if st.st_size < CACHE_MIN_BYTES or folder is None:
        return None
    name = hashlib.sha256(str(path).encode()).hexdigest()[:32]
    npy, meta_path, lock = (folder / f"{name}.npy", folder / f"{name}.json",
                            folder / f"{name}.lock")
    stamp = _stamp(path, st)
    while True:
        meta = _valid(meta_path, stamp)
        if meta is not None and npy.is_file():
            return GridCache(npy, meta)
        try:
            folder.mkdir(parents=True, exist_ok=True, mode=0o700)
            fd = os.open(lock, os.O_WRONLY | os.O_CREAT | os.O_EXCL
                         | getattr(os, "O_NOFOLLOW", 0), 0o600)
        except FileExistsError:         # another process is parsing it: wait while it works
            try:
                if time.time() - os.stat(lock).st_mtime > CACHE_STALE_S:
                    os.unlink(lock)
            except OSError:
                pass
            time.sleep(0.05)
            continue
        except OSError:                 # no cache folder here: parse where read
            return None
        try:
            meta = _valid(meta_path, stamp)      # made while this process waited for the lock
            if meta is None or not npy.is_file():
                meta = _make_cache(path, npy, meta_path, stamp, lock)
            return None if meta is None else GridCache(npy, meta)
        finally:
            os.close(fd)
            try:
                os.unlink(lock)
            except OSError:
                pass


def _make_cache(path, npy, meta_path, stamp, lock):
    """Parse an ESRI ASCII grid once, a band of rows at a time, into the binary `npy` and its
    record `meta_path` (written last: the record's presence says the cache is whole), refreshing
    `lock` as it goes. Returns the record, or None where the cache cannot be written. Raises
    RasterError as scan does."""
    nx, ny, *_ = raster_header(path)
    head, skip = _ascii_header(path)
    nodata = head.get("nodata_value")
    found = dict(nodata=False, infinite=False, min=np.inf)
    step = max(1, BAND // max(nx, 1))
    try:
        with atomic_path(npy) as tmp, open_for_writing(tmp) as out:
            np.lib.format.write_array_header_1_0(
                out, dict(descr="<f8", fortran_order=False, shape=(ny, nx)))
            offset = out.tell()
            band, rows = np.empty((step, nx)), 0
            for row in _ascii_rows(path, skip, nx, ny):
                band[rows % step] = row
                rows += 1
                if rows % step == 0 or rows == ny:
                    b = band[:(rows - 1) % step + 1]
                    _take(found, b, nodata)
                    if nodata is not None:
                        b[b == nodata] = np.nan
                    out.write(np.ascontiguousarray(b, dtype="<f8").tobytes())
                    os.utime(lock)
            out.flush()
            os.fsync(out.fileno())
            meta = dict(stamp, nx=nx, ny=ny, offset=offset, nodata=found["nodata"],
                        infinite=found["infinite"],
                        min=None if not np.isfinite(found["min"]) else found["min"])
        with atomic_path(meta_path) as tmp:
            Path(tmp).write_text(json.dumps(meta))
    except OSError:
        return None
    return meta


def _take(found, rows, nodata):
    """Add rows of values to scan's answer `found` (NODATA cells, other non-finite ones, the
    smallest finite value)."""
    if nodata is not None:
        hole = rows == nodata
        found["nodata"] |= bool(hole.any())
        rows = rows[~hole]
    fin = np.isfinite(rows)
    found["infinite"] |= not bool(fin.all())
    if fin.any():
        found["min"] = min(found["min"], float(rows[fin].min()))


def _ascii_rows(path, skip, nx, ny):
    """The rows of an ESRI ASCII grid's values as arrays, from the north; RasterError where the
    rows do not match the header (ny rows of nx numbers)."""
    rows, bad_len = 0, None
    try:
        with open(path) as f:
            for _ in range(skip):
                f.readline()
            for line in f:
                if not line.strip():
                    continue
                row = np.array(line.split(), dtype=float)
                rows += 1
                if row.size != nx and bad_len is None:
                    bad_len = row.size
                if bad_len is None and rows <= ny:
                    yield row
    except OSError as e:
        raise RasterError(f"{path}: cannot be read ({e.strerror or type(e).__name__})") from None
    except ValueError:                  # (its message would quote the file: not shown)
        raise RasterError(f"{path}: not an ESRI ASCII grid (expected a header of ncols, nrows, "
                          "xllcorner, yllcorner, cellsize, then rows of numbers)") from None
    if rows != ny or bad_len is not None:           # the message scan gives
        raise RasterError(f"{path}: expected {ny} rows of {nx} values, found "
                          f"{(rows, bad_len if bad_len is not None else nx)}")


def _ascii_header(path):
    """({key: value} of an ESRI ASCII header, the number of header lines)."""
    head, n = {}, 0
    try:
        with open(path) as f:
            for _ in range(6):
                line = f.readline().split()
                if len(line) != 2 or line[0][0].isdigit() or line[0][0] == "-":
                    break
                head[line[0].lower()] = float(line[1])
                n += 1
    except (OSError, ValueError):
        raise RasterError(f"{path}: not an ESRI ASCII grid (expected a header of ncols, nrows, "
                          "xllcorner, yllcorner, cellsize, then rows of numbers)") from None
    if not head:
        raise RasterError(f"{path}: not an ESRI ASCII grid (expected a header of ncols, nrows, "
                          "xllcorner, yllcorner, cellsize, then rows of numbers)")
    need = ("ncols", "nrows", "cellsize")
    if any(k not in head for k in need):
        raise RasterError(f"{path}: ESRI ASCII header needs {', '.join(need)} and "
                          "xllcorner/yllcorner")
    return head, n


def _ascii_origin(path, head, cell):
    if "xllcenter" in head:
        return head["xllcenter"], head["yllcenter"]
    if "xllcorner" in head:
        return head["xllcorner"] + 0.5 * cell, head["yllcorner"] + 0.5 * cell
    raise RasterError(f"{path}: ESRI ASCII header needs xllcorner/yllcorner (or "
                      "xllcenter/yllcenter)")


def scan(path, what="DEM"):
    """One pass through a raster file a band of rows at a time (never the whole raster):
    dict(nodata: any NODATA cell, infinite: any other non-finite cell (inf, or NaN written as
    a number), min: the smallest finite data value (inf when none)). Raises RasterError naming
    the file where the rows do not match the header."""
    path = Path(path)
    nx, ny, *_ = raster_header(path, what)
    out = dict(nodata=False, infinite=False, min=np.inf)

    def take(row, nodata):
        if nodata is not None:
            hole = row == nodata
            out["nodata"] |= bool(hole.any())
            row = row[~hole]
        fin = np.isfinite(row)
        out["infinite"] |= not bool(fin.all())
        if fin.any():
            out["min"] = min(out["min"], float(row[fin].min()))

    if path.suffix.lower() in (".tif", ".tiff"):
        step = max(1, BAND // max(nx, 1))
        for iy0 in range(0, ny, step):       # read_raster_window gives NODATA as NaN
            z = read_raster_window(path, 0, nx, iy0, min(iy0 + step, ny))
            out["nodata"] |= bool(np.isnan(z).any())
            take(z[~np.isnan(z)], None)
        return out
    cache = grid_cache(path)                 # parsed once, its answer kept with it
    if cache is not None:
        return dict(cache.found)
    head, skip = _ascii_header(path)
    nodata = head.get("nodata_value")
    rows, bad_len = 0, None
    try:
        with open(path) as f:
            for _ in range(skip):
                f.readline()
            for line in f:
                if not line.strip():
                    continue
                row = np.array(line.split(), dtype=float)
                rows += 1
                if row.size != nx and bad_len is None:
                    bad_len = row.size
                take(row, nodata)
    except OSError as e:
        raise RasterError(f"{path}: cannot be read ({e.strerror or type(e).__name__})") from None
    except ValueError:                  # (its message would quote the file: not shown)
        raise RasterError(f"{path}: not an ESRI ASCII grid (expected a header of ncols, nrows, "
                          "xllcorner, yllcorner, cellsize, then rows of numbers)") from None
    if rows != ny or bad_len is not None:
        raise RasterError(f"{path}: expected {ny} rows of {nx} values, found "
                          f"{(rows, bad_len if bad_len is not None else nx)}")
    return out


def check_finite(path, what="DEM"):
    """Whether every cell of a raster file is finite (not NODATA), read a band of rows at a time
    (never the whole raster)."""
    found = scan(path, what)
    return not (found["nodata"] or found["infinite"])


def _read_geotiff(path):
    nx, ny, x0, y0, cell = raster_header(path)      # (rasterio and the transform checked there)
    return read_raster_window(path, 0, nx, 0, ny), x0, y0, cell


def _read_esri_ascii(path):
    head = {}
    try:
        with open(path) as f:
            for _ in range(6):
                pos = f.tell()
                line = f.readline().split()
                if len(line) != 2 or line[0][0].isdigit() or line[0][0] == "-":
                    f.seek(pos)
                    break
                head[line[0].lower()] = float(line[1])
            rows = np.loadtxt(f, ndmin=2)
    except OSError as e:
        raise RasterError(f"{path}: cannot be read ({e.strerror or type(e).__name__})") from None
    except ValueError:                  # (its message would quote the file: not shown)
        raise RasterError(f"{path}: not an ESRI ASCII grid (expected a header of ncols, nrows, "
                          "xllcorner, yllcorner, cellsize, then rows of numbers)") from None
    need = ("ncols", "nrows", "cellsize")
    if any(k not in head for k in need):
        raise RasterError(f"{path}: ESRI ASCII header needs {', '.join(need)} and "
                          "xllcorner/yllcorner")
    nc, nr, cell = int(head["ncols"]), int(head["nrows"]), head["cellsize"]
    if not (np.isfinite(cell) and cell > 0):
        raise RasterError(f"{path}: cellsize = {cell:g}; expected a positive cell size")
    if rows.shape != (nr, nc):
        raise RasterError(f"{path}: expected {nr} rows of {nc} values, found {rows.shape}")
    if "xllcenter" in head:
        x0, y0 = head["xllcenter"], head["yllcenter"]
    elif "xllcorner" in head:
        x0, y0 = head["xllcorner"] + 0.5 * cell, head["yllcorner"] + 0.5 * cell
    else:
        raise RasterError(f"{path}: ESRI ASCII header needs xllcorner/yllcorner (or "
                          "xllcenter/yllcenter)")
    z = rows[::-1].T.copy()
    if "nodata_value" in head:
        z[z == head["nodata_value"]] = np.nan
    return z, x0, y0, cell


BAND = 1 << 20          # values per band of rows written at once


def _array_rows(a):
    """rows(i0, i1) of an (nx, ny) array: rows i0 .. i1 - 1 from the top, as (i1 - i0, nx)."""
    ny = a.shape[1]

    def rows(i0, i1):
        return a[:, ny - i1:ny - i0].T[::-1]
    return rows


def write_esri_ascii(path, a, x0, y0, cell):
    """ESRI ASCII grid of an (nx, ny) array whose cell [0, 0] has its lower-left corner at
    (x0, y0): header, then rows from the top (largest y) down; NaN written as NODATA. Written
    whole or not at all."""
    write_esri_ascii_rows(path, a.shape[0], a.shape[1], _array_rows(a), x0, y0, cell)


def write_esri_ascii_rows(path, nx, ny, rows, x0, y0, cell):
    """write_esri_ascii of a raster given by bands of rows: rows(i0, i1) returns rows i0 .. i1 - 1
    counted from the top, as an (i1 - i0, nx) array (a large raster is never held whole)."""
    header = (f"ncols {int(nx)}\nnrows {int(ny)}\nxllcorner {plain(x0)}\nyllcorner {plain(y0)}\n"
              f"cellsize {plain(cell)}\nNODATA_value {NODATA:g}\n")
    step = max(1, BAND // max(nx, 1))
    with atomic_path(path) as tmp:
        with open(tmp, "w") as f:
            f.write(header)
            for i0 in range(0, ny, step):
                band = np.asarray(rows(i0, min(i0 + step, ny)), dtype=float)
                np.savetxt(f, np.where(np.isfinite(band), band, NODATA), fmt="%.6g")


def write_geotiff(path, a, x0, y0, cell, crs_wkt=None):
    """Single-band float32 GeoTIFF of an (nx, ny) array whose cell [0, 0] has its lower-left
    corner at (x0, y0): north-up (rows from the top down), NaN written as NODATA (-9999, also
    set as the band's nodata), the CRS from crs_wkt (a .prj's WKT, ESRI or OGC) when given.
    Needs rasterio. Written whole or not at all."""
    write_geotiff_rows(path, a.shape[0], a.shape[1], _array_rows(a), x0, y0, cell, crs_wkt)


def write_geotiff_rows(path, nx, ny, rows, x0, y0, cell, crs_wkt=None):
    """write_geotiff of a raster given by bands of rows (write_esri_ascii_rows), each band
    written as a window."""
    import rasterio   # optional (parsw[geo]): GeoTIFF only
    from rasterio.crs import CRS
    from rasterio.transform import Affine
    from rasterio.windows import Window
    crs = CRS.from_user_input(crs_wkt) if crs_wkt else None
    step = max(1, BAND // max(nx, 1))
    with atomic_path(path) as tmp:
        with rasterio.open(tmp, "w", driver="GTiff", width=nx, height=ny, count=1,
                           dtype="float32", nodata=NODATA, crs=crs,
                           transform=Affine(cell, 0.0, x0, 0.0, -cell, y0 + ny * cell)) as dst:
            for i0 in range(0, ny, step):
                i1 = min(i0 + step, ny)
                band = np.asarray(rows(i0, i1), dtype=float)
                dst.write(np.where(np.isfinite(band), band, NODATA).astype(np.float32), 1,
                          window=Window(0, i0, nx, i1 - i0))


def raster_crs(path):
    """The CRS of a raster file as WKT, or None where it carries none: a GeoTIFF's own CRS (its
    GeoKeys, read with rasterio, as ESRI WKT 1, the form a .prj holds), else the text of the .prj
    beside the file (path with the suffix .prj), as GIS tools read an ESRI ASCII grid's."""
    return _crs_source(path)[0]


def _crs_source(path):
    """(raster_crs(path), where it came from: "its GeoTIFF tags" or the .prj's name; None)."""
    path = Path(path)
    if path.suffix.lower() in (".tif", ".tiff"):
        try:
            import rasterio   # optional (parsw[geo]): GeoTIFF only
        except ImportError:
            raise RasterError(f"{path}: a GeoTIFF needs rasterio (pip install rasterio), "
                              "or convert it to an ESRI ASCII grid") from None
        try:
            with rasterio.open(path) as src:
                crs = src.crs
        except rasterio.errors.RasterioError as e:
            raise RasterError(f"{path}: not a readable GeoTIFF ({e})") from None
        if crs is not None:
            try:
                return crs.to_wkt(version="WKT1_ESRI"), "its GeoTIFF tags"
            except Exception:             # a CRS without an ESRI form: GDAL's own WKT
                return crs.to_wkt(), "its GeoTIFF tags"
    prj = path.with_suffix(".prj")
    if prj.is_file():
        try:
            text = prj.read_text().strip()
        except (OSError, UnicodeDecodeError) as e:
            raise RasterError(f"{prj}: the projection file beside {path.name} cannot be read "
                              f"({getattr(e, 'strerror', None) or type(e).__name__})") from None
        return (text, prj.name) if text else (None, None)
    return None, None


def _normalised(wkt):
    """WKT text compared without regard to white space or letter case."""
    return "".join(wkt.split()).upper()


def same_crs(a, b):
    """Whether two CRSs given as WKT (ESRI or OGC, or anything rasterio's CRS takes) are the
    same: rasterio's CRS equality where rasterio is installed (the same CRS in either WKT form
    compares equal), else the texts compared without white space and letter case."""
    try:
        from rasterio.crs import CRS   # optional (parsw[geo]): else the texts
    except ImportError:
        return _normalised(a) == _normalised(b)
    try:
        return CRS.from_user_input(a) == CRS.from_user_input(b)
    except Exception:                     # one that GDAL cannot parse: its text decides
        return _normalised(a) == _normalised(b)


def crs_name(wkt):
    """A short name of a CRS given as WKT, for messages: its EPSG code where rasterio finds one,
    else the first quoted name in the text."""
    try:
        from rasterio.crs import CRS   # optional (parsw[geo]): else the text
        epsg = CRS.from_user_input(wkt).to_epsg()
        if epsg:
            return f"EPSG:{epsg}"
    except Exception:
        pass
    head = wkt.split('"')
    return f'"{head[1]}"' if len(head) > 2 else wkt[:60]


def crs_conflict(rasters):
    """Of rasters [(what, path)] (the DEM, the Manning map, ...), a message naming the first two
    whose CRSs (raster_crs: a GeoTIFF's own, or the .prj beside the file) differ, or None where
    all those that carry a CRS carry the same one (a raster without one takes the case's
    coordinates as they are)."""
    known = []
    for what, path in rasters:
        wkt, src = _crs_source(path)
        if wkt is None:
            continue
        for w0, p0, k0, s0 in known:
            if not same_crs(k0, wkt):
                return (f"the {w0} {p0} is in {crs_name(k0)} ({s0}) and the {what} {path} in "
                        f"{crs_name(wkt)} ({src}); expected the case's rasters in one CRS "
                        "(reproject one onto the other's, e.g. gdalwarp -t_srs)")
        known.append((what, path, wkt, src))
    return None


def read_esri_ascii(path):
    """(array (nx, ny) with NaN for NODATA, x_llcorner, y_llcorner, cell): the counterpart of
    write_esri_ascii."""
    z, x0, y0, cell = read_raster(path)
    return z, x0 - 0.5 * cell, y0 - 0.5 * cell, cell
