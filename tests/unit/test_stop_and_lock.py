"""One run per output folder (io/lock.py) and clean early stops (stop.py): a second run into a
folder in use is refused naming the holder, a stale lock is taken over; SIGTERM and SIGINT end a
run at the end of its step with a checkpoint it can continue from and no temporary file left, and
so does run.wall_limit (exit 4)."""
import json
import os
import signal
import socket
import subprocess
import sys
import time

import h5py
import pytest

from parsw.cli import run_case
from parsw.io.lock import NAME
from tests.conftest import ROOT
from tests.output_case import write_case


def _start(case, out, cwd):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-m", "parsw", "run", str(case), "--out", str(out),
                             "--quiet"], cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _wait_for(path_glob, n, deadline=240):
    end = time.time() + deadline
    while time.time() < end and len(list(path_glob())) < n:
        time.sleep(0.05)


def test_a_folder_in_use_is_refused_naming_the_holder(tmp_path, capsys):
    case = write_case(tmp_path, t_end=4.0, ckpt=0.0)
    out = tmp_path / "out"
    out.mkdir()
    holder = dict(pid=os.getpid(), host=socket.gethostname(), start="2026-12-15 09:00:00 UTC")
    (out / NAME).write_text(json.dumps(holder))          # a live holder: this very process
    assert run_case(case, out, quiet=True) == 2
    err = capsys.readouterr().err
    assert f"in use by pid {os.getpid()}" in err and "2026-12-15 09:00:00" in err, err
    assert not (out / "final.h5").exists()
    # a lock whose process is gone is taken over, and released at the end
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    (out / NAME).write_text(json.dumps(dict(holder, pid=int(dead))))
    assert run_case(case, out, quiet=True) == 0
    assert "taking over the lock" in capsys.readouterr().err
    assert (out / "final.h5").exists() and not (out / NAME).exists()


def test_two_runs_started_together_into_one_folder(tmp_path):
    case = write_case(tmp_path, t_end=30.0, ckpt=0.0)
    out = tmp_path / "out"
    a, b = _start(case, out, tmp_path), _start(case, out, tmp_path)
    ra, rb = a.wait(timeout=300), b.wait(timeout=300)
    assert sorted([ra, rb]) == [0, 2], (ra, rb, a.stderr.read(), b.stderr.read())
    assert "output folder in use by pid" in (a.stderr.read() + b.stderr.read())


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_stops_with_a_checkpoint(tmp_path, sig):
    case = write_case(tmp_path, t_end=400.0, ckpt=0.0)
    out = tmp_path / "out"
    proc = _start(case, out, tmp_path)
    _wait_for(lambda: (out / "snapshots").glob("snap_*.h5"), 3)
    proc.send_signal(sig)
    code = proc.wait(timeout=120)
    err = proc.stderr.read()
    assert code == 128 + sig, err
    assert f"{signal.Signals(sig).name} received" in err and "--restart" in err, err
    ckpts = sorted((out / "checkpoints").glob("ckpt_*.h5"))
    assert len(ckpts) == 1
    assert not list(out.rglob(".*tmp*")) and not (out / NAME).exists()
    t = float(h5py.File(ckpts[0]).attrs["time"])
    assert 0.0 < t < 400.0
    short = write_case(tmp_path, t_end=t + 2.0, ckpt=0.0, name="short.toml")
    assert run_case(short, tmp_path / "again", restart_path=ckpts[0], quiet=True) == 0


def test_the_wall_limit_stops_with_a_checkpoint(tmp_path, capsys):
    # still water runs for ever: only the wall limit ends it
    from parsw import config
    from tests.conftest import CASES
    case = config.load(CASES / "lake_bump_1d.toml").replace("run", t_end=1e6, wall_limit=1.0)
    path = tmp_path / "lake.toml"
    path.write_text(config.to_toml(case))
    assert run_case(path, tmp_path / "out", quiet=True) == 4
    err = capsys.readouterr().err
    assert "wall limit of 1 s was reached" in err and "checkpoint" in err, err
    assert len(list((tmp_path / "out" / "checkpoints").glob("ckpt_*.h5"))) == 1


FULL_DISK = r"""
import resource, signal, sys
from mpi4py import MPI                              # MPI set up first (its files are not limited)
from parsw.cli import main
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)       # writes past the limit fail with EFBIG
resource.setrlimit(resource.RLIMIT_FSIZE, (150_000, 150_000))
sys.exit(main(sys.argv[1:]))
"""


def test_a_write_failing_inside_hdf5_is_one_line_and_leaves_nothing(tmp_path):
    """A real failing write (a file-size limit: the writes past 150 kB fail as on a full disk)
    of the final state, 430 kB (inside HDF5 such a failure surfaces as h5py's deallocators'
    tracebacks, or a crash that leaves the temporary file and the lock behind): the file is
    built in memory and written in one plain write, so it is exit 2, one line, no temporary
    file, no lock, no final.h5."""
    case = tmp_path / "case.toml"
    case.write_text('[case]\ndim = 2\nscene = "dam_break"\n[domain]\nx = [0.0, 100.0]\n'
                    'y = [0.0, 50.0]\n[dam_break]\ndam_x = 50.0\ndepth_upstream = 1.0\n'
                    '[particles]\nspacing = 1.0\n[run]\nt_end = 0.5\n[output]\n'
                    'snapshot_every = 0\ncheckpoint_every = 0\nflood_map = false\n')
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-c", FULL_DISK, "run", str(case), "--out", str(out),
                        "--quiet"], capture_output=True, text=True, timeout=300,
                       cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    lines = [s for s in r.stderr.splitlines() if s.strip()]
    assert len(lines) == 1 and "final output could not be written" in lines[0], r.stderr
    assert "File too large" in lines[0], lines
    left = sorted(p.name for p in out.iterdir())
    assert "final.h5" not in left and not [n for n in left if n.startswith(".")], left


def test_a_full_disk_at_the_final_output_is_one_line_and_no_partial_file(tmp_path, capsys,
                                                                          monkeypatch):
    """ENOSPC while the final state is written: exit 2, one line naming
    the folder and the cause; final.h5 is not left half written, no temporary file stays."""
    import errno
    import parsw.io.state as state

    def full(path, *a, **k):
        with state.atomic_path(path) as tmp:
            with open(tmp, "wb") as f:
                f.write(b"partial")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    monkeypatch.setattr(state, "write_state", full)
    case = write_case(tmp_path, t_end=1.0, ckpt=0.0)
    out = tmp_path / "out"
    assert run_case(case, out, quiet=True) == 2
    err = capsys.readouterr().err
    assert "final output could not be written" in err and "No space left" in err
    assert "Traceback" not in err
    assert not (out / "final.h5").exists()
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp") or p.name.startswith(".")
                and p.name != NAME]
