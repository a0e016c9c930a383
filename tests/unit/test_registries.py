"""The registries are the one list of what exists: every scene module and momentum form is offered
by the case schema, the scene sections are the scenes' own, and the shorthand keys resolve as
documented. Boundary sides do what their kind says."""
from types import SimpleNamespace

import numpy as np
import pytest

from parsw import config
from parsw.boundaries import Boundaries, Open, Periodic, Wall
from parsw.forms import FORMS
from parsw.parallel.ghosts import GhostLayer
from parsw.particles import FIELDS, Particles
from parsw.scenes import SCENES
from tests.conftest import CASES


def test_every_scene_module_is_a_case_section_and_choice(tmp_path):
    import pkgutil
    import parsw.scenes
    modules = {m.name for m in pkgutil.iter_modules(parsw.scenes.__path__)}
    assert modules == set(SCENES) == set(config.SCENE_SECTIONS)
    for name, scene in SCENES.items():
        assert config.SCHEMA[name] is scene.section
        assert config.SCHEMA["case"]["scene"][0](name)
    assert not config.SCHEMA["case"]["scene"][0]("no_such_scene")


def test_every_momentum_form_is_a_choice_and_says_how_it_balances():
    check = config.SCHEMA["numerics"]["momentum"][0]
    assert all(check(name) for name in FORMS) and not check("nope")
    assert FORMS["eta_gradient"].surface and not FORMS["eta_gradient"].residual_balance
    assert FORMS["variational"].residual_balance and FORMS["vila"].ghost_b


def test_dry_depth_is_a_shorthand_for_both_thresholds():
    case = config.load(CASES / "runup_1d.toml")
    assert case.particles.wet_depth == 0.0005 and case.friction.depth_floor == 0.0005
    both = case.replace("friction", dry_depth=0.002, depth_floor=None)
    assert both.friction.depth_floor == 0.002
    raw = case.as_dict()
    raw["particles"].pop("wet_depth")
    raw["friction"].update(dry_depth=0.004, depth_floor=0.001)
    c = config.from_dict(raw, "x.toml")
    assert c.particles.wet_depth == 0.004          # not set: from the shorthand
    assert c.friction.depth_floor == 0.001         # set itself: kept


def test_scene_defaults_apply_only_to_unset_keys():
    case = config.load(CASES / "dambreak_2d.toml")
    raw = case.as_dict()
    raw["numerics"]["kernel_shape"] = None
    raw["redistribution"]["every"] = None
    c = config.from_dict(raw, "x.toml")
    assert (c.numerics.kernel_shape, c.redistribution.every) == ("elliptic", 20)
    raw["redistribution"]["every"] = 5
    assert config.from_dict(raw, "x.toml").redistribution.every == 5
    one_d = config.load(CASES / "dambreak_1d.toml")
    assert (one_d.numerics.kernel_shape, one_d.redistribution.every) == ("circular", 0)


def _particles(x, y, vx, vy):
    n = len(x)
    d = {k: np.zeros(n, dtype=FIELDS[k][0]) for k in FIELDS}
    d.update(x=np.array(x, float), y=np.array(y, float), vx=np.array(vx, float),
             vy=np.array(vy, float))
    return Particles(**d)


def _groups(b, rank, size, width):
    """(axis, image kind) of the side images rank `rank` of `size` strips along x adds (the
    ghost layer's side policy, without MPI)."""
    dom = SimpleNamespace(boundaries=b, axis=0, rank=rank, active=np.arange(size))
    return [(a, type(img).__name__) for a, img, _ in GhostLayer(dom).image_groups(width)]


def test_walls_reflect_and_periodic_sides_wrap():
    b = Boundaries(Wall(0, 0, 0.0), Wall(0, 1, 10.0), Periodic(1, 0, 0.0, 4.0),
                   Periodic(1, 1, 0.0, 4.0), gap=0.25)
    p = _particles([-0.5, 0.1, 5.0, 10.2], [1.0, 4.5, -0.5, 2.0], [-1.0, -2.0, 0.0, 3.0], [0.0] * 4)
    b.confine(p)
    # about the line a gap inside the wall, normal velocity inwards
    assert np.allclose(p.x, [1.0, 0.4, 5.0, 9.3]) and np.allclose(p.vx, [1.0, 2.0, 0.0, -3.0])
    assert np.allclose(p.y, [1.0, 0.5, 3.5, 2.0])
    # images: x walls only on the strips that hold them, y sides on every strip, x first
    assert _groups(b, 0, 2, 1.0) == [(0, "Wall"), (1, "Shift"), (1, "Shift")]
    assert _groups(b, 1, 2, 1.0)[0] == (0, "Wall")
    ring = Boundaries(Periodic(0, 0, 0.0, 10.0), Periodic(0, 1, 0.0, 10.0))
    assert len(_groups(ring, 0, 1, 1.0)) == 2 and _groups(ring, 0, 2, 1.0) == []
    assert ring.x_period == (0.0, 10.0)


def test_open_sides_leave_particles_alone():
    b = Boundaries(Open(0, 0, 0.0), Open(0, 1, 1.0))
    p = _particles([-3.0, 4.0], [0.0, 0.0], [-1.0, 1.0], [0.0, 0.0])
    b.confine(p)
    assert np.array_equal(p.x, [-3.0, 4.0]) and _groups(b, 0, 1, 1.0) == []


@pytest.mark.parametrize("kind", ["wall", "periodic"])
def test_image_selection_of_a_side(kind):
    side = Wall(0, 1, 10.0) if kind == "wall" else Periodic(0, 1, 0.0, 10.0)
    image, select = side.image_group(1.0)
    x = np.array([8.5, 9.2, 9.99])
    assert list(select(x, np.zeros(3))) == [1, 2]
    ix, _ = image.positions(x, np.zeros(3))
    assert np.array_equal(ix, 20.0 - x if kind == "wall" else x - 10.0)


def test_the_default_momentum_is_the_balanced_form_for_a_lake_over_a_bed():
    lake = config.load(CASES / "lake_bump_1d.toml").as_dict()
    lake["numerics"]["momentum"] = None
    assert config.from_dict(lake, "x.toml").numerics.momentum == "hybrid"
    island = config.load(CASES / "conical_island.toml").as_dict()
    island["numerics"]["momentum"] = None     # a wave over a bed: its still basin kept still
    assert config.from_dict(island, "x.toml").numerics.momentum == "eta_gradient"
    runup = config.load(CASES / "runup_1d.toml")             # a dam break: no rest state
    assert runup.numerics.momentum == "variational"
    flat = config.load(CASES / "dambreak_1d.toml").as_dict()
    flat["numerics"]["momentum"] = None
    assert config.from_dict(flat, "x.toml").numerics.momentum == "variational"
