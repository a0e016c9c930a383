"""GIS-ready flood maps: over a DEM the rasters take the DEM's own grid (same cell and alignment,
over the domain) and carry its CRS (.prj beside every grid, or inside every GeoTIFF; the DEM's
CRS from its .prj or from its own GeoTIFF tags); read back with rasterio (GDAL), their transform
lies on the DEM's and their CRS is the DEM's. Every layer, the hazard classes too, is read back.
A case whose rasters are in different CRSs is refused at set-up. flood.xdmf opens in meshio and
in VTK's XDMF reader (ParaView's) with every layer, one value per raster cell.

Runs under numpy 1 and numpy 2 (numbers written from numpy scalars must read back as numbers);
skipped only where rasterio is missing."""
import h5py
import numpy as np
import pytest

from parsw.cli import run_case
from parsw.flood_grid import LAYERS

rasterio = pytest.importorskip("rasterio")

# EPSG:32654 (WGS 84 / UTM zone 54N) in the ESRI WKT form GDAL writes beside .asc grids
PRJ = ('PROJCS["WGS_1984_UTM_Zone_54N",GEOGCS["GCS_WGS_1984",DATUM["D_WGS_1984",SPHEROID['
       '"WGS_1984",6378137.0,298.257223563]],PRIMEM["Greenwich",0.0],UNIT["Degree",'
       '0.0174532925199433]],PROJECTION["Transverse_Mercator"],PARAMETER["False_Easting",'
       '500000.0],PARAMETER["False_Northing",0.0],PARAMETER["Central_Meridian",141.0],'
       'PARAMETER["Scale_Factor",0.9996],PARAMETER["Latitude_Of_Origin",0.0],UNIT["Meter",1.0]]')
CELL = 2.0
# the flood raster over the domain x [1003, 1077], y [2003, 2057] on the DEM's 2 m cells from
# (1000, 2000): its lower-left corner and size
X0, Y0, NX, NY = 1002.0, 2002.0, 38, 28


def bowl_case(tmp_path, output="", dem="bowl.asc", prj=True, extra=""):
    """A lake in a 2 m DEM bowl from (1000, 2000) (bowl.asc, with its .prj unless prj=False;
    dem="bowl.tif": the same DEM as a GeoTIFF carrying EPSG:32654 itself, no .prj); the domain
    starts 3 m into the DEM (off its cells). Returns the case file."""
    nx, ny = 40, 30
    xc = 1000.0 + (np.arange(nx) + 0.5) * CELL
    yc = 2000.0 + (np.arange(ny) + 0.5) * CELL
    X, Y = np.meshgrid(xc, yc, indexing="ij")
    z = 0.002 * ((X - 1040.0) ** 2 + (Y - 2030.0) ** 2)
    if dem.endswith(".tif"):
        write_tif(tmp_path / dem, z, 1000.0, 2000.0, CELL, "EPSG:32654")
    else:
        rows = "\n".join(" ".join(f"{v:.4f}" for v in z[:, j]) for j in range(ny - 1, -1, -1))
        (tmp_path / dem).write_text(f"ncols {nx}\nnrows {ny}\nxllcorner 1000\nyllcorner 2000\n"
                                    f"cellsize {CELL}\nNODATA_value -9999\n{rows}\n")
        if prj:
            (tmp_path / dem).with_suffix(".prj").write_text(PRJ)
    (tmp_path / "lake.toml").write_text(
        '[case]\ndim = 2\nscene = "lake"\n[domain]\nx = [1003.0, 1077.0]\ny = [2003.0, 2057.0]\n'
        f'y_sides = "wall"\n[lake]\neta = 0.6\n[bed]\ndem = "{dem}"\n[particles]\nspacing = 1.0\n'
        '[run]\nt_end = 0.2\n' + output + extra)
    return tmp_path / "lake.toml"


def write_tif(path, z, xll, yll, cell, crs):
    """A float64 GeoTIFF of z[ix, iy] (iy from the south), lower-left corner (xll, yll)."""
    from rasterio.transform import Affine
    nx, ny = z.shape
    transform = Affine(cell, 0.0, xll, 0.0, -cell, yll + ny * cell)
    with rasterio.open(path, "w", driver="GTiff", width=nx, height=ny, count=1, dtype="float64",
                       crs=crs, transform=transform) as dst:
        dst.write(z.T[::-1], 1)


@pytest.fixture(scope="module")
def asc_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("asc")
    assert run_case(bowl_case(d), d / "out", quiet=True) == 0
    return d, d / "out"


def dem_grid(path):
    with rasterio.open(path) as dem:
        return dem.transform, dem.crs


