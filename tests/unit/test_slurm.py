"""launch/slurm.sbatch with stand-in launchers: a fake `srun` (or `mpirun`) on PATH records its
arguments and runs the command (or holds, to take a signal). The script runs as SLURM runs it:
a copy in a spool folder, from the folder sbatch was called from."""
import os
import shutil
import signal
import subprocess
import time

import pytest

from tests.conftest import ROOT
from tests.output_case import write_case

FAKE = r"""#!/usr/bin/env bash
# records its arguments, drops its own options, then runs the command (FAKE_EXEC=1) or holds
# until a signal (FAKE_HOLD=1, not for the one-step warm-up)
echo "{name} $*" >> "$FAKE_LOG"
while [[ $# -gt 0 && $1 == -* ]]; do
    case "$1" in -n) shift 2 ;; *) shift ;; esac
done
if [[ -n ${{FAKE_HOLD:-}} && " $* " != *"run.max_steps=1"* ]]; then
    trap 'kill "$s" 2>/dev/null; echo "TERM received" >> "$FAKE_LOG"; exit 143' TERM
    sleep 60 >/dev/null 2>&1 &
    s=$!
    echo "holding" >> "$FAKE_LOG"
    wait "$s"
    exit 0
fi
[[ -n ${{FAKE_EXEC:-}} ]] && exec "$@"
exit 0
"""


def _fakes(tmp_path, names=("srun",)):
    bin_ = tmp_path / "bin"
    bin_.mkdir()
    for name in names:
        f = bin_ / name
        f.write_text(FAKE.format(name=name))
        f.chmod(0o755)
    return bin_


def _spooled(tmp_path):
    """The script as SLURM runs it: a copy in a spool folder, away from the checkout."""
    spool = tmp_path / "spool"
    spool.mkdir()
    script = spool / "slurm_script"
    shutil.copy(ROOT / "launch" / "slurm.sbatch", script)
    return script


def _env(tmp_path, bin_, **extra):
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("PARSW_", "SLURM_")) and k not in ("VIRTUAL_ENV",)}
    # PATH without any real srun, the stand-ins first
    path = [p for p in os.environ.get("PATH", "").split(os.pathsep)
            if p and not os.path.exists(os.path.join(p, "srun"))]
    env.update(PATH=os.pathsep.join([str(bin_)] + path), FAKE_LOG=str(tmp_path / "calls.log"),
               SLURM_JOB_ID="42", SLURM_SUBMIT_DIR=str(tmp_path / "submit"), TMPDIR=str(tmp_path))
    env.update(extra)
    return env


def _calls(tmp_path):
    log = tmp_path / "calls.log"
    return log.read_text().splitlines() if log.exists() else []


@pytest.mark.slow      # two real runs of a small case (the warm-up and the run): ~10 s
def test_slurm_script_runs_from_a_spool_copy_through_srun(tmp_path):
    """Found by PARSW_ROOT from SLURM's copy, the case relative to the submit folder; one
    process warms the kernel cache (one step), then srun runs the case; no --mpi plugin unless
    PARSW_SRUN_MPI asks."""
    bin_ = _fakes(tmp_path)
    submit = tmp_path / "submit"
    submit.mkdir()
    write_case(submit, t_end=1.0)
    script = _spooled(tmp_path)
    env = _env(tmp_path, bin_, PARSW_ROOT=str(ROOT), FAKE_EXEC="1")
    r = subprocess.run(["bash", str(script), "case.toml", "--set", "output.snapshot_every=0"],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    calls = _calls(tmp_path)
    assert len(calls) == 2, calls
    warm, run = calls
    assert warm.startswith("srun --nodes=1 --ntasks=1 python -m parsw run case.toml")
    assert "run.max_steps=1" in warm
    assert run.startswith("srun python -m parsw run case.toml --out runs/case-42")
    assert not any("--mpi" in c for c in calls)
    assert (submit / "runs" / "case-42" / "run.json").is_file()      # beside the submit folder
    assert not list(tmp_path.glob("parsw-warm.*"))                   # the warm-up's output gone


def test_slurm_script_finds_the_checkout_and_the_launcher(tmp_path):
    bin_ = _fakes(tmp_path)
    (tmp_path / "submit").mkdir()
    script = _spooled(tmp_path)
    # a copy away from the checkout, submitted from elsewhere: no checkout, said so
    r = subprocess.run(["bash", str(script)], cwd=tmp_path, env=_env(tmp_path, bin_),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "PARSW_ROOT" in r.stderr and not _calls(tmp_path)
    # submitted from the checkout: found there; the --mpi plugin from PARSW_SRUN_MPI
    env = _env(tmp_path, bin_, SLURM_SUBMIT_DIR=str(ROOT), PARSW_SRUN_MPI="pmix",
               PARSW_WARM="0")
    r = subprocess.run(["bash", str(script), "cases/stoker_1d.toml", "--out", str(tmp_path / "o")],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert _calls(tmp_path) == [f"srun --mpi=pmix python -m parsw run cases/stoker_1d.toml "
                                f"--out {tmp_path / 'o'}"]
    # run from its own place in the checkout, from another folder; no srun on PATH: mpirun
    bin2 = tmp_path / "bin2"
    bin2.mkdir()
    shutil.copy(bin_ / "srun", bin2 / "mpirun")
    (bin2 / "mpirun").write_text(FAKE.format(name="mpirun"))
    os.remove(tmp_path / "calls.log")
    env = _env(tmp_path, bin2, SLURM_NTASKS="4", PARSW_WARM="1")
    del env["SLURM_SUBMIT_DIR"]
    r = subprocess.run(["bash", str(ROOT / "launch" / "slurm.sbatch")], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    warm, run = _calls(tmp_path)
    default = ROOT / "cases" / "dambreak_2d.toml"
    assert warm.startswith(f"mpirun -n 1 python -m parsw run {default}")
    assert run == f"mpirun -n 4 python -m parsw run {default} --out runs/dambreak_2d-42"
    # PARSW_LAUNCHER names one that is not known: refused
    env["PARSW_LAUNCHER"] = "aprun"
    r = subprocess.run(["bash", str(ROOT / "launch" / "slurm.sbatch")], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "PARSW_LAUNCHER" in r.stderr


def test_slurm_script_passes_sigterm_on_to_the_ranks(tmp_path):
    """SLURM's SIGTERM before the time limit (--signal=B:TERM@120) reaches the batch script,
    which passes it on to the launcher (and so to every rank, which checkpoints and exits)."""
    text = (ROOT / "launch" / "slurm.sbatch").read_text()
    assert "#SBATCH --signal=B:TERM@120" in text
    bin_ = _fakes(tmp_path)
    (tmp_path / "submit").mkdir()
    env = _env(tmp_path, bin_, PARSW_ROOT=str(ROOT), PARSW_WARM="0", FAKE_HOLD="1")
    proc = subprocess.Popen(["bash", str(_spooled(tmp_path))], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 60
        while "holding" not in _calls(tmp_path) and time.time() < deadline:
            time.sleep(0.1)
        assert "holding" in _calls(tmp_path), proc.stderr.read() if proc.poll() is not None else ""
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "TERM received" in _calls(tmp_path), err
    assert proc.returncode == 143 and "passed on to the ranks" in err
