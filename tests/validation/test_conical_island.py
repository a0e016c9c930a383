"""The conical island, case B (Briggs et al. 1995), at a reduced resolution (dx = 0.5 m, 2,700
particles): the gauge series are written, and the wave reaches the front (G6, G9), side (G16)
and lee (G22) gauges when the measurement (cases/data/conical_island_bp6/ts2b.txt) says, with
the peak surface elevation the measured one times the run's ratio for that gauge (coarse: the
full-resolution figures come from launch/run and parsw workprecision, README). The bounds are
this run's own values with margins: a regression check at this resolution, not the physics'
accuracy."""
import numpy as np
import pytest

from parsw.cli import run_case
from parsw.gauges import read_gauges_csv
from parsw.io.measured import read_gauge_table
from tests.conftest import CASES, ROOT

SHIFT = 25.97      # model time = lab time - SHIFT (see the case file)
# This run's values at dx = 0.5 m (gauges written every step, 0.16 s apart) with the default
# eta-gradient momentum, per gauge: the peak's arrival, model minus lab [s], and the peak
# elevation, model over lab. Bounds: the arrival within one gauge sample (0.17 s: the argmax may
# move by a sample) of the value here, the peak ratio within 25 % of the one here.
ARRIVAL = {"G6": 0.59, "G9": 0.23, "G16": 0.19, "G22": 0.28}
PEAK = {"G6": 0.840, "G9": 0.935, "G16": 0.668, "G22": 0.586}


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
        assert abs(t[k] - tm[km] - ARRIVAL[g]) < 0.17, (g, t[k], tm[km])
        assert e[k] / m[km] == pytest.approx(PEAK[g], rel=0.25), (g, e[k], m[km])
