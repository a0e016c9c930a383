"""[dam_break]: a depth above the local bed (depth_*) or a surface elevation (level_*), exactly
one of each pair; over a sloping bed the two give different water, on a flat bed the same."""
import numpy as np
import pytest

from parsw import config
from parsw.bathymetry import bed_of
from parsw.scenes import dam_break


def case(dim=1, bed=True, path="levels.toml", **dam):
    raw = {"case": {"dim": dim, "scene": "dam_break"},
           "domain": {"x": [0.0, 10.0]},
           "dam_break": {"dam_x": 5.0, **dam},
           "particles": {"spacing": 0.1},
           "run": {"t_end": 1.0}}
    if dim == 2:
        raw["domain"]["y"] = [0.0, 1.0]
    if bed:
        # the bed rises along x: 0 at x = 0, 1 m at x = 10 m
        raw["bed"] = {"shapes": [{"type": "plane", "z0": 0.0,
                                  "slope": [0.1] if dim == 1 else [0.1, 0.0]}]}
    return config.from_dict(raw, path)


def depth_and_surface(c):
    x, y, h, _, _, _ = dam_break.particles(c)
    return x, h, h + bed_of(c)(x, y)


@pytest.mark.parametrize("dim", [1, 2])
def test_depth_upstream_is_the_depth_above_the_local_bed(dim):
    x, h, eta = depth_and_surface(case(dim, depth_upstream=0.4))
    assert x.size and np.all(x < 5.0)                       # dry downstream (the default)
    assert np.all(h == 0.4)                                 # the same depth everywhere
    assert np.allclose(eta, 0.4 + 0.1 * x)                  # the surface follows the bed
    assert np.ptp(eta) > 0.4


@pytest.mark.parametrize("dim", [1, 2])
def test_level_upstream_is_a_flat_surface_over_the_bed(dim):
    x, h, eta = depth_and_surface(case(dim, level_upstream=1.0, level_downstream=0.8))
    up, down = x < 5.0, x >= 5.0
    assert np.allclose(eta[up], 1.0) and np.allclose(eta[down], 0.8)   # flat surfaces
    assert np.allclose(h[up], 1.0 - 0.1 * x[up])
    assert h[up].max() > 0.99 and h[up].min() < 0.51
    # the bed rises above the downstream level at x = 8 m: dry beyond
    assert down.any() and x[down].max() < 8.0 and x[down].min() < 5.1


def test_depth_downstream_over_a_bed_follows_the_bed():
    x, h, eta = depth_and_surface(case(level_upstream=1.0, depth_downstream=0.2))
    down = x >= 5.0
    assert np.all(h[down] == 0.2) and x[down].max() > 9.9   # wet to the end, 0.2 m above the bed
    assert np.allclose(eta[down], 0.2 + 0.1 * x[down])


def test_on_a_flat_bed_a_level_is_the_depth():
    by_depth = dam_break.particles(case(bed=False, depth_upstream=1.0, depth_downstream=0.5))
    by_level = dam_break.particles(case(bed=False, level_upstream=1.0, level_downstream=0.5))
    for a, b in zip(by_depth, by_level):
        assert np.array_equal(a, b)
    c = case(bed=False, level_upstream=1.0, level_downstream=0.5)
    assert dam_break.flat_depth(c.dam_break, "upstream") == 1.0
    assert dam_break.flat_depth(c.dam_break, "downstream") == 0.5


def test_the_case_round_trips_through_toml():
    c = case(level_upstream=1.0, level_downstream=0.8)
    assert c.dam_break.depth_upstream is None and c.dam_break.depth_downstream is None
    text = config.to_toml(c)
    assert "level_upstream = 1.0" in text and "depth_upstream" not in text
    assert config.from_dict(config.tomllib.loads(text), c.path) == c


@pytest.mark.parametrize("dam,words", [
    ({"depth_upstream": 1.0, "level_upstream": 1.0},
     ["[dam_break] depth_upstream = 1.0, level_upstream = 1.0", "one of the two"]),
    ({"depth_upstream": 1.0, "depth_downstream": 0.1, "level_downstream": 0.5},
     ["[dam_break] depth_downstream = 0.1, level_downstream = 0.5", "one of the two"]),
    ({}, ["[dam_break] depth_upstream / level_upstream", "missing"]),
    ({"depth_downstream": 0.5}, ["[dam_break] depth_upstream / level_upstream", "missing"]),
    ({"level_upstream": "high"}, ["[dam_break] level_upstream = 'high'", "finite number"]),
])
def test_a_pair_given_twice_or_not_at_all_is_refused(dam, words):
    with pytest.raises(config.CaseError) as e:
        case(path="/some/where/bad.toml", **dam)
    msg = str(e.value)
    assert msg.startswith("/some/where/bad.toml: "), msg
    for w in words:
        assert w in msg, msg


def test_a_level_below_a_flat_bed_is_refused():
    with pytest.raises(config.CaseError, match=r"bad.toml: \[dam_break\] level_upstream = -1.0.*"
                                               r"no water"):
        case(bed=False, path="bad.toml", level_upstream=-1.0)
    case(level_upstream=0.5)                 # over the rising bed: water on [0, 5) m


def test_a_file_with_both_keys_names_the_file(tmp_path):
    p = tmp_path / "both.toml"
    p.write_text((config.Path(__file__).parents[2] / "cases" / "runup_1d.toml").read_text()
                 .replace("depth_upstream = 0.25", "depth_upstream = 0.25\nlevel_upstream = 0.25"))
    with pytest.raises(config.CaseError, match=r"both.toml: \[dam_break\] depth_upstream = 0.25, "
                                               r"level_upstream = 0.25"):
        config.load(p)
