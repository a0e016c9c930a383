"""Bed shapes and DEMs: values against the formulas, gradients and Hessians against finite
differences, the DEM reader against a sampled analytic bed, and bad input named clearly."""
import numpy as np
import pytest

from parsw import config
from parsw.bathymetry import Bed, BedError, check_shape, read_dem
from tests.conftest import CASES

SHAPES_2D = [
    {"type": "plane", "z0": 0.3, "slope": [0.1, -0.05]},
    {"type": "ramp", "x0": 3.4, "slope": 0.1},
    {"type": "cone", "center": [12.96, 13.8], "toe_radius": 3.6, "crest_radius": 1.1, "height": 0.625},
    {"type": "paraboloid", "center": [1.0, 2.0], "radius": 30.0, "depth": 10.0},
    {"type": "bump", "center": [0.5, 0.5], "radius": 0.25, "height": 0.1},
    {"type": "cap", "center": [0.5, 0.5], "radius": 0.25, "height": 0.1},
]


def _fd(bed, x, y, e=1e-6):
    v = bed.at
    gx = (v(x + e, y)[0] - v(x - e, y)[0]) / (2 * e)
    gy = (v(x, y + e)[0] - v(x, y - e)[0]) / (2 * e)
    hxx = (v(x + e, y)[1] - v(x - e, y)[1]) / (2 * e)
    hxy = (v(x, y + e)[1] - v(x, y - e)[1]) / (2 * e)
    hyy = (v(x, y + e)[2] - v(x, y - e)[2]) / (2 * e)
    return gx, gy, hxx, hxy, hyy


@pytest.mark.parametrize("shape", SHAPES_2D, ids=lambda s: s["type"])
def test_shape_gradient_and_hessian_by_finite_differences(shape):
    s = check_shape(0, shape, 2)
    bed = Bed(2, [s])
    rng = np.random.default_rng(3)
    c = s.get("center", np.array([5.0, 5.0]))
    scale = s.get("radius", s.get("toe_radius", 5.0))
    x = c[0] + rng.uniform(-1.2, 1.2, 200) * scale
    y = c[1] + rng.uniform(-1.2, 1.2, 200) * scale
    b, bx, by, bxx, bxy, byy = bed.at(x, y)
    gx, gy, hxx, hxy, hyy = _fd(bed, x, y)
    # skip points within 1e-4 of a kink (ramp foot, cone toe/crest, bump rim)
    r = np.hypot(x - c[0], y - c[1])
    kinks = {"ramp": [abs(x - 3.4)], "cone": [abs(r - 3.6), abs(r - 1.1)], "bump": [abs(r - 0.25)],
             "cap": [abs(r - 0.25)]}
    ok = np.ones(x.size, bool)
    for d in kinks.get(s["type"], []):
        ok &= d > 1e-4
    assert ok.sum() > 150
    for a, f in ((bx, gx), (by, gy), (bxx, hxx), (bxy, hxy), (byy, hyy)):
        assert np.allclose(a[ok], f[ok], rtol=1e-5, atol=1e-6)


def test_shape_values_and_sum():
    cone = check_shape(0, SHAPES_2D[2], 2)
    bump = check_shape(1, SHAPES_2D[4], 2)
    bed = Bed(2, [cone, bump])
    b = bed(np.array([12.96, 12.96 + 2.32, 12.96 + 5.0, 0.5]), np.array([13.8, 13.8, 13.8, 0.5]))
    # crest 0.625 m, still-water shoreline at r = 2.32 m for d = 0.32 m, zero beyond the toe
    assert b[:3] == pytest.approx([0.625, 0.32, 0.0], abs=1e-12)
    assert b[3] == pytest.approx(0.1)
    one = Bed(1, [check_shape(0, {"type": "bump", "center": 0.5, "radius": 0.25, "height": 0.1}, 1)])
    x = np.linspace(0, 1, 101)
    expect = np.where(np.abs(x - 0.5) < 0.25, 0.05 * (1 + np.sin(np.pi * (4 * x + 0.5))), 0.0)
    assert np.allclose(one(x, 0 * x), expect, atol=1e-14)       # physics.md 9f's bump


def write_asc(path, z, x0, y0, cell, corner=True, nodata=None):
    nx, ny = z.shape
    kx = "xllcorner" if corner else "xllcenter"
    off = 0.0 if corner else 0.5 * cell
    head = f"ncols {nx}\nnrows {ny}\n{kx} {x0 + off}\n{kx.replace('x', 'y', 1)} {y0 + off}\ncellsize {cell}\n"
    if nodata is not None:
        head += f"NODATA_value {nodata}\n"
    rows = z.T[::-1]
    path.write_text(head + "\n".join(" ".join(f"{v:.12g}" for v in r) for r in rows) + "\n")


