"""Checkpoints that do not fit the run they would continue: input files changed under the same
names (DEM, Manning map, hydrograph), and attributes edited after the file was written (time,
step, format); the older formats are still read."""
import json
import shutil

import h5py
import numpy as np
import pytest

from parsw import config
from parsw.cli import run_case
from parsw.io.checkpoint import (FORMAT, FORMAT_1, FORMAT_2, CheckpointError, check_checkpoint,
                                 input_files)
from parsw.io.parallel_h5 import attrs_digest

CASE = """
[case]
dim = 1
scene = "lake"
[domain]
x = [0.0, 10.0]
x_lo = "inflow"
x_hi = "outflow"
[boundary.x_lo]
discharge = "q.csv"
[boundary.x_hi]
level = 1.0
[lake]
eta = 1.0
[bed]
dem = "bed.asc"
[friction]
manning_map = "n.asc"
[particles]
spacing = 0.5
[run]
t_end = 0.6
[output]
snapshot_every = 0
checkpoint_every = 0.3
flood_map = false
progress_every = 1e9
"""


def test_an_esri_grids_prj_is_an_input_too(tmp_path):
    from types import SimpleNamespace as NS
    (tmp_path / "bed.asc").write_text("")
    (tmp_path / "bed.prj").write_text("WKT")
    case = NS(path=str(tmp_path / "c.toml"), boundary={}, domain=NS(), bed=NS(dem="bed.asc"))
    assert [(label, p.name) for label, p in input_files(case)] == [
        ("[bed] dem", "bed.asc"), ("[bed] dem (its .prj)", "bed.prj")]


def _raster(path, value):
    path.write_text("ncols 12\nnrows 1\nxllcorner -1.0\nyllcorner -0.5\ncellsize 1.0\n"
                    f"NODATA_value -9999\n{' '.join([str(value)] * 12)}\n")


@pytest.fixture(scope="module")
def ckpt_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    case = d / "case.toml"
    case.write_text(CASE)
    _raster(d / "bed.asc", 0.0)
    _raster(d / "n.asc", 0.02)
    (d / "q.csv").write_text("t,q\n0,0.0\n100,0.0\n")
    assert run_case(case, d / "out", quiet=True) == 0
    ckpt = sorted((d / "out" / "checkpoints").glob("ckpt_*.h5"))[0]
    return case, ckpt


def test_every_file_the_case_names_is_an_input():
    """The labels and paths come from the case's keys alone (the schema's file keys and the
    sides' series given as file names), relative to the case file unless absolute."""
    from types import SimpleNamespace as NS
    case = NS(path="/cases/c.toml", boundary={"x_lo": {"discharge": "q.csv"},
                                              "x_hi": {"stage": "/abs/eta.txt", "level": 1.0}},
              domain=NS(x_lo="inflow", x_hi="outflow"),
              bed=NS(dem="bed.asc"), friction=NS(manning_map="n.asc"), measured=NS(gauges="ts.txt"))
    got = {label: str(p) for label, p in input_files(case)}
    assert got == {"[bed] dem": "/cases/bed.asc", "[friction] manning_map": "/cases/n.asc",
                   "[measured] gauges": "/cases/ts.txt",
                   "[boundary.x_lo] discharge": "/cases/q.csv",
                   "[boundary.x_hi] stage": "/abs/eta.txt"}, got


@pytest.mark.parametrize("name,label,text", [
    ("bed.asc", "[bed] dem", None),
    ("n.asc", "[friction] manning_map", None),
    ("q.csv", "[boundary.x_lo] discharge", "t,q\n0,0.5\n100,0.5\n")])
def test_an_input_file_changed_under_its_name_is_refused(ckpt_run, name, label, text):
    case, ckpt = ckpt_run
    f = case.parent / name
    keep = f.read_text()
    try:
        if text is None:
            _raster(f, 0.05 if name == "n.asc" else -0.2)
        else:
            f.write_text(text)
        with pytest.raises(CheckpointError) as e:
            check_checkpoint(ckpt, config.load(case))
        assert label in str(e.value) and str(f) in str(e.value), str(e.value)
        assert "changed since the checkpoint was written" in str(e.value)
    finally:
        f.write_text(keep)
    check_checkpoint(ckpt, config.load(case))          # the same contents again: accepted


