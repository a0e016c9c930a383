"""DEMs with NODATA cells ([bed] nodata, parsw/bathymetry.py): "fill" fills them along the rows
(then the columns); "wall" (the default) makes them obstacles that no particle ever enters;
a DEM without data over the domain is refused."""
import numpy as np
import pytest

from parsw import config
from parsw.bathymetry import bed_of, dem_nodata
from parsw.config import CaseError
from tests.unit.test_footprints import write_dem

NAN = np.nan


def channel(tmp_path, z, cell=1.0, **bed):
    """A 2D dam break over the DEM z (20 m x 8 m at 1 m cells; walls all round)."""
    write_dem(tmp_path / "dem.asc", z, cell=cell)
    nx, ny = z.shape
    raw = {"case": {"dim": 2, "scene": "dam_break"},
           "domain": {"x": [0.0, nx * cell], "y": [0.0, ny * cell], "y_sides": "wall"},
           "dam_break": {"dam_x": 8.0, "depth_upstream": 0.5},
           "particles": {"spacing": 0.25}, "run": {"t_end": 3.0},
           "bed": {"dem": "dem.asc", **bed}}
    return config.from_dict(raw, str(tmp_path / "channel.toml"))


def test_fill_along_rows_then_columns(tmp_path):
    z = np.arange(5 * 4, dtype=float).reshape(5, 4) * 0.1 + 1.0     # z[ix, iy]
    z[1:3, 0] = NAN                       # inside row 0: linear between ix 0 and 3
    z[0, 1] = NAN                         # row 1's west end: its nearest data cell, ix 1
    z[:, 2] = NAN                         # row 2 empty: linear along the columns (rows 1, 3)
    z[3:, 3] = NAN                        # row 3's east end: its ix 2
    full = z.copy()
    full[1, 0] = z[0, 0] + (z[3, 0] - z[0, 0]) / 3
    full[2, 0] = z[0, 0] + 2 * (z[3, 0] - z[0, 0]) / 3
    full[0, 1] = z[1, 1]
    full[3:, 3] = z[2, 3]
    full[:, 2] = 0.5 * (full[:, 1] + full[:, 3])
    write_dem(tmp_path / "d.asc", z)
    nd = dem_nodata(tmp_path / "d.asc")
    assert nd.count == 2 + 1 + 5 + 2
    got = np.where(np.isnan(z), -1.0, z)
    nd.fill(got, 0, 0)
    assert np.allclose(got, full, rtol=0, atol=1e-12)
    # and the bed of a case reads it so (bilinear at the cell centres: the cell values)
    raw = {"case": {"dim": 2, "scene": "lake"}, "domain": {"x": [0.0, 5.0], "y": [0.0, 4.0]},
           "lake": {"eta": 5.0}, "particles": {"spacing": 0.5}, "run": {"t_end": 1.0},
           "bed": {"dem": "d.asc", "nodata": "fill"}}
    case = config.from_dict(raw, str(tmp_path / "lake.toml"))
    assert case.derived == frozenset()
    X, Y = np.meshgrid(np.arange(5) + 0.5, np.arange(4) + 0.5, indexing="ij")
    assert np.allclose(bed_of(case)(X.ravel(), Y.ravel()).reshape(5, 4), full, atol=1e-12)


def nodata_dem():
    """20 x 8 cells of a gentle slope, NODATA: the east end x >= 16 m (a wall across the flume)
    and a staircase in the north-west corner."""
    X, Y = np.meshgrid(np.arange(20) + 0.5, np.arange(8) + 0.5, indexing="ij")
    z = -0.01 * X
    z[16:, :] = NAN
    for iy in range(5, 8):
        z[: iy - 3, iy] = NAN
    return z


def in_nodata(z, x, y):
    ix = np.clip(np.floor(x).astype(int), 0, z.shape[0] - 1)
    iy = np.clip(np.floor(y).astype(int), 0, z.shape[1] - 1)
    return np.isnan(z[ix, iy])


def test_wall_cells_are_obstacles_united_from_their_runs(tmp_path):
    z = nodata_dem()
    case = channel(tmp_path, z)
    walls = {k: np.array(v) for k, v in case.obstacles.items() if k.startswith("nodata:")}
    assert case.derived == frozenset(walls) and len(walls) == 2
    from parsw.footprints import area
    assert sorted(area(v) for v in walls.values()) == pytest.approx([2 + 3 + 4, 4 * 8])
    assert "obstacles" not in config.to_toml(case) or "nodata:" not in config.to_toml(case)


@pytest.mark.slow
def test_no_particle_ever_in_a_nodata_cell(tmp_path):
    from parsw.simulation import Simulation
    z = nodata_dem()
    case = channel(tmp_path, z)
    sim = Simulation(case)
    p = sim.state
    assert p.n > 0 and not in_nodata(z, p.x, p.y).any()
    seen = []
    sim.run(hooks=[lambda s, dt: seen.append(int(in_nodata(z, s.state.x, s.state.y).sum()))])
    assert len(seen) > 50 and max(seen) == 0
    assert sim.state.x.max() > 15.0                 # the water reached the wall
    assert np.all(np.isfinite(sim.state.depth))