def test_every_flood_raster_reads_back_on_the_dem_grid_with_its_crs(asc_run):
    d, out = asc_run
    dem_t, dem_crs = dem_grid(d / "bowl.asc")
    assert dem_crs.to_epsg() == 32654
    check_rasters(out, "asc", dem_t, dem_crs)
    # the headers are plain numbers (a numpy scalar's repr is "np.float64(...)" under numpy 2,
    # which GDAL reads as 0: the map then lies at the origin)
    head = (out / "flood_max_depth.asc").read_text().splitlines()[:6]
    assert head[:5] == [f"ncols {NX}", f"nrows {NY}", "xllcorner 1002.0", "yllcorner 2002.0",
                        "cellsize 2.0"]


def check_rasters(out, suffix, dem_t, dem_crs, prj_text=PRJ):
    """Every layer's raster: NODATA -9999, the DEM's CRS and cell, on the DEM's grid over the
    domain (the corner (X0, Y0), NX x NY cells), its values those of flood.h5."""
    names = sorted(LAYERS)
    assert sorted(p.stem[len("flood_"):] for p in out.glob(f"flood_*.{suffix}")) == names
    with h5py.File(out / "flood.h5") as f:
        assert sorted(f) == names
        for name in names:
            if suffix == "asc":
                prj = (out / f"flood_{name}.prj").read_text()
                assert prj == prj_text if prj_text else rasterio.crs.CRS.from_wkt(prj) == dem_crs
            with rasterio.open(out / f"flood_{name}.{suffix}") as r:
                assert r.nodata == -9999.0
                t = r.transform
                assert r.crs is not None and r.crs == dem_crs, name
                assert t.a == dem_t.a == CELL and t.e == dem_t.e == -CELL        # the DEM's cell
                assert (t.c, t.f) == (X0, Y0 + NY * CELL), name                   # its grid
                assert (r.width, r.height) == (NX, NY)
                assert ((t.c - dem_t.c) / CELL) == round((t.c - dem_t.c) / CELL)
                # over the domain: its edges inside the first and last cells
                assert t.c <= 1003.0 < t.c + CELL and t.c + r.width * CELL >= 1077.0
                assert t.f >= 2057.0 > t.f - CELL and t.f - r.height * CELL <= 2003.0
                got = r.read(1).astype(float)
            want = f[name][...][::-1]                 # flood.h5 rows from the south
            assert np.array_equal(got == -9999.0, np.isnan(want)), name
            # (ASCII: 6 significant digits; GeoTIFF: float32)
            assert np.allclose(got[got != -9999.0], want[~np.isnan(want)], rtol=1e-5), name
        depth = f["max_depth"][...]
        assert np.count_nonzero(~np.isnan(depth)) > 100
        assert np.nanmax(depth) == pytest.approx(0.6, abs=0.05)


def test_hazard_layers_of_a_still_lake(asc_run):
    # still water up to 0.6 m deep: AIDR H3 where deeper than 0.5 m, H2 to 0.5 m, H1 to 0.3 m;
    # FD2320 HR = d (v + 0.5) + 0.5 beyond 0.25 m (moderate, 2, where HR >= 0.75), d / 2 above
    from parsw.flood_grid import aidr_class, fd2320_class, fd2320_rating
    _, out = asc_run
    with h5py.File(out / "flood.h5") as f:
        d, v = f["max_depth"][...], f["max_speed"][...]
        aidr, hr, hc = f["hazard_aidr"][...], f["hazard_rating"][...], f["hazard_rating_class"][...]
        assert f["hazard_aidr"].attrs["unit"] == "-"
    wet = ~np.isnan(d)
    assert np.array_equal(np.isnan(aidr), ~wet) and np.array_equal(np.isnan(hr), ~wet)
    assert np.nanmax(v) < 1e-6                               # still: the depth is its maximum
    assert set(np.unique(aidr[wet])) == {1.0, 2.0, 3.0}
    assert np.array_equal(aidr[wet], aidr_class(d[wet], v[wet]))
    assert np.allclose(hr[wet], fd2320_rating(d[wet], v[wet]), rtol=1e-12, atol=1e-12)
    assert np.array_equal(hc[wet], fd2320_class(hr[wet])) and set(np.unique(hc[wet])) == {1.0, 2.0}


def test_flood_rasters_as_geotiff_carry_the_dem_crs(tmp_path):
    # raster_format = "tif": one GeoTIFF per layer, the DEM's grid and CRS inside, no .asc/.prj;
    # the values are those of flood.h5 (float32), NODATA where never wet
    out = tmp_path / "out"
    case = bowl_case(tmp_path, '[output]\nraster_format = "tif"\n')
    assert run_case(case, out, quiet=True) == 0
    dem_t, dem_crs = dem_grid(tmp_path / "bowl.asc")
    check_rasters(out, "tif", dem_t, dem_crs)
    assert not list(out.glob("flood_*.asc")) and not list(out.glob("flood_*.prj"))
    with h5py.File(out / "flood.h5") as f, rasterio.open(out / "flood_max_depth.tif") as r:
        assert r.driver == "GTiff" and r.dtypes[0] == "float32"
        full = f["max_depth"][...]
    from parsw.io.raster import read_raster
    z, *_ = read_raster(out / "flood_max_depth.tif")     # parsw's own reader takes it back
    assert np.array_equal(np.isnan(z), np.isnan(full.T))
    assert np.allclose(z[~np.isnan(z)], full.T[~np.isnan(z)], rtol=1e-6)


