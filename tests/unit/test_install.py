"""`pip install .` into a plain virtual environment (no mpi4py, PyPI's serial h5py, whatever numpy
and numba pip picks) gives a working `parsw`: a case runs as a 1-rank run through the serial
stand-in communicator (parallel/serial.py) and writes its output; a checkpoint restarts."""
import os
import subprocess
import sys

import pytest

from tests.conftest import ROOT


@pytest.mark.slow          # a fresh venv and pip install: 10 s with a warm pip cache, ~1 min cold
def test_a_plain_pip_install_runs_a_case_without_mpi(tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    py = venv / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    r = subprocess.run([str(py), "-m", "pip", "install", "-q", str(ROOT)], env=env,
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    no_mpi = subprocess.run([str(py), "-c", "import mpi4py"], env=env, capture_output=True)
    assert no_mpi.returncode != 0                        # really without MPI
    parsw = venv / "bin" / "parsw"
    out = tmp_path / "out"
    r = subprocess.run([str(parsw), "run", str(ROOT / "cases/dambreak_1d.toml"), "--out", str(out),
                        "--quiet", "--set", "particles.spacing=20", "--set",
                        "output.checkpoint_every=10"], env=env, cwd=tmp_path,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "Traceback" not in r.stderr
    assert (out / "final.h5").exists() and (out / "run.json").exists()
    ckpt = sorted((out / "checkpoints").glob("ckpt_*.h5"))[0]
    r = subprocess.run([str(parsw), "run", str(ROOT / "cases/dambreak_1d.toml"), "--out",
                        str(tmp_path / "again"), "--quiet", "--restart", str(ckpt), "--set",
                        "particles.spacing=20", "--set", "output.checkpoint_every=10"],
                       env=env, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    v = subprocess.run([str(parsw), "--version"], env=env, capture_output=True, text=True)
    assert v.stdout.startswith("parsw ")


def test_the_serial_stand_in_has_the_interface_parsw_uses():
    import numpy as np
    from parsw.parallel import serial
    c = serial.COMM_WORLD.Dup()
    assert (c.Get_rank(), c.Get_size(), c.rank, c.size) == (0, 1, 0, 1)
    assert c.allreduce(3.5, op=serial.MAX) == 3.5 and c.allgather(2) == [2]
    assert c.bcast("x", root=0) == "x" and c.gather(4, root=0) == [4] and c.exscan(5) is None
    out = np.empty(3)
    c.Allreduce(np.arange(3.0), out, op=serial.SUM)
    assert np.array_equal(out, [0.0, 1.0, 2.0])
    assert c.alltoall([{"a": 1}]) == [{"a": 1}]
    serial.Request.Waitall([])
    # the whole run loop on it: the same answer as on mpi4py's COMM_SELF
    from mpi4py import MPI
    from parsw import config
    from parsw.simulation import Simulation
    from tests.conftest import CASES
    case = config.load(CASES / "dambreak_1d.toml").replace("particles", spacing=20.0)
    a = Simulation(case, comm=serial.COMM_WORLD.Dup()).run(t_end=5.0)
    b = Simulation(case, comm=MPI.COMM_SELF.Dup()).run(t_end=5.0)
    assert np.array_equal(a.state.x, b.state.x) and np.array_equal(a.state.depth, b.state.depth)


def test_numba_caches_beside_a_checkout_and_in_the_user_cache_for_a_read_only_install(
        monkeypatch, tmp_path):
    import parsw.kernels as k
    assert k._cache_dir() is None                      # a writable checkout: __pycache__
    monkeypatch.setattr(k.os, "access", lambda path, mode: False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert k._cache_dir() == str(tmp_path / "parsw" / "numba")


def test_the_serial_stand_in_has_every_communicator_method_the_source_calls():
    """Every `<...comm>.Method(` call in parsw's source names a method of the 1-rank stand-in, so
    no case fails without mpi4py for want of one (Bcast was missing: every inflow side failed)."""
    import re
    from parsw.parallel import serial
    called = set()
    for f in (ROOT / "parsw").rglob("*.py"):
        called |= set(re.findall(r"\bcomm\w*\.([A-Za-z_]\w*)\(", f.read_text()))
    called |= {m for m in re.findall(r"\bMPI\.(\w+)", "".join(
        f.read_text() for f in (ROOT / "parsw").rglob("*.py"))) if m not in ("COMM_WORLD",)}
    assert {"Bcast", "allreduce", "Allreduce", "alltoall"} <= called     # the scan finds calls
    missing = sorted(m for m in called
                     if not hasattr(serial.SerialComm, m) and not hasattr(serial, m))
    assert not missing, f"parallel/serial.py lacks {missing}"


def test_the_serial_stand_in_broadcasts_and_gathers_buffers_as_one_rank():
    import numpy as np
    from parsw.parallel import serial
    c = serial.COMM_WORLD
    a = np.arange(4.0)
    c.Bcast(a, root=0)
    assert np.array_equal(a, np.arange(4.0))
    out = np.empty(4)
    c.Allgather(a, out)
    assert np.array_equal(out, a)
    assert c.reduce(2.0) == 2.0 and c.scan(3) == 3 and c.scatter([7]) == 7