def test_a_dem_without_data_over_the_domain_is_refused(tmp_path):
    z = np.full((20, 8), NAN)
    with pytest.raises(CaseError, match=r"channel.toml: \[bed\] dem = 'dem.asc': .*dem.asc: every "
                                        "cell of the DEM is NODATA"):
        channel(tmp_path, z)
    z = np.full((30, 8), NAN)
    z[25:, :] = 1.0                      # data only outside the domain (x 0 .. 20 m)
    write_dem(tmp_path / "dem.asc", z)
    raw = {"case": {"dim": 2, "scene": "dam_break"},
           "domain": {"x": [0.0, 20.0], "y": [0.0, 8.0], "y_sides": "wall"},
           "dam_break": {"dam_x": 8.0, "depth_upstream": 0.5},
           "particles": {"spacing": 0.25}, "run": {"t_end": 3.0}, "bed": {"dem": "dem.asc"}}
    with pytest.raises(CaseError, match=r"\[bed\] dem = 'dem.asc': the DEM's NODATA cells cover "
                                        "the whole domain"):
        config.from_dict(raw, str(tmp_path / "channel.toml"))


def test_a_1d_case_fills_but_cannot_wall(tmp_path):
    z = np.array([[1.0], [NAN], [2.0], [3.0]])
    write_dem(tmp_path / "d.asc", z, cell=5.0)
    raw = {"case": {"dim": 1, "scene": "lake"}, "domain": {"x": [0.0, 20.0]},
           "lake": {"eta": 5.0}, "particles": {"spacing": 1.0}, "run": {"t_end": 1.0},
           "bed": {"dem": "d.asc"}}
    with pytest.raises(CaseError, match=r"\[bed\] dem = 'd.asc': the DEM has 1 NODATA cells.*"
                                        "nodata = \"fill\""):
        config.from_dict(raw, str(tmp_path / "l.toml"))
    raw["bed"]["nodata"] = "fill"
    case = config.from_dict(raw, str(tmp_path / "l.toml"))
    assert bed_of(case)(np.array([7.5]), np.zeros(1))[0] == pytest.approx(1.5, abs=1e-12)


def test_dry_run_says_how_many_cells_are_nodata(tmp_path):
    import subprocess
    import sys
    write_dem(tmp_path / "dem.asc", nodata_dem())
    (tmp_path / "c.toml").write_text(
        '[case]\ndim = 2\nscene = "dam_break"\n[domain]\nx = [0.0, 20.0]\ny = [0.0, 8.0]\n'
        '[dam_break]\ndam_x = 8.0\ndepth_upstream = 0.5\n[particles]\nspacing = 0.5\n'
        '[run]\nt_end = 1.0\n[bed]\ndem = "dem.asc"\n')
    r = subprocess.run([sys.executable, "-m", "parsw", "run", "c.toml", "--dry-run"],
                       cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "41 NODATA cells: walls (2 obstacles)" in r.stdout, r.stdout


def test_a_nodata_frame_walls_the_data_in(tmp_path):
    """NODATA all round the data (a clipped survey): one wall around it, bridged to its hole, and
    the data inside carries the water."""
    from parsw.scenes import initial_particles
    z = np.zeros((20, 8))
    z[:2, :] = z[-2:, :] = z[:, :1] = z[:, -1:] = NAN
    case = channel(tmp_path, z)
    walls = [np.array(v) for k, v in case.obstacles.items() if k.startswith("nodata:")]
    from parsw.footprints import area
    assert len(walls) == 1 and area(walls[0]) == pytest.approx(160 - 16 * 6, rel=1e-12)
    p = initial_particles(case)
    assert p.n > 0 and not in_nodata(z, p.x, p.y).any()
    assert p.x.min() > 2.0 and p.x.max() < 8.0 and p.y.min() > 1.0 and p.y.max() < 7.0


def test_a_dem_with_data_only_outside_the_domain_is_refused_also_to_fill(tmp_path):
    z = np.full((30, 8), NAN)
    z[25:, :] = 1.0
    write_dem(tmp_path / "dem.asc", z)
    raw = {"case": {"dim": 2, "scene": "lake"}, "domain": {"x": [0.0, 20.0], "y": [0.0, 8.0]},
           "lake": {"eta": 2.0}, "particles": {"spacing": 0.5}, "run": {"t_end": 1.0},
           "bed": {"dem": "dem.asc", "nodata": "fill"}}
    with pytest.raises(CaseError, match=r"lake.toml: \[bed\] dem = 'dem.asc': the DEM's NODATA "
                                        "cells cover the whole domain"):
        config.from_dict(raw, str(tmp_path / "lake.toml"))
    z[19, 3] = 0.5                       # one data cell inside: filled around it
    write_dem(tmp_path / "dem.asc", z)
    assert config.from_dict(raw, str(tmp_path / "lake.toml")).bed.nodata == "fill"