def test_a_restart_with_a_changed_dem_exits_2_naming_it(ckpt_run, tmp_path, capsys):
    case, ckpt = ckpt_run
    d = tmp_path / "c"
    shutil.copytree(case.parent, d, ignore=shutil.ignore_patterns("out"))
    _raster(d / "bed.asc", -0.2)
    assert run_case(d / "case.toml", tmp_path / "res", restart_path=ckpt, quiet=True) == 2
    err = capsys.readouterr().err
    assert "[bed] dem" in err and str(d / "bed.asc") in err and "Traceback" not in err, err
    assert not (tmp_path / "res" / "final.h5").exists()
    _raster(d / "bed.asc", 0.0)                     # the run's own DEM again: it continues
    assert run_case(d / "case.toml", tmp_path / "res", restart_path=ckpt, quiet=True) == 0


def _edited(good, path, **attrs):
    """A copy of checkpoint `good` with attributes set (None: removed); 'redigest' recomputes the
    attributes' digest (a consistent file whose values are wrong)."""
    redigest = attrs.pop("redigest", False)
    shutil.copy(good, path)
    with h5py.File(path, "r+") as f:
        for k, v in attrs.items():
            if v is None:
                del f.attrs[k]
            else:
                f.attrs[k] = v
        if redigest:
            f.attrs["digest"] = attrs_digest({k: f.attrs[k] for k in f.attrs})
    return path


def test_edited_attributes_are_refused(ckpt_run, tmp_path):
    case, good = ckpt_run
    c = config.load(case)
    with h5py.File(good) as f:
        assert f.attrs["format"] == FORMAT and "digest" in f.attrs
    for path, words in [
            (_edited(good, tmp_path / "nan.h5", time=np.nan), ["attributes do not match their digest"]),
            (_edited(good, tmp_path / "step.h5", step=7), ["attributes do not match their digest"]),
            (_edited(good, tmp_path / "nan2.h5", time=np.nan, redigest=True),
             ["time = nan", "a finite time >= 0"]),
            (_edited(good, tmp_path / "neg.h5", step=-3, redigest=True), ["step = -3", "integer >= 0"]),
            (_edited(good, tmp_path / "inf.h5", time=np.inf, redigest=True), ["time = inf"]),
            (_edited(good, tmp_path / "f1.h5", format=FORMAT_1), ["format attribute", FORMAT]),
            (_edited(good, tmp_path / "f1b.h5", format=FORMAT_1, digest=None, inputs=None),
             ["format attribute 'parsw-checkpoint-1' (no digests)", "fields/"]),
            (_edited(good, tmp_path / "f2.h5", format=FORMAT_2), ["format attribute", FORMAT]),
            (_edited(good, tmp_path / "nodigest.h5", digest=None), ["no digest of its attributes"]),
            (_edited(good, tmp_path / "fmt.h5", format="1"), ["not a parsw checkpoint"])]:
        with pytest.raises(CheckpointError) as e:
            check_checkpoint(path, c)
        for w in words:
            assert w in str(e.value), (path.name, str(e.value))


def test_files_of_the_older_formats_are_still_read(ckpt_run, tmp_path):
    case, good = ckpt_run
    c = config.load(case)
    two = _edited(good, tmp_path / "two.h5", format=FORMAT_2, digest=None, inputs=None)
    assert float(check_checkpoint(two, c)["time"]) > 0
    one = _edited(good, tmp_path / "one.h5", format=FORMAT_1, digest=None, inputs=None)
    with h5py.File(one, "r+") as f:          # a file of format 1: no digests at all
        del f["_digests"]
        f.visititems(lambda n, o: o.attrs.__delitem__("crc32")
                     if isinstance(o, h5py.Dataset) and "crc32" in o.attrs else None)
    assert float(check_checkpoint(one, c)["time"]) > 0
    assert json.loads(str(h5py.File(good)["/"].attrs["inputs"]))["[bed] dem"]["sha256"]


def test_zone_and_footprint_files_are_inputs(tmp_path):
    """A friction zone read from a file and the building footprints are inputs like the DEM: a
    restart after one changed under its name is refused."""
    from types import SimpleNamespace as NS
    (tmp_path / "houses").mkdir()
    for k in range(2):
        (tmp_path / "houses" / f"h{k}.csv").write_text("0,0\n1,0\n1,1\n")
    case = NS(path=str(tmp_path / "c.toml"), boundary={}, domain=NS(),
              zone_files={"road[0]": ("road", "roads.geojson"),
                          "road[1]": ("road", "roads.geojson")},
              buildings=NS(files=["houses/*.csv"], folder=None))
    got = {label: str(p) for label, p in input_files(case)}
    assert got == {"[friction.zones] road": str(tmp_path / "roads.geojson"),
                   "[buildings] houses/h0.csv": str(tmp_path / "houses" / "h0.csv"),
                   "[buildings] houses/h1.csv": str(tmp_path / "houses" / "h1.csv")}, got