def test_dem_matches_the_sampled_bed(tmp_path):
    cell = 0.05
    xc = (np.arange(200) + 0.5) * cell
    yc = (np.arange(120) + 0.5) * cell
    X, Y = np.meshgrid(xc, yc, indexing="ij")
    f = lambda x, y: 0.2 * np.sin(x) * np.cos(0.7 * y) + 0.05 * x
    for corner in (True, False):
        p = tmp_path / f"dem{corner}.asc"
        write_asc(p, f(X, Y), 0.0, 0.0, cell, corner)
        r = read_dem(p)
        bed = Bed(2, [], r)
        rng = np.random.default_rng(0)
        x = rng.uniform(1.0, 9.0, 300)
        y = rng.uniform(1.0, 5.0, 300)
        b, bx, by, *_ = bed.at(x, y)
        assert np.max(np.abs(b - f(x, y))) < 0.5 * cell**2
        ex = 0.2 * np.cos(x) * np.cos(0.7 * y) + 0.05
        ey = -0.14 * np.sin(x) * np.sin(0.7 * y)
        assert np.max(np.abs(bx - ex)) < 2 * cell**2 and np.max(np.abs(by - ey)) < 2 * cell**2
        # the gradient is continuous across cell edges (the force has no jumps)
        xe = 3 * cell + np.array([-1e-9, 1e-9]) + 0.5 * cell
        assert abs(np.diff(bed.at(xe, np.full(2, 2.0))[1])[0]) < 1e-6


def test_dem_errors_name_the_file(tmp_path):
    p = tmp_path / "bad.asc"
    p.write_text("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n")
    with pytest.raises(BedError, match="bad.asc.*2 rows of 3"):
        read_dem(p)
    write_asc(p, np.ones((3, 3)), 0, 0, 1.0, nodata=-9999)
    p.write_text(p.read_text().replace("1 1 1\n", "1 -9999 1\n", 1))
    assert read_dem(p).z[1, 2] == 1.0           # NODATA filled along its row (test_dem_nodata.py)
    with pytest.raises(BedError, match="no such DEM"):
        read_dem(tmp_path / "nope.asc")
    tif = tmp_path / "x.tif"
    tif.write_bytes(b"II*\x00")
    try:
        import rasterio  # noqa: F401
    except ImportError:
        with pytest.raises(BedError, match="rasterio"):
            read_dem(tif)


def test_geotiff_reads_as_the_same_raster_as_the_ascii_grid(tmp_path):
    rasterio = pytest.importorskip("rasterio")
    from rasterio.transform import from_origin
    cell, x0, y0 = 0.25, 100.0, 200.0
    rng = np.random.default_rng(2)
    z = rng.uniform(-1.0, 3.0, (12, 7))          # z[ix, iy], iy from south to north
    write_asc(tmp_path / "dem.asc", z, x0, y0, cell)
    tif = tmp_path / "dem.tif"
    with rasterio.open(tif, "w", driver="GTiff", width=12, height=7, count=1, dtype="float64",
                       transform=from_origin(x0, y0 + 7 * cell, cell, cell)) as dst:
        dst.write(z.T[::-1], 1)                   # GeoTIFF rows run from north to south
    a, b = read_dem(tmp_path / "dem.asc"), read_dem(tif)
    assert np.array_equal(b.z, z) and np.allclose(a.z, b.z, rtol=0, atol=1e-11)
    assert (a.x0, a.y0, a.cell) == pytest.approx((b.x0, b.y0, b.cell))
    with rasterio.open(tif, "w", driver="GTiff", width=12, height=7, count=1, dtype="float64",
                       nodata=-9999.0, transform=from_origin(x0, y0 + 7 * cell, cell, cell)) as dst:
        holed = z.T[::-1].copy()
        holed[3, 4] = -9999.0
        dst.write(holed, 1)
    filled = read_dem(tif).z                    # NODATA filled along its row (test_dem_nodata.py)
    assert filled[4, 3] == pytest.approx(0.5 * (z[3, 3] + z[5, 3]), rel=1e-12)
    bad = tmp_path / "bad.tif"
    bad.write_bytes(b"II*\x00garbage")
    with pytest.raises(BedError, match="bad.tif.*not a readable GeoTIFF"):
        read_dem(bad)


BASE = """[case]
dim = 1
scene = "lake"
[domain]
x = [0.0, 1.0]
[lake]
eta = 0.4
[particles]
spacing = 0.05
[run]
t_end = 1.0
[bed]
"""


@pytest.mark.parametrize("bed,words", [
    ('shapes = [{type = "hill", center = 0.5}]', ["[bed] shapes[0].type = 'hill'", "plane, ramp"]),
    ('shapes = [{type = "bump", center = 0.5, radius = 0.2}]', ["[bed] shapes[0].height", "missing"]),
    ('shapes = [{type = "bump", center = 0.5, radius = 0.2, height = 1, width = 3}]', ["shapes[0].width", "unknown key"]),
    ('shapes = [{type = "bump", center = [0.5, 0.1], radius = 0.2, height = 1}]', ["shapes[0].center", "a number"]),
    ('dem = "missing.asc"', ["[bed] dem = 'missing.asc'", "no such DEM file"]),
])
def test_bad_bed_in_a_case(tmp_path, bed, words):
    p = tmp_path / "case.toml"
    p.write_text(BASE + bed + "\n")
    with pytest.raises(config.CaseError) as e:
        config.load(p)
    for w in words:
        assert w in str(e.value), str(e.value)
    assert str(p) in str(e.value)
