"""Every shipped case runs in a plain `pip install .` without mpi4py (the serial stand-in
communicator, parallel/serial.py) and with the numpy pip picks today: launch/test's plain-install
stage runs this file, and tests/unit/test_floodmap_gis.py, in a fresh venv. Each case at a
reduced size (a coarser spacing, a shorter run): what is checked is that it runs through and
writes its whole output, not its accuracy (the validation tests do that)."""
import json
import math
import tomllib

import numpy as np
import pytest

from parsw.parallel.mpi import HAVE_MPI
from tests.conftest import CASES

pytestmark = pytest.mark.skipif(HAVE_MPI, reason="the plain-install stage: runs without mpi4py")

SHIPPED = sorted(p.name for p in CASES.glob("*.toml"))
# (spacing factor, fraction of t_end): coarse enough for seconds per case, long enough that
# every side, source and output of the case acts at least once
REDUCED = {"monai.toml": (2.0, 0.1), "valley_2d.toml": (3.0, 0.1),
           "conical_island.toml": (2.5, 0.15), "thacker_1d.toml": (2.0, 0.1),
           "merewether.toml": (3.0, 0.03)}


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_case_runs_without_mpi(name, tmp_path):
    from parsw.cli import main
    case = tomllib.loads((CASES / name).read_text())
    factor, fraction = REDUCED.get(name, (3.0 if case["case"].get("dim", 2) == 2 else 4.0, 0.1))
    spacing = case["particles"]["spacing"] * factor
    t_end = case["run"]["t_end"] * fraction
    out = tmp_path / "out"
    rc = main(["run", str(CASES / name), "--out", str(out), "--quiet",
               "--set", f"particles.spacing={spacing!r}", "--set", f"run.t_end={t_end!r}"])
    assert rc == 0
    summary = json.loads((out / "run.json").read_text())
    assert summary["ranks"] == 1 and summary["particles"] > 0
    assert math.isclose(summary["time"], t_end, rel_tol=1e-9)
    assert np.isfinite(summary["volume_ledger"]["balance"])
    assert (out / "final.h5").is_file()
