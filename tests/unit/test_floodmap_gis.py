"""GIS-ready flood maps: over a DEM the rasters take the DEM's own grid (same cell and alignment,
over the domain) and carry its CRS (.prj beside every grid); read back with rasterio, their
transform lies on the DEM's and their CRS is the DEM's."""
import numpy as np
import pytest

from parsw.cli import run_case

rasterio = pytest.importorskip("rasterio")

# EPSG:32654 (WGS 84 / UTM zone 54N) in the ESRI WKT form GDAL writes beside .asc grids
PRJ = ('PROJCS["WGS_1984_UTM_Zone_54N",GEOGCS["GCS_WGS_1984",DATUM["D_WGS_1984",SPHEROID['
       '"WGS_1984",6378137.0,298.257223563]],PRIMEM["Greenwich",0.0],UNIT["Degree",'
       '0.0174532925199433]],PROJECTION["Transverse_Mercator"],PARAMETER["False_Easting",'
       '500000.0],PARAMETER["False_Northing",0.0],PARAMETER["Central_Meridian",141.0],'
       'PARAMETER["Scale_Factor",0.9996],PARAMETER["Latitude_Of_Origin",0.0],UNIT["Meter",1.0]]')


def bowl_case(tmp_path, output=""):
    """A lake in a 2 m DEM bowl from (1000, 2000) with its .prj; the domain starts 3 m into the
    DEM (off its cells). Returns the case file."""
    nx, ny, cell = 40, 30, 2.0
    xc = 1000.0 + (np.arange(nx) + 0.5) * cell
    yc = 2000.0 + (np.arange(ny) + 0.5) * cell
    X, Y = np.meshgrid(xc, yc, indexing="ij")
    z = 0.002 * ((X - 1040.0) ** 2 + (Y - 2030.0) ** 2)
    rows = "\n".join(" ".join(f"{v:.4f}" for v in z[:, j]) for j in range(ny - 1, -1, -1))
    (tmp_path / "bowl.asc").write_text(f"ncols {nx}\nnrows {ny}\nxllcorner 1000\nyllcorner 2000\n"
                                       f"cellsize {cell}\nNODATA_value -9999\n{rows}\n")
    (tmp_path / "bowl.prj").write_text(PRJ)
    (tmp_path / "lake.toml").write_text(
        '[case]\ndim = 2\nscene = "lake"\n[domain]\nx = [1003.0, 1077.0]\ny = [2003.0, 2057.0]\n'
        'y_sides = "wall"\n[lake]\neta = 0.6\n[bed]\ndem = "bowl.asc"\n[particles]\nspacing = 1.0\n'
        '[run]\nt_end = 0.2\n' + output)
    return tmp_path / "lake.toml"


def test_flood_rasters_take_the_dem_grid_and_crs(tmp_path):
    cell = 2.0
    out = tmp_path / "out"
    assert run_case(bowl_case(tmp_path), out, quiet=True) == 0
    with rasterio.open(tmp_path / "bowl.asc") as dem:
        dem_t, dem_crs = dem.transform, dem.crs
    check_rasters(out, "asc", dem_t, dem_crs, cell)
    # flood.xdmf in VTK's reader: its points the rasters' cell centres (x and y in their order)
    xdmf2 = pytest.importorskip("vtkmodules.vtkIOXdmf2")
    rd = xdmf2.vtkXdmfReader()
    rd.SetFileName(str(out / "flood.xdmf"))
    rd.Update()
    img = rd.GetOutputDataObject(0)
    with rasterio.open(out / "flood_max_depth.asc") as r:
        t, w, h = r.transform, r.width, r.height
    assert img.GetDimensions() == (w, h, 1)
    assert img.GetBounds() == pytest.approx((t.c + cell / 2, t.c + (w - 0.5) * cell,
                                             t.f - (h - 0.5) * cell, t.f - cell / 2, 0, 0))


def check_rasters(out, suffix, dem_t, dem_crs, cell):
    for name in ("max_depth", "max_speed", "arrival_time", "wet_duration"):
        if suffix == "asc":
            assert (out / f"flood_{name}.prj").read_text() == PRJ
        with rasterio.open(out / f"flood_{name}.{suffix}") as r:
            assert r.nodata == -9999.0
            t = r.transform
            assert r.crs == dem_crs
            assert t.a == dem_t.a and t.e == dem_t.e                       # the DEM's cell
            assert ((t.c - dem_t.c) / cell) == pytest.approx(round((t.c - dem_t.c) / cell))
            assert ((t.f - dem_t.f) / cell) == pytest.approx(round((t.f - dem_t.f) / cell))
            # over the domain: its edges inside the first and last cells
            assert t.c <= 1003.0 < t.c + cell and t.c + r.width * cell >= 1077.0
            top = t.f
            assert top >= 2057.0 > top - cell and top - r.height * cell <= 2003.0
            if name == "max_depth":
                a = r.read(1, masked=True)
                assert a.count() > 100 and float(a.max()) == pytest.approx(0.6, abs=0.05)


def test_flood_rasters_as_geotiff_carry_the_dem_crs(tmp_path):
    # raster_format = "tif": one GeoTIFF per layer, the DEM's grid and CRS inside, no .asc/.prj;
    # the values are those of flood.h5 (float32), NODATA where never wet
    import h5py
    out = tmp_path / "out"
    case = bowl_case(tmp_path, '[output]\nraster_format = "tif"\n')
    assert run_case(case, out, quiet=True) == 0
    with rasterio.open(tmp_path / "bowl.asc") as dem:
        dem_t, dem_crs = dem.transform, dem.crs
    assert dem_crs is not None and dem_crs.to_epsg() == 32654
    check_rasters(out, "tif", dem_t, dem_crs, 2.0)
    assert not list(out.glob("flood_*.asc")) and not list(out.glob("flood_*.prj"))
    with h5py.File(out / "flood.h5") as f, rasterio.open(out / "flood_max_depth.tif") as r:
        assert r.driver == "GTiff" and r.dtypes[0] == "float32"
        full = f["max_depth"][...]                  # rows from the south; GeoTIFF: north
        got = r.read(1)
        assert np.array_equal(got == -9999.0, np.isnan(full[::-1]))
        assert np.allclose(got[got != -9999.0], full[::-1][~np.isnan(full[::-1])], rtol=1e-6)
    from parsw.io.raster import read_raster
    z, *_ = read_raster(out / "flood_max_depth.tif")     # parsw's own reader takes it back
    assert np.array_equal(np.isnan(z), np.isnan(full.T))
    assert np.allclose(z[~np.isnan(z)], full.T[~np.isnan(z)], rtol=1e-6)


def test_geotiff_without_rasterio_is_refused_naming_the_key(tmp_path, monkeypatch):
    from parsw import config
    monkeypatch.setitem(__import__("sys").modules, "rasterio", None)     # import fails
    case = bowl_case(tmp_path, '[output]\nraster_format = "tif"\n')
    with pytest.raises(config.CaseError, match=r'\[output\] raster_format = "tif".*rasterio'):
        config.load(case)
    bad = bowl_case(tmp_path, '[output]\nraster_format = "png"\n')
    with pytest.raises(config.CaseError, match=r"\[output\] raster_format"):
        config.load(bad)


def test_a_raster_finer_than_the_particles_has_no_holes_over_still_water(tmp_path):
    """A still lake filling a walled basin, flood cells 0.7 of the particle spacing: every cell is
    wet from t = 0 (before, cells between diagonal neighbours were left out: stripes of
    late or missing arrival over water wet from the start)."""
    from parsw.cli import run_case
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
