"""Every XDMF index a run writes (final.xdmf, snapshots.xdmf and snap_NNNNNN.xdmf, flood.xdmf)
opens in meshio and in VTK's XDMF reader (ParaView's) with the fields a user plots: depth, eta,
bed, speed and the velocity vector of the particles, every layer of the flood map."""
import h5py
import numpy as np
import pytest

from parsw.cli import run_case
from parsw.flood_grid import LAYERS
from parsw.io.state import read_state

PLOTTED = {"depth", "eta", "bed", "speed", "velocity"}


@pytest.fixture(scope="module")
def sloped_run(tmp_path_factory):
    """A lake on a sloping plane bed (the bed is not 0 under the particles), snapshots at 0 and
    0.1 s."""
    d = tmp_path_factory.mktemp("xdmf")
    case = d / "lake.toml"
    case.write_text('[case]\ndim = 2\nscene = "lake"\n[domain]\nx = [0.0, 4.0]\ny = [0.0, 3.0]\n'
                    'y_sides = "wall"\n[lake]\neta = 0.5\n[bed]\nshapes = [{type = "plane", '
                    'z0 = 0.1, slope = [0.02, 0.01]}]\n[particles]\nspacing = 0.25\n[run]\n'
                    't_end = 0.1\n[output]\nsnapshot_every = 0.1\n')
    assert run_case(str(case), d / "out", quiet=True) == 0
    return d / "out"


def final_fields(out):
    f, _ = read_state(out / "final.h5")
    order = np.argsort(f["gid"])
    return f, order


def test_final_and_snapshots_open_in_meshio_with_the_plotted_fields(sloped_run):
    meshio = pytest.importorskip("meshio")
    final, _ = final_fields(sloped_run)
    snaps = sorted((sloped_run / "snapshots").glob("snap_*.xdmf"))
    assert len(snaps) == 2
    for path in (sloped_run / "final.xdmf", snaps[-1]):
        m = meshio.read(path)
        assert PLOTTED <= set(m.point_data), path.name
        o = np.argsort(m.point_data["gid"])
        pd = {k: v[o] for k, v in m.point_data.items()}
        assert np.array_equal(pd["gid"], final["gid"])
        assert np.array_equal(pd["depth"], final["depth"])
        # the bed as the run saw it (the plane, well-balanced): read_state's, from the geometry
        assert np.allclose(pd["bed"], final["bed"], rtol=0, atol=1e-12)
        assert np.all(pd["bed"] > 0.1)
        assert np.array_equal(pd["eta"], pd["depth"] + pd["bed"])
        assert np.array_equal(pd["speed"], np.hypot(final["vx"], final["vy"]))
        assert np.array_equal(pd["velocity"][:, :2], np.column_stack([final["vx"], final["vy"]]))
        assert np.array_equal(m.points[o, 2], pd["eta"])
    with meshio.xdmf.TimeSeriesReader(sloped_run / "snapshots.xdmf") as r:
        r.read_points_cells()
        t, pd, _ = r.read_data(r.num_steps - 1)
        assert t == pytest.approx(0.1) and PLOTTED <= set(pd)


def test_final_and_snapshots_open_in_vtk_with_the_plotted_fields(sloped_run):
    xdmf2 = pytest.importorskip("vtkmodules.vtkIOXdmf2")
    from vtkmodules.util.numpy_support import vtk_to_numpy
    final, order = final_fields(sloped_run)
    for name in ("final.xdmf", "snapshots.xdmf"):
        r = xdmf2.vtkXdmfReader()
        r.SetFileName(str(sloped_run / name))
        r.Update()
        o = r.GetOutputDataObject(0)
        pd = o.GetPointData()
        got = {pd.GetArrayName(k): vtk_to_numpy(pd.GetArray(k))
               for k in range(pd.GetNumberOfArrays())}
        assert PLOTTED <= set(got), name
        assert o.GetNumberOfPoints() == final["gid"].size
        assert got["velocity"].shape == (final["gid"].size, 3)
        k = np.argsort(got["gid"])
        assert np.array_equal(got["gid"][k], final["gid"])
        assert np.array_equal(got["speed"][k], np.hypot(final["vx"], final["vy"]))
        assert np.array_equal(got["eta"][k], got["depth"][k] + got["bed"][k])
        pts = vtk_to_numpy(o.GetPoints().GetData())
        assert np.array_equal(pts[k, 0], final["x"])         # the geometry read as numbers


def test_flood_xdmf_opens_in_both_readers_with_every_layer(sloped_run):
    meshio = pytest.importorskip("meshio")
    m = meshio.read(sloped_run / "flood.xdmf")
    with h5py.File(sloped_run / "flood.h5") as f:
        ny, nx = f["max_depth"].shape
        assert len(m.cells[0].data) == nx * ny and set(m.cell_data) == set(LAYERS)
        for name in f:
            assert np.array_equal(m.cell_data[name][0], f[name][...].ravel(), equal_nan=True)
        xdmf2 = pytest.importorskip("vtkmodules.vtkIOXdmf2")
        r = xdmf2.vtkXdmfReader()
        r.SetFileName(str(sloped_run / "flood.xdmf"))
        r.Update()
        o = r.GetOutputDataObject(0)
        assert o.GetNumberOfCells() == nx * ny
        cd = o.GetCellData()
        assert {cd.GetArrayName(k) for k in range(cd.GetNumberOfArrays())} == set(LAYERS)


def test_read_state_gives_the_particle_fields_only(sloped_run):
    # the datasets written for plotting (eta, speed, velocity) stay out of read_state's fields;
    # its bed is the state's own (surface elevation minus depth)
    final, _ = read_state(sloped_run / "final.h5")
    assert not {"eta", "speed", "velocity", "xyz", "vertex"} & set(final)
    with h5py.File(sloped_run / "final.h5") as f:
        assert f["particles/velocity"].shape == (final["gid"].size, 3)
        assert f["particles/eta"].attrs["unit"] == "m"