def test_a_geotiff_dem_gives_its_own_crs_to_every_raster(tmp_path):
    # a GeoTIFF DEM with its CRS in its tags and no .prj: the .asc grids get a .prj with that
    # CRS, and with raster_format = "tif" the GeoTIFFs carry it
    case = bowl_case(tmp_path, dem="bowl.tif")
    assert not (tmp_path / "bowl.prj").exists()
    dem_t, dem_crs = dem_grid(tmp_path / "bowl.tif")
    assert dem_crs.to_epsg() == 32654
    assert run_case(case, tmp_path / "asc", quiet=True) == 0
    check_rasters(tmp_path / "asc", "asc", dem_t, dem_crs, prj_text=None)
    case = bowl_case(tmp_path, '[output]\nraster_format = "tif"\n', dem="bowl.tif")
    assert run_case(case, tmp_path / "tif", quiet=True) == 0
    check_rasters(tmp_path / "tif", "tif", dem_t, dem_crs)


def test_flood_cells_of_their_own_over_a_dem_keep_its_crs(tmp_path):
    # [output] flood_cell over a DEM: cells of 3 m from the domain's corner, the DEM's CRS still
    case = bowl_case(tmp_path, "[output]\nflood_cell = 3.0\n")
    assert run_case(case, tmp_path / "out", quiet=True) == 0
    _, dem_crs = dem_grid(tmp_path / "bowl.asc")
    for name in LAYERS:
        assert (tmp_path / "out" / f"flood_{name}.prj").read_text() == PRJ
        with rasterio.open(tmp_path / "out" / f"flood_{name}.asc") as r:
            assert r.crs == dem_crs and r.transform.a == 3.0 and r.transform.c == 1003.0


def manning_map(tmp_path, name, crs=None, prj=None):
    """A uniform Manning map n = 0.03 over the DEM's extent: GeoTIFF (crs in its tags) or ESRI
    ASCII (prj: the text of a .prj beside it)."""
    n = np.full((40, 30), 0.03)
    if name.endswith(".tif"):
        write_tif(tmp_path / name, n, 1000.0, 2000.0, CELL, crs)
    else:
        rows = "\n".join(" ".join("0.03" for _ in range(40)) for _ in range(30))
        (tmp_path / name).write_text("ncols 40\nnrows 30\nxllcorner 1000\nyllcorner 2000\n"
                                     f"cellsize {CELL}\n{rows}\n")
        if prj is not None:
            (tmp_path / name).with_suffix(".prj").write_text(prj)
    return f'[friction]\nmanning_map = "{name}"\n'


def test_rasters_in_different_crss_are_refused_naming_both(tmp_path, capsys):
    from parsw import config
    # the DEM in EPSG:32654 (its .prj), the Manning map in EPSG:32655 (its GeoTIFF tags)
    case = bowl_case(tmp_path, extra=manning_map(tmp_path, "n.tif", crs="EPSG:32655"))
    with pytest.raises(config.CaseError) as e:
        config.load(case)
    msg = str(e.value)
    for part in ("[bed] dem", "[friction] manning_map", "bowl.asc", "n.tif", "EPSG:32654",
                 "EPSG:32655", "bowl.prj", "GeoTIFF tags", "expected"):
        assert part in msg, (part, msg)
    assert run_case(case, tmp_path / "out", quiet=True) == 2       # refused before any work
    assert not (tmp_path / "out" / "final.h5").exists()
    assert "EPSG:32655" in capsys.readouterr().err
    # a .prj of another CRS beside an ESRI ASCII map: refused too
    other = PRJ.replace("Zone_54N", "Zone_55N").replace("141.0", "147.0")
    case = bowl_case(tmp_path, extra=manning_map(tmp_path, "n.asc", prj=other))
    with pytest.raises(config.CaseError, match=r"n\.asc.*n\.prj"):
        config.load(case)


def test_rasters_in_one_crs_are_accepted_in_any_of_its_forms(tmp_path):
    from parsw import config
    # the same CRS as ESRI WKT (.prj) and as a GeoTIFF's EPSG code; a map without any CRS
    for extra in (manning_map(tmp_path, "n.tif", crs="EPSG:32654"),
                  manning_map(tmp_path, "m.asc", prj=" " + PRJ.lower() + "\n"),
                  manning_map(tmp_path, "k.asc")):
        assert config.load(bowl_case(tmp_path, extra=extra)).friction.manning_map


