"""Settings by scene (parsw/needs.py): a case that says nothing under [numerics] and
[redistribution] gets the settings of the tuned cases for what it contains, and is told why."""
import copy

import pytest

from parsw import config
from tests.conftest import CASES


def _stripped(name, *sections):
    case = config.load(CASES / name)
    raw = copy.deepcopy(case.source)
    for s in sections:
        raw.pop(s, None)
    return case, config.from_dict(raw, case.path)


@pytest.mark.parametrize("name", ["conical_island.toml", "monai.toml", "dambreak_2d.toml"])
def test_a_tuned_case_without_its_settings_is_the_same_case(name):
    tuned, bare = _stripped(name, "numerics", "redistribution")
    # the whole case equal: the same run, so the same gauge RMS at the same cost
    assert bare == tuned
    assert {"numerics.kernel_shape", "redistribution.every"} <= set(bare.chosen)
    for key, (value, why) in bare.chosen.items():
        section, k = key.split(".")
        assert getattr(getattr(bare, section), k) == value and why


def _case(dim, scene, extra):
    raw = {"case": {"dim": dim, "scene": scene}, "domain": {"x": [0.0, 20.0]},
           "particles": {"spacing": 0.5}, "run": {"t_end": 1.0}}
    if dim == 2:
        raw["domain"]["y"] = [0.0, 10.0]
    for k, v in extra.items():
        raw.setdefault(k, {}).update(v)
    return config.from_dict(raw, "/tmp/needs.toml")


SOURCE = {"sources": {"spring": {"center": [5.0, 5.0], "radius": 1.0, "discharge": 0.1}}}
BEACH = {"bed": {"shapes": [{"type": "ramp", "x0": 8.0, "slope": 0.05}]}}


@pytest.mark.parametrize("dim,scene,extra,want", [
    # a new run-up case: a solitary wave onto a beach
    (2, "solitary", {"solitary": {"depth": 0.5, "height": 0.05, "x0": 5.0}, **BEACH},
     ("eta_gradient", "elliptic", 20)),
    (1, "solitary", {"solitary": {"depth": 0.5, "height": 0.05, "x0": 5.0}, **BEACH},
     ("eta_gradient", "circular", 0)),
    # a still lake over a bed: nothing stretches
    (2, "lake", {"lake": {"eta": 0.5}, **BEACH}, ("hybrid", "circular", 0)),
    # ... nor a river let in through an inflow side (the channel may be full)
    (2, "lake", {"lake": {"eta": 0.5}, **BEACH,
                 "domain": {"x_lo": "inflow"}, "boundary": {"x_lo": {"discharge": 1.0}}},
     ("hybrid", "circular", 0)),
    # ... a wave let in over it does, and runs up as the island's (an inflow side alone may
    # feed a full channel: it does not)
    (2, "lake", {"lake": {"eta": 0.5}, **BEACH,
                 "domain": {"x_lo": "wave"}, "boundary": {"x_lo": {"wave": [[0.0, 0.0], [1.0, 0.1]], "level": 0.5}}},
     ("eta_gradient", "elliptic", 20)),
    # sources and rain: the case says what it needs (cases/merewether.toml)
    (2, "lake", {"lake": {"eta": -1.0}, **SOURCE}, ("variational", "circular", 0)),
    # dam breaks: flat 2D, flat 1D, over a bed
    (2, "dam_break", {"dam_break": {"dam_x": 5.0, "depth_upstream": 1.0}},
     ("vila", "elliptic", 20)),
    (1, "dam_break", {"dam_break": {"dam_x": 5.0, "depth_upstream": 1.0}},
     ("variational", "circular", 0)),
    (2, "dam_break", {"dam_break": {"dam_x": 5.0, "depth_upstream": 1.0}, **BEACH},
     ("variational", "elliptic", 20)),
])
def test_the_scene_decides_the_settings(dim, scene, extra, want):
    c = _case(dim, scene, extra)
    assert (c.numerics.momentum, c.numerics.kernel_shape, c.redistribution.every) == want
    assert set(c.chosen) == {"numerics.momentum", "numerics.kernel_shape", "redistribution.every"}


def test_keys_the_file_sets_are_kept_and_not_reported_as_chosen():
    c = _case(2, "solitary", {"solitary": {"depth": 0.5, "height": 0.05, "x0": 5.0}, **BEACH,
                              "numerics": {"kernel_shape": "circular"}})
    assert c.numerics.kernel_shape == "circular" and "numerics.kernel_shape" not in c.chosen
    assert c.redistribution.every == 20


def test_dry_run_says_what_was_chosen_and_why(capsys):
    from parsw.cli import main
    assert main(["run", str(CASES / "dambreak_2d.toml"), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "chosen for this scene: elliptic kernel (a dam-break front); redistribution every " \
           "20 steps (a dam-break front)" in out


def test_a_fed_lake_reports_no_still_water_errors():
    # the still-lake measures (largest speed, surface deviation from the level) say nothing of a
    # lake that a source fills or a side drains: none reported
    import numpy as np
    from parsw.scenes import lake
    parts = {"x": np.array([1.0]), "y": np.array([1.0]), "vx": np.array([0.5]),
             "vy": np.zeros(1), "depth": np.array([0.2])}
    fed = _case(2, "lake", {"lake": {"eta": -1.0}, **SOURCE})
    assert lake.errors(fed, parts, 1.0, None) == ({}, None)
    still = _case(2, "lake", {"lake": {"eta": 0.5}})
    errs, _ = lake.errors(still, parts, 1.0, None)
    assert errs["max_speed"] == 0.5 and abs(errs["max_surface_deviation"] - 0.3) < 1e-12
