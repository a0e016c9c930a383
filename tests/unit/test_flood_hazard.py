"""The flood map's hazard classes: the AIDR 2017 combined hazard curves H1 .. H6 and the FD2320
hazard rating and its classes, at their thresholds; the map keeps the highest class reached at
each step (not the class of the separate maxima of depth and speed); a checkpoint without the
hazard layers restarts them empty."""
import types

import numpy as np
import pytest

from parsw import config
from parsw.flood_grid import AIDR_LIMITS, MAXIMA, aidr_class, fd2320_class, fd2320_rating
from parsw.floodmap import FloodMap


@pytest.mark.parametrize("k, d, v", [
    # each class's depth, speed and depth x speed limits, on the limit (inclusive) and beyond
    (1, 0.3, 0.0), (2, 0.3 + 1e-9, 0.0), (1, 0.0, 2.0), (5, 0.0, 2.0 + 1e-9),
    (1, 0.15, 2.0), (2, 0.2, 1.6), (2, 0.5, 0.0), (3, 0.5 + 1e-9, 0.0), (2, 0.4, 1.25),
    (3, 1.2, 0.5), (4, 1.2 + 1e-9, 0.0), (4, 1.2, 0.5 + 1e-9), (4, 2.0, 0.5),
    (5, 2.0 + 1e-9, 0.0), (5, 2.0, 0.5 + 1e-9), (5, 4.0, 0.0), (6, 4.0 + 1e-9, 0.0),
    (5, 1.0, 4.0), (6, 1.0, 4.0 + 1e-9), (6, 1.5, 3.0),
])
def test_aidr_classes_at_their_thresholds(k, d, v):
    assert aidr_class(d, v) == k


def test_aidr_limits_are_the_handbooks_table():
    # Handbook 7, Guideline 7-3, Table 6.7.4: (depth, speed, depth x speed) limits of H1 .. H5
    assert AIDR_LIMITS == ((0.3, 2.0, 0.3), (0.5, 2.0, 0.6), (1.2, 2.0, 0.6), (2.0, 2.0, 1.0),
                           (4.0, 4.0, 4.0))
    d, v = np.meshgrid(np.linspace(0, 5, 101), np.linspace(0, 5, 101))
    c = aidr_class(d, v)
    assert c.shape == d.shape and set(np.unique(c)) == {1.0, 2.0, 3.0, 4.0, 5.0, 6.0}
    # the class never falls as the depth or the speed grows
    assert np.all(np.diff(c, axis=0) >= 0) and np.all(np.diff(c, axis=1) >= 0)


def test_fd2320_rating_and_classes_at_their_thresholds():
    # HR = d (v + 0.5) + DF, DF = 0.5 beyond 0.25 m
    assert fd2320_rating(0.25, 1.0) == pytest.approx(0.375)
    assert fd2320_rating(0.25 + 1e-9, 1.0) == pytest.approx(0.875)
    assert fd2320_rating(1.0, 2.0) == pytest.approx(3.0)
    hr = np.array([0.0, 0.75 - 1e-9, 0.75, 1.25, 1.25 + 1e-9, 2.0, 2.0 + 1e-9, np.nan])
    assert np.array_equal(fd2320_class(hr), [1, 1, 2, 2, 3, 3, 4, np.nan], equal_nan=True)


def still_basin(tmp_path):
    case = tmp_path / "c.toml"
    case.write_text('[case]\ndim = 2\nscene = "lake"\n[domain]\nx = [0.0, 4.0]\ny = [0.0, 4.0]\n'
                    'y_sides = "wall"\n[lake]\neta = 0.5\n[particles]\nspacing = 0.5\n'
                    '[run]\nt_end = 0.2\n[output]\nflood_cell = 0.5\n')
    return config.load(case)


def particle(x, y, depth, speed):
    """One particle of a 0.5 m lattice at (x, y) moving along x."""
    a = lambda v: np.array([float(v)])          # noqa: E731
    return types.SimpleNamespace(n=1, x=a(x), y=a(y), depth=a(depth), vx=a(speed), vy=a(0.0),
                                 volume=a(0.25 * depth), hsml=a(0.6))


def test_the_map_keeps_the_highest_class_reached_not_the_class_of_the_maxima(tmp_path):
    fm = FloodMap(still_basin(tmp_path))
    # deep and slow (H3; HR 1.1), then shallow and fast (H2; HR 1.22, moderate); the separate
    # maxima (1.9 m/s at 1 m: 1.9 m^2/s) would be H5, and their HR 2.9 extreme
    fm.update(particle(2.1, 2.1, 1.0, 0.1), t=0.0, dt=0.1)
    fm.update(particle(2.1, 2.1, 0.3, 1.9), t=0.1, dt=0.1)
    m = fm.own_maps()
    i, j = 4, 4                                   # the cell holding the particle
    assert m["max_depth"][i, j] == 1.0 and m["max_speed"][i, j] == 1.9
    assert m["hazard_aidr"][i, j] == 3.0
    assert m["hazard_rating"][i, j] == pytest.approx(1.22)
    assert m["hazard_rating_class"][i, j] == 2.0
    assert np.isnan(m["hazard_aidr"][0, 0]) and np.isnan(m["hazard_rating_class"][0, 0])


def test_a_checkpoint_without_the_hazard_layers_starts_them_empty(tmp_path):
    c = still_basin(tmp_path)
    fm = FloodMap(c)
    fm.update(particle(2.1, 2.1, 1.0, 0.1), t=0.0, dt=0.1)
    kept = fm.state()
    assert set(kept) == set(MAXIMA) | {"wet_duration"}          # the derived class is not kept
    old = {k: v for k, v in kept.items() if not k.startswith("hazard_")}
    again = FloodMap(c)
    again.restore(lambda name, a, b: old[name][a:b] if name in old else None)
    m = again.own_maps()
    assert m["max_depth"][4, 4] == 1.0
    assert np.all(np.isnan(m["hazard_aidr"])) and np.all(np.isnan(m["hazard_rating"]))
    again.update(particle(2.1, 2.1, 0.3, 1.9), t=0.1, dt=0.1)   # they start from the restart
    m = again.own_maps()
    assert m["hazard_aidr"][4, 4] == 2.0 and m["hazard_rating_class"][4, 4] == 2.0
    full = FloodMap(c)
    full.restore(lambda name, a, b: kept[name][a:b])            # a checkpoint with them
    assert full.own_maps()["hazard_aidr"][4, 4] == 3.0
