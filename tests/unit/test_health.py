"""A run that goes wrong stops and says so (parsw/health.py): a collapsing time step (Stoker with
no viscosity: dt falls by orders of magnitude within a hundred steps), a field gone
non-finite or non-positive, and a depth solve that does not converge each stop the run with exit
3, a message naming the step, the time and the particle, and a diagnostic snapshot."""
import h5py
import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.cli import run_case
from parsw.health import RunFault, check_state
from parsw.scenes import initial_particles
from tests.conftest import CASES


def _case_file(tmp_path, name, **sets):
    import tomllib
    raw = tomllib.loads((CASES / name).read_text())
    for key, value in sets.items():
        section, k = key.split(".")
        raw.setdefault(section, {})[k] = value
    path = tmp_path / name
    path.write_text(config.to_toml(config.from_dict(raw, str(CASES / name))))
    return path


def test_a_collapsing_time_step_stops_the_run(tmp_path, capsys):
    # no viscosity at all (with beta, the supersonic term, Stoker at alpha 0 runs through:
    # tests/stability)
    path = _case_file(tmp_path, "stoker_1d.toml", **{"viscosity.alpha": 0.0, "viscosity.beta": 0.0})
    assert run_case(path, tmp_path / "out", quiet=True) == 3
    err = capsys.readouterr().err
    for words in ("fell below dt_min", "of the first step", "the limiting particle: particle gid",
                  "velocity", "Likely cause", "viscosity", "fault.h5"):
        assert words in err, err
    with h5py.File(tmp_path / "out" / "fault.h5") as f:
        assert "fell below dt_min" in f.attrs["fault"]
        # stopped at the collapse (step 1294 at t = 3.6 s; the compression limit on the step
        # slows it down), not crawling on
        assert f.attrs["step"] < 3000
        assert f["particles/depth"].shape[0] > 0
    assert not (tmp_path / "out" / "final.h5").exists()


def test_dt_min_is_a_key(tmp_path):
    # with dt_min above the first step the run stops at once
    path = _case_file(tmp_path, "stoker_1d.toml", **{"run.dt_min": 10.0})
    assert run_case(path, tmp_path / "out", quiet=True) == 3


def test_a_depth_solve_that_does_not_converge_stops_the_run(tmp_path, capsys, monkeypatch):
    # Newton falls back to bisection, which brackets any root: non-convergence needs a broken
    # state, so the solve is made to report it at the 5th evaluation after the set-up's
    from parsw.physics import DepthSolveError, ShallowWater
    evaluate = ShallowWater.evaluate
    calls = []

    def failing(self, p, dt=0.0):
        calls.append(1)
        if len(calls) == 6:
            raise DepthSolveError("depth solve did not converge to 1e-14 in 50 iterations for "
                                  "some particles")
        return evaluate(self, p, dt)

    monkeypatch.setattr(ShallowWater, "evaluate", failing)
    assert run_case(CASES / "dambreak_1d.toml", tmp_path / "out", quiet=True) == 3
    err = capsys.readouterr().err
    assert "step 5, t = " in err and "did not converge" in err and "Likely cause" in err, err
    assert (tmp_path / "out" / "fault.h5").exists()


@pytest.mark.parametrize("field,value,words", [("vx", np.nan, "vx is not finite"),
                                               ("depth", np.inf, "depth is not finite"),
                                               ("volume", -1.0, "volume = -1 <= 0"),
                                               ("hsml", 0.0, "hsml = 0 <= 0")])
def test_a_bad_field_is_named_with_its_particle(field, value, words):
    p = initial_particles(config.load(CASES / "dambreak_1d.toml"))
    check_state(p, MPI.COMM_WORLD, 7, 1.5)            # a healthy state passes
    getattr(p, field)[12] = value
    with pytest.raises(RunFault) as e:
        check_state(p, MPI.COMM_WORLD, 7, 1.5)
    msg = str(e.value)
    assert words in msg and "step 7, t = 1.5 s" in msg and f"gid {p.gid[12]}" in msg, msg
