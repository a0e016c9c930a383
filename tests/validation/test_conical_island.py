"""The conical island, case B (Briggs et al. 1995), at a reduced resolution (dx = 0.5 m, 2,700
particles): the gauge series are written, and the wave reaches the front (G6, G9), side (G16)
and lee (G22) gauges when the measurement (cases/data/conical_island_bp6/ts2b.txt) says, within
0.7 s, with the peak surface elevation within a factor of 2.5 of the measured one (coarse: the
full-resolution figures are in the issue notes and come from launch/run)."""
import numpy as np
import pytest

from parsw.cli import run_case
from parsw.gauges import read_gauges_csv
from parsw.io.measured import read_gauge_table
from tests.conftest import CASES, ROOT

SHIFT = 25.97      # model time = lab time - SHIFT (see the case file)


def test_conical_island_gauges_against_measurement(tmp_path):
    out = tmp_path / "out"
    assert run_case(CASES / "conical_island.toml", out, quiet=True,
                    overrides=["particles.spacing=0.5", "run.t_end=10.5", "output.snapshot_every=0"]) == 0
    names, t, v = read_gauges_csv(out / "gauges.csv")
    mn, mt, mv = read_gauge_table(ROOT / "cases/data/conical_island_bp6/ts2b.txt")
    assert np.allclose(v[0, :, 0], 0.32, atol=2e-3)        # still water at t = 0 away from the wave
    for g in ("G6", "G9", "G16", "G22"):
        e = v[:, names.index(g), 0] - 0.32
        m = mv[:, mn.index(g)]
        tm = mt - SHIFT
        sel = tm <= t[-1]
        k, km = int(np.argmax(e)), int(np.argmax(np.where(sel, m, -1.0)))
        assert abs(t[k] - tm[km]) < 0.7, (g, t[k], tm[km])
        assert m[km] / 2.5 < e[k] < 2.5 * m[km], (g, e[k], m[km])
