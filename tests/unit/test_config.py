"""Case files: bad input stops before any work with file, key and expectation in the message."""
import os
import subprocess
import sys

import pytest

from parsw import config
from tests.conftest import CASES, ROOT

GOOD = (CASES / "dambreak_1d.toml").read_text()


def write(tmp_path, text, name="case.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("name", sorted(p.name for p in CASES.glob("*.toml")))
def test_shipped_cases_load(name):
    case = config.load(CASES / name)
    assert case.case.name == name[:-5]


BAD = [
    # (replace this, with this, words the message must contain)
    ("spacing = 2.0", "spacing = 2.0\nspacng = 1.0", ["[particles] spacng", "unknown key"]),
    ("[run]", "[runn]\nx = 1\n[run]", ["[runn]", "unknown section"]),
    ("spacing = 2.0", 'spacing = "2"', ["[particles] spacing", "positive number"]),
    ("spacing = 2.0", "spacing = true", ["[particles] spacing", "positive number"]),
    ("depth_upstream = 10.0", "depth_upstream = -10.0", ["[dam_break] depth_upstream", "positive"]),
    ("depth_downstream = 0.0", "depth_downstream = -1.0", ["[dam_break] depth_downstream", ">= 0"]),
    ("x = [0.0, 2000.0]", "x = [0.0, 0.0]", ["[domain] x", "empty domain"]),
    ("x = [0.0, 2000.0]", "x = [0.0]", ["[domain] x", "two numbers"]),
    ("dam_x = 1000.0", "dam_x = 5000.0", ["[dam_break] dam_x", "inside"]),
    ("spacing = 2.0", "spacing = 800.0", ["[particles] spacing", "reservoir"]),
    ('kernel = "cubic_spline"', 'kernel = "gaussian"', ["[numerics] kernel", "'cubic_spline'"]),
    ('momentum = "variational"', 'momentum = "sph"', ["[numerics] momentum", "'vila'"]),
    ("dim = 1", "dim = 3", ["[case] dim", "integer from 1 to 2"]),
    ("t_end = 30.0", "", ["[run] t_end", "missing"]),
    ("dim = 1", "dim = 2", ["[domain] y", "missing"]),
    ("x_lo = \"wall\"", "x_lo = \"sponge\"", ["[domain] x_lo", "'open'"]),
    ('momentum = "variational"', 'momentum = "variational"\ncfl = 5.0', ["[numerics] cfl", "at most 1",
                                                                      "leapfrog"]),
    ("x_lo = \"wall\"", "x_lo = \"periodic\"", ["[domain] x_lo = 'periodic', x_hi = 'wall'",
                                                 "both periodic"]),
]


def test_periodic_x_needs_a_spacing_that_divides_the_length(tmp_path):
    text = GOOD.replace('x_lo = "wall"\nx_hi = "wall"', 'x_lo = "periodic"\nx_hi = "periodic"')
    assert text != GOOD
    config.load(write(tmp_path, text))                 # 2000 m / 2 m: whole cells
    p = write(tmp_path, text.replace("spacing = 2.0", "spacing = 3.0"))
    with pytest.raises(config.CaseError, match=r"\[particles\] spacing = 3.0.*divides the periodic"):
        config.load(p)


@pytest.mark.parametrize("old,new,words", BAD)
def test_bad_case_rejected_with_file_and_key(tmp_path, old, new, words):
    assert old in GOOD
    p = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(config.CaseError) as e:
        config.load(p)
    msg = str(e.value)
    assert str(p) in msg
    for w in words:
        assert w in msg, msg


def test_not_toml_and_missing_file(tmp_path):
    with pytest.raises(config.CaseError, match="not valid TOML"):
        config.load(write(tmp_path, "[case\n"))
    with pytest.raises(config.CaseError, match="cannot read"):
        config.load(tmp_path / "nope.toml")


def _cli(*args, cwd, env_extra=None):
    env = dict(os.environ, PYTHONPATH=str(ROOT), **(env_extra or {}))
    return subprocess.run([sys.executable, "-m", "parsw", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


def test_cli_bad_case_exits_cleanly_and_writes_nothing(tmp_path):
    p = write(tmp_path, GOOD.replace("depth_upstream = 10.0", "depth_upstream = -1.0"))
    out = tmp_path / "out"
    r = _cli("run", str(p), "--out", str(out), cwd=tmp_path)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert "[dam_break] depth_upstream" in r.stderr and str(p) in r.stderr
    assert not out.exists()
    assert not (tmp_path / "out").exists()


def test_cli_unwritable_output_fails_before_the_run(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = _cli("run", str(CASES / "dambreak_1d.toml"), "--out", str(blocker / "sub"), cwd=tmp_path)
    assert r.returncode == 2
    assert "cannot be written" in r.stderr and "Traceback" not in r.stderr


def test_cli_run_writes_state_profile_picture(tmp_path):
    p = write(tmp_path, GOOD.replace("spacing = 2.0", "spacing = 10.0").replace("t_end = 30.0", "t_end = 5.0"))
    out = tmp_path / "res"
    r = _cli("run", str(p), "--out", str(out), "--quiet", "--set", "output.picture=true",
             cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for f in ("final.h5", "profile.csv", "depth.png"):
        assert (out / f).stat().st_size > 0
    assert "picture:" in r.stdout and "L1 error of depth" in r.stdout
    assert not list(out.glob(".*tmp*"))
    # not asked for: no picture, and matplotlib never imported (what it costs a small run)
    bare = tmp_path / "bare"
    r = _cli("run", str(p), "--out", str(bare), "--quiet", cwd=tmp_path,
             env_extra={"PYTHONPROFILEIMPORTTIME": "1"})
    assert r.returncode == 0, r.stderr
    assert not (bare / "depth.png").exists() and "picture:" not in r.stdout
    assert "matplotlib" not in r.stderr
    from parsw.io.state import read_state
    fields, attrs = read_state(out / "final.h5")
    assert attrs["time"] == pytest.approx(5.0)
    assert fields["gid"].size == 100
