"""Launchers: the scaling driver runs real mpirun jobs and writes its table and plot; the SLURM
template is valid bash that runs parsw through srun."""
import csv
import os
import shutil
import subprocess
import sys

import pytest

from tests.conftest import ROOT
from tests.output_case import write_case


@pytest.mark.slow      # 14 s (mpirun -n 1 and -n 2, strong and weak): skipped by -m "not slow"
@pytest.mark.skipif(shutil.which("mpirun") is None, reason="no mpirun on PATH")
def test_scaling_driver_writes_csv_and_png(tmp_path):
    case = write_case(tmp_path)
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    r = subprocess.run([sys.executable, "-m", "parsw.studies.scaling", str(case), "--ranks", "1,2",
                        "--steps", "3", "--out", str(tmp_path / "sc"),
                        "--set", "output.snapshot_every=0", "--set", "output.checkpoint_every=0"],
                       env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(open(tmp_path / "sc" / "scaling.csv")))
    assert [(x["mode"], int(x["ranks"])) for x in rows] == [("strong", 1), ("strong", 2),
                                                            ("weak", 1), ("weak", 2)]
    assert rows[0]["particles"] == rows[1]["particles"]
    assert int(rows[3]["particles"]) > 1.8 * int(rows[2]["particles"])   # weak: size grows with P
    assert float(rows[0]["speedup"]) == 1.0 and all(float(x["wall_per_step_s"]) > 0 for x in rows)
    # the memory columns: the largest rank's peak and the ghost layer (none on one rank)
    assert all(float(x["peak_rss_mb_max"]) > float(x["start_rss_mb_max"]) > 10 for x in rows)
    assert float(rows[0]["ghosts_per_owned"]) == 0 < float(rows[1]["ghosts_per_owned"]) < 1
    assert int(rows[1]["owned_max"]) < int(rows[0]["owned_max"])
    assert (tmp_path / "sc" / "scaling.png").stat().st_size > 10000


def test_slurm_template_is_valid_and_uses_srun():
    text = (ROOT / "launch" / "slurm.sbatch").read_text()
    assert "#SBATCH --ntasks-per-node" in text and "srun" in text and "parsw run" in text
    assert subprocess.run(["bash", "-n", str(ROOT / "launch" / "slurm.sbatch")]).returncode == 0
