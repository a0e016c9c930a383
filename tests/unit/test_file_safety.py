"""Files that are not what their names promise: symbolic links planted at the names a run writes
(its temporary files, its lock, its outputs), and a case file or DEM that is a FIFO, a device or
far too large. Nothing outside the output folder is written, nothing is read that may not end."""
import os
import socket
import subprocess
import sys

import pytest

from parsw import config
from parsw.cli import run_case
from parsw.io.atomic import atomic_path, check_writable
from parsw.io.lock import NAME, OutputLock
from tests.conftest import ROOT
from tests.output_case import write_case


def _victim(tmp_path, name):
    v = tmp_path / "elsewhere" / name
    v.parent.mkdir(exist_ok=True)
    v.write_text("precious")
    return v


def test_atomic_files_never_write_through_a_planted_link(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    victim = _victim(tmp_path, "victim")
    # predictable temporary names (.<file>.tmp<pid>, .parsw-write-test<pid>) and the final name
    for name in (f".run.json.tmp{os.getpid()}", "run.json", ".parsw-write-test" + str(os.getpid())):
        (out / name).symlink_to(victim)
    check_writable(out)
    with atomic_path(out / "run.json") as tmp:
        assert not tmp.is_symlink() and tmp.parent == out
        with open(tmp, "w") as f:
            f.write("{}")
    assert victim.read_text() == "precious"
    assert not (out / "run.json").is_symlink() and (out / "run.json").read_text() == "{}"


def test_the_lock_never_writes_through_a_planted_link(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    victim = _victim(tmp_path, "victim")
    (out / f"{NAME}.{socket.gethostname()}.{os.getpid()}").symlink_to(victim)
    lock = OutputLock(out).acquire()
    assert victim.read_text() == "precious"
    assert not (out / NAME).is_symlink() and str(os.getpid()) in (out / NAME).read_text()
    lock.release()
    # a link planted at the lock name itself is a lock held by an unknown run: never followed
    (out / NAME).symlink_to(tmp_path / "elsewhere" / "fifo")
    os.mkfifo(tmp_path / "elsewhere" / "fifo")
    with pytest.raises(Exception, match="unknown run"):
        OutputLock(out).acquire()


def test_a_run_into_a_folder_of_planted_links_writes_only_its_own_files(tmp_path):
    """Links at the predictable names of the HDF5 temporaries, the lock's private file, and at
    final.h5 and run.json: the run ends with regular files of its own, the targets untouched."""
    case = write_case(tmp_path, t_end=0.5, ckpt=0.0)
    out = tmp_path / "out"
    out.mkdir()
    pid, host = os.getpid(), socket.gethostname()
    victims = []
    for name in (f".final.h5.tmp{pid}", f".run.json.tmp{pid}", f"{NAME}.{host}.{pid}",
                 "final.h5", "run.json"):
        v = _victim(tmp_path, name.strip("."))
        (out / name).symlink_to(v)
        victims.append(v)
    assert run_case(case, out, quiet=True) == 0
    assert all(v.read_text() == "precious" for v in victims)
    for name in ("final.h5", "run.json"):
        assert (out / name).is_file() and not (out / name).is_symlink(), name
    assert (out / "final.h5").read_bytes()[:8] == b"\x89HDF\r\n\x1a\n"


def _cli(*args, cwd):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "parsw", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=60)


def test_a_case_that_is_not_a_regular_file_is_refused_unread(tmp_path):
    """/dev/zero (read forever) and a FIFO (blocks with no writer): exit 2 at once, the reason
    named, never read."""
    fifo = tmp_path / "case.toml"
    os.mkfifo(fifo)
    for path, kind in ((fifo, "a FIFO"), ("/dev/zero", "a character device"),
                       (tmp_path, "a folder")):
        r = _cli("run", str(path), "--out", str(tmp_path / "out"), cwd=tmp_path)
        assert r.returncode == 2, (path, r.returncode, r.stderr)
        assert f"{path}: not a regular file ({kind})" in r.stderr, r.stderr
        assert "Traceback" not in r.stderr


def test_a_huge_case_file_is_refused_unread(tmp_path):
    big = tmp_path / "big.toml"
    with open(big, "w") as f:
        f.write("# " + "x" * 100 + "\n")
        f.truncate(config.CASE_FILE_MAX + 1)
    with pytest.raises(config.CaseError, match="at most 16 MB"):
        config.load(big)


def test_a_dem_that_is_a_fifo_is_refused_as_not_a_regular_file(tmp_path, capsys):
    os.mkfifo(tmp_path / "bed.asc")
    case = tmp_path / "case.toml"
    case.write_text('[case]\ndim = 1\nscene = "lake"\n[domain]\nx = [0.0, 10.0]\n[lake]\n'
                    'eta = 1.0\n[bed]\ndem = "bed.asc"\n[particles]\nspacing = 0.5\n[run]\n'
                    't_end = 0.1\n')
    assert run_case(case, tmp_path / "out", quiet=True) == 2
    err = capsys.readouterr().err
    assert "[bed] dem" in err and f"{tmp_path / 'bed.asc'}: not a regular file" in err, err


LAKE = ('[case]\ndim = 1\nscene = "lake"\n[domain]\nx = [0.0, 10.0]\n[lake]\neta = 1.0\n'
        '[particles]\nspacing = 0.5\n[run]\nt_end = 0.1\n[output]\nprogress_every = 1e9\n')


def test_a_full_disk_mid_run_is_exit_2_and_one_line(tmp_path):
    """A file-size limit makes the writes past 150 kB fail as on a full disk; here the first
    snapshot (t = 0) is the file that does not fit: exit 2, one line naming it."""
    from tests.unit.test_stop_and_lock import FULL_DISK
    case = tmp_path / "case.toml"
    case.write_text('[case]\ndim = 2\nscene = "dam_break"\n[domain]\nx = [0.0, 100.0]\n'
                    'y = [0.0, 50.0]\n[dam_break]\ndam_x = 50.0\ndepth_upstream = 1.0\n'
                    '[particles]\nspacing = 1.0\n[run]\nt_end = 0.5\n[output]\n'
                    'snapshot_every = 0.25\ncheckpoint_every = 0\nflood_map = false\n')
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-c", FULL_DISK, "run", str(case), "--out", str(out),
                        "--quiet"], capture_output=True, text=True, timeout=300,
                       cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    lines = [s for s in r.stderr.splitlines() if s.strip()]
    assert len(lines) == 1 and "snap_" in lines[0] and "File too large" in lines[0], r.stderr
    assert not [p for p in (out / "snapshots").iterdir() if p.name.startswith(".")]
    assert not (out / NAME).exists()


