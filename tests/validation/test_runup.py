"""The paper's dam-break run-up on a 10 % slope with an end wall: the 1D channel and the 2D planform
versions agree at the gauges (x = 1.4 m in the reservoir, 3.4 m at the foot of the slope): mean
|h_1D - h_2D| below 5 mm of the 0.25 m depth, G2's peak within 3 %, the arrival at G2 within
0.1 s (measured at these resolutions: 1.4 / 2.8 mm, 0.3 %, 0.06 s; the 2D case redistributes
every 20 steps: without it the thin front's particle columns part and the 2D front lags by
0.17 s); no particle passes the end wall."""
import numpy as np
import pytest

from parsw.cli import run_case
from parsw.gauges import read_gauges_csv
from parsw.io.state import read_state
from tests.conftest import CASES


def test_runup_1d_and_2d_agree_at_the_gauges(tmp_path):
    res = {}
    for name, dx in (("runup_1d", 0.02), ("runup_2d", 0.04)):
        out = tmp_path / name
        assert run_case(CASES / f"{name}.toml", out, quiet=True,
                        overrides=[f"particles.spacing={dx}", "output.flood_map=false"]) == 0
        res[name] = read_gauges_csv(out / "gauges.csv")
        final, _ = read_state(out / "final.h5")
        assert final["x"].max() <= 6.0 - 0.25 * dx + 1e-12
    n1, t1, v1 = res["runup_1d"]
    n2, t2, v2 = res["runup_2d"]
    assert n1 == n2 == ["G1", "G2"]
    for k in range(2):
        h1 = np.interp(t2, t1, v1[:, k, 1])
        h2 = v2[:, k, 1]
        assert np.mean(np.abs(h1 - h2)) < 0.005, k
    assert v2[:, 1, 1].max() == pytest.approx(v1[:, 1, 1].max(), rel=0.03)
    arrive = lambda t, h: t[np.argmax(h > 0.005)]
    assert abs(arrive(t1, v1[:, 1, 1]) - arrive(t2, v2[:, 1, 1])) < 0.1
    assert v1[:, 1, 1].max() > 0.1          # the bore reached the slope
