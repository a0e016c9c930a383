"""Numbers parsw writes into files and override strings are plain numbers, also when they are
numpy scalars (whose repr under numpy 2 is `np.float64(...)`, which GDAL reads as 0 and TOML
cannot parse). These fail under numpy 2 where a numpy scalar's repr is written."""
import tomllib

import numpy as np

from parsw import config
from parsw.io.raster import plain, read_esri_ascii, write_esri_ascii
from parsw.io.snapshots import write_xdmf


def test_plain_writes_numpy_scalars_as_numbers():
    assert plain(np.float64(500010.0)) == "500010.0"
    assert plain(np.float32(0.5)) == "0.5" and plain(np.int64(3)) == "3.0"
    assert float(plain(np.float64(0.1) + np.float64(0.2))) == 0.1 + 0.2     # exact


def test_an_ascii_grid_from_numpy_scalars_reads_back_at_its_origin(tmp_path):
    a = np.arange(6.0).reshape(3, 2)
    write_esri_ascii(tmp_path / "g.asc", a, np.float64(500010.0), np.float64(4.2e6),
                     np.float64(2.5))
    head = (tmp_path / "g.asc").read_text().splitlines()[:5]
    assert head == ["ncols 3", "nrows 2", "xllcorner 500010.0", "yllcorner 4200000.0",
                    "cellsize 2.5"]
    z, x0, y0, cell = read_esri_ascii(tmp_path / "g.asc")
    assert (x0, y0, cell) == (500010.0, 4.2e6, 2.5) and np.array_equal(z, a)


def test_snapshot_times_are_plain_numbers(tmp_path):
    write_xdmf(tmp_path / "s.xdmf", [(np.float64(0.25), "a.h5", 4), (np.float64(0.5), "b.h5", 4)],
               "")
    text = (tmp_path / "s.xdmf").read_text()
    assert '<Time Value="0.25"/>' in text and '<Time Value="0.5"/>' in text
    assert "np." not in text


def test_the_effective_case_holds_plain_numbers():
    # a case changed with a numpy scalar (a study's spacing) is written back as TOML that parses
    import dataclasses

    from tests.conftest import CASES
    base = config.load(CASES / "dambreak_1d.toml")
    c = config.with_overrides(base, [f"particles.spacing={plain(np.float64(2.5))}"])
    assert c.particles.spacing == 2.5
    c = dataclasses.replace(c, particles=dataclasses.replace(c.particles,
                                                             spacing=np.float64(2.25)))
    text = config.to_toml(c)
    assert "np." not in text
    assert tomllib.loads(text)["particles"]["spacing"] == 2.25