def test_an_internal_error_leaves_its_traceback_in_the_output_folder(tmp_path, capsys,
                                                                     monkeypatch):
    import parsw.output

    def broken(self, sim):
        raise ZeroDivisionError("a bug")
    monkeypatch.setattr(parsw.output.Output, "begin", broken)
    case = tmp_path / "case.toml"
    case.write_text(LAKE)
    out = tmp_path / "out"
    assert run_case(case, out, quiet=True) == 1
    err = capsys.readouterr().err
    lines = [s for s in err.splitlines() if s.strip()]
    report = out / "error-rank0.txt"
    assert len(lines) == 1 and "internal error: ZeroDivisionError: a bug" in lines[0], err
    assert str(report.resolve()) in lines[0] and "Traceback" not in err, err
    text = report.read_text()
    assert text.startswith("Traceback") and "in broken" in text and "ZeroDivisionError" in text
    assert not (out / NAME).exists()


def test_a_closed_pipe_is_quiet(tmp_path):
    """`parsw keys | head`: the reader goes away; no error message, the status of a process
    ended by SIGPIPE."""
    r, w = os.pipe()
    os.close(r)
    try:
        p = subprocess.run([sys.executable, "-m", "parsw", "keys"], stdout=w, stderr=subprocess.PIPE,
                           text=True, timeout=60, cwd=tmp_path,
                           env=dict(os.environ, PYTHONPATH=str(ROOT)))
    finally:
        os.close(w)
    assert p.returncode == 141 and p.stderr == "", (p.returncode, p.stderr)


def test_the_first_run_after_install_says_it_is_compiling_once(tmp_path, capsys, monkeypatch):
    import hashlib
    import parsw.runner as runner
    import parsw.kernels
    cache = tmp_path / "numba-cache"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))
    monkeypatch.delenv("NUMBA_DISABLE_JIT", raising=False)
    monkeypatch.setattr(runner, "_compile_noticed", False)
    case = tmp_path / "case.toml"
    case.write_text(LAKE)
    assert run_case(case, tmp_path / "a") == 0
    assert run_case(case, tmp_path / "b") == 0
    said = capsys.readouterr().out
    assert said.count("parsw: compiling the kernels (first run after install") == 1, said
    # with the kernels in Numba's cache (an index file where Numba keeps them): nothing said
    here = os.path.dirname(os.path.abspath(parsw.kernels.__file__))
    folder = cache / f"kernels_{hashlib.sha1(here.encode()).hexdigest()}"
    assert runner._kernels_uncompiled()
    folder.mkdir(parents=True)
    (folder / "neighbours.cell_list-10.py311.nbi").write_bytes(b"")
    assert not runner._kernels_uncompiled()
    monkeypatch.setattr(runner, "_compile_noticed", False)
    assert run_case(case, tmp_path / "c") == 0
    assert "compiling the kernels" not in capsys.readouterr().out