def test_crss_compare_by_their_text_without_rasterio(monkeypatch):
    import sys

    from parsw.io.raster import same_crs
    monkeypatch.setitem(sys.modules, "rasterio", None)            # import fails
    monkeypatch.setitem(sys.modules, "rasterio.crs", None)
    assert same_crs(PRJ, "\n" + PRJ.lower().replace(",", ", ") + " ")
    assert not same_crs(PRJ, PRJ.replace("141.0", "147.0"))


def test_geotiff_without_rasterio_is_refused_naming_the_key(tmp_path, monkeypatch):
    from parsw import config
    monkeypatch.setitem(__import__("sys").modules, "rasterio", None)     # import fails
    case = bowl_case(tmp_path, '[output]\nraster_format = "tif"\n')
    with pytest.raises(config.CaseError, match=r'\[output\] raster_format = "tif".*rasterio'):
        config.load(case)
    bad = bowl_case(tmp_path, '[output]\nraster_format = "png"\n')
    with pytest.raises(config.CaseError, match=r"\[output\] raster_format"):
        config.load(bad)


def test_flood_xdmf_opens_in_meshio_with_every_layer(asc_run):
    # an unstructured mesh of the raster's cells (meshio reads no structured topology): NX x NY
    # quadrilaterals over the raster's extent, each layer one value per cell, cell j NX + i the
    # raster's cell (i, j) (j from the south), as in flood.h5
    meshio = pytest.importorskip("meshio")
    _, out = asc_run
    m = meshio.read(out / "flood.xdmf")
    assert m.cells[0].type == "quad" and len(m.cells[0].data) == NX * NY
    pts = m.points[:, :2]
    assert pts.min(axis=0) == pytest.approx([X0, Y0]) and \
        pts.max(axis=0) == pytest.approx([X0 + NX * CELL, Y0 + NY * CELL])
    centres = pts[m.cells[0].data].mean(axis=1)
    j, i = np.divmod(np.arange(NX * NY), NX)
    assert np.allclose(centres, np.column_stack([X0 + (i + 0.5) * CELL, Y0 + (j + 0.5) * CELL]))
    with h5py.File(out / "flood.h5") as f:
        assert set(m.cell_data) == set(f) == set(LAYERS)
        for name in f:
            assert np.array_equal(m.cell_data[name][0], f[name][...].ravel(), equal_nan=True)


def test_flood_xdmf_opens_in_vtk_with_every_layer(asc_run):
    xdmf2 = pytest.importorskip("vtkmodules.vtkIOXdmf2")
    from vtkmodules.util.numpy_support import vtk_to_numpy
    _, out = asc_run
    rd = xdmf2.vtkXdmfReader()
    rd.SetFileName(str(out / "flood.xdmf"))
    rd.Update()
    g = rd.GetOutputDataObject(0)
    assert g.GetNumberOfCells() == NX * NY
    assert g.GetBounds() == pytest.approx((X0, X0 + NX * CELL, Y0, Y0 + NY * CELL, 0, 0))
    cd = g.GetCellData()
    with h5py.File(out / "flood.h5") as f:
        assert {cd.GetArrayName(k) for k in range(cd.GetNumberOfArrays())} == set(f)
        for name in f:
            assert np.array_equal(vtk_to_numpy(cd.GetArray(name)), f[name][...].ravel(),
                                  equal_nan=True), name


def test_a_raster_finer_than_the_particles_has_no_holes_over_still_water(tmp_path):
    """A still lake filling a walled basin, flood cells 0.7 of the particle spacing: every cell is
    wet from t = 0 (the footprint covers the particle's lattice cell, so cells between diagonal
    neighbours are marked)."""
    from parsw.io.raster import read_esri_ascii
    case = tmp_path / "lake.toml"
    case.write_text('[case]\ndim = 2\nscene = "lake"\n[domain]\nx = [0.0, 4.0]\ny = [0.0, 3.0]\n'
                    'y_sides = "wall"\n[lake]\neta = 0.5\n[bed]\nshapes = [{type = "plane", '
                    'z0 = 0.0, slope = [0.0, 0.0]}]\n[particles]\nspacing = 0.2\n[run]\n'
                    't_end = 0.2\n[output]\nflood_cell = 0.14\n')
    assert run_case(str(case), tmp_path / "out", quiet=True) == 0
    arr, x0, y0, cell = read_esri_ascii(tmp_path / "out" / "flood_arrival_time.asc")
    xc = x0 + (np.arange(arr.shape[0]) + 0.5) * cell
    yc = y0 + (np.arange(arr.shape[1]) + 0.5) * cell
    inside = arr[np.ix_(xc < 4.0, yc < 3.0)]           # cells whose centre is in the basin
    assert np.all(inside == 0.0)
