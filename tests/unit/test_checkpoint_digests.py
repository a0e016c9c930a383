"""Checkpoint digests as datasets (format 4: the digest table /_digests, no per-rank attribute,
whose size HDF5 limits to 64 KiB), and the files of format 3 (a crc32 attribute on each
dataset) still read: a restart from either continues bit for bit."""
import shutil

import h5py
import numpy as np
import pytest

from parsw.cli import run_case
from parsw.io.checkpoint import FORMAT, FORMAT_3, CheckpointError, check_checkpoint
from parsw.io.parallel_h5 import _read_table, attrs_digest
from parsw import config
from tests.output_case import write_case


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("digests")
    case = write_case(d, t_end=6.0, ckpt=3.0)
    assert run_case(case, d / "out", quiet=True) == 0
    return case, d / "out", sorted((d / "out" / "checkpoints").glob("ckpt_*.h5"))[0]


def _as_format_3(src, dst):
    """A copy of checkpoint src as format 3 wrote it: each dataset's digests in its attributes."""
    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        for name, (crc, rows) in _read_table(f).items():
            f[name].attrs["crc32"] = crc
            if rows is not None and not np.array_equal(rows, f["ranks/counts"][...]):
                f[name].attrs["rows"] = rows
        del f["_digests"]
        f.attrs["format"] = FORMAT_3
        f.attrs["digest"] = attrs_digest({k: f.attrs[k] for k in f.attrs})
    return dst


def _particles(path):
    with h5py.File(path) as f:
        g = f["particles"]
        return {k: g[k][...] for k in g}


def test_checkpoint_digests_are_a_table_of_datasets(run):
    case, out, ckpt = run
    with h5py.File(ckpt) as f:
        assert f.attrs["format"] == FORMAT
        table = _read_table(f)
        names = []
        f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset)
                     and not n.startswith("_digests/") else None)
        assert sorted(table) == sorted(names) and "fields/x" in table
        # no dataset carries an attribute that grows with the ranks
        for n in names:
            assert "crc32" not in f[n].attrs and "rows" not in f[n].attrs, n
        assert f["_digests/crc32"].shape == (len(names), 1)
    # a digest changed in the table: the dataset named
    bad = ckpt.parent.parent / "bad.h5"
    shutil.copy(ckpt, bad)
    with h5py.File(bad, "r+") as f:
        i = [n.decode() for n in f["_digests/names"][...]].index("fields/depth")
        f["_digests/crc32"][i, 0] = f["_digests/crc32"][i, 0] + 1
    with pytest.raises(CheckpointError, match="fields/depth do not match their digests"):
        check_checkpoint(bad, config.load(case))


def test_a_format_3_checkpoint_restarts_bit_for_bit(run, tmp_path):
    case, out, ckpt = run
    old = _as_format_3(ckpt, tmp_path / "three.h5")
    assert check_checkpoint(old, config.load(case))["format"] == FORMAT_3
    assert run_case(case, tmp_path / "res", restart_path=old, quiet=True) == 0
    a, b = _particles(out / "final.h5"), _particles(tmp_path / "res" / "final.h5")
    assert set(a) == set(b)
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    # format 3 with a damaged block: still found through its attribute
    with h5py.File(old, "r+") as f:
        f["fields/vx"][0] = f["fields/vx"][0] + 1.0
    with pytest.raises(CheckpointError, match="fields/vx do not match their digests"):
        check_checkpoint(old, config.load(case))
