"""Interior obstacles (parsw/obstacles.py): point-in-polygon, mirror images across edges of any
direction, pushing particles out, the reflection of vectors and tensors in the ghost plan, and
the case checks."""
import numpy as np
import pytest

from parsw import config
from parsw.config import CaseError
from parsw.images import Mirror
from parsw.obstacles import Obstacles
from parsw.parallel.halo import GhostPlan
from tests.conftest import CASES

SQUARE = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]


def rotated_square(angle, size=1.0, center=(0.0, 0.0)):
    c, s = np.cos(angle), np.sin(angle)
    return [[center[0] + size * (c * a - s * b), center[1] + size * (s * a + c * b)]
            for a, b in ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5))]


def test_inside_for_convex_concave_and_either_orientation():
    ell = [[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]]          # an L: concave corner
    ob = Obstacles({"sq": SQUARE[::-1], "ell": [[x + 5, y] for x, y in ell]})
    x = np.array([0.5, 1.5, 5.5, 6.5, 6.5, 5.5, -0.1])
    y = np.array([0.5, 0.5, 1.5, 1.5, 0.5, 0.5, 0.5])
    assert ob.inside(x, y).tolist() == [True, False, True, False, True, True, False]


def test_images_mirror_across_a_rotated_edge_and_land_inside():
    poly = rotated_square(0.4, size=2.0)
    ob = Obstacles({"b": poly})
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-3, 3, 4000), rng.uniform(-3, 3, 4000)
    outside = ~ob.inside(x, y)
    x, y = x[outside], y[outside]
    width = 0.5
    for (ax, ay, nx, ny), src in ob.image_groups(x, y, width):
        d = (x[src] - ax) * nx + (y[src] - ay) * ny
        assert np.all((d > 0) & (d < width))
        ix, iy = x[src] - 2 * d * nx, y[src] - 2 * d * ny
        assert np.all(ob.inside(ix, iy))
        # the mirror: same distance to the edge line, on the other side, same foot point
        assert np.allclose((ix - ax) * nx + (iy - ay) * ny, -d)
        assert np.allclose((ix + x[src]) / 2 * nx + (iy + y[src]) / 2 * ny, ax * nx + ay * ny)


def test_push_out_moves_inside_and_too_close_points_to_the_gap():
    ob = Obstacles({"sq": SQUARE})
    x = np.array([0.5, 0.9, 1.01, 1.2, 5.0])
    y = np.array([0.1, 0.5, 0.5, 0.5, -0.001])
    vx = np.array([0.0, 1.0, -1.0, -1.0, 0.0])
    vy = np.array([1.0, 0.0, 0.0, 0.0, 0.0])
    moved = ob.push_out(x, y, vx, vy, 0.05)
    assert moved == 3                    # the two inside, the one 0.01 off the right edge
    assert y[0] == pytest.approx(-0.2) and vy[0] == -1.0        # reflected about y = -0.05
    assert x[1] == pytest.approx(1.2) and vx[1] == 1.0           # about x = 1.05
    assert x[2] == pytest.approx(1.09) and vx[2] == 1.0
    assert x[3] == 1.2 and vx[3] == -1.0 and x[4] == 5.0 and y[4] == -0.001   # untouched
    assert not ob.inside(x, y).any()


def test_ghost_plan_reflects_vectors_and_tensors_across_a_line():
    n = np.array([np.cos(0.7), np.sin(0.7)])
    plan = GhostPlan(None, np.empty(0, int), np.empty(0, int), 1, 0, 0, None, None)
    plan.images.append((Mirror((1.0, 2.0, n[0], n[1])), np.array([0])))
    p = np.array([1.5, 2.5])
    v = np.array([0.3, -1.1])
    m = np.array([[2.0, 0.5], [0.5, 0.625]])                    # a stretched metric, det 1.
    t = np.array([[1.0, 2.0], [3.0, 4.0]])
    xl, yl, vx, vy, ml, tl = plan.gather((p[:1], "px"), (p[1:], "py"), (v[:1], "vx"), (v[1:], "vy"),
                                         (np.array([[m[0, 0], m[0, 1], m[1, 1]]]), "m"),
                                         (t.reshape(1, 4), "t"))
    r = np.eye(2) - 2 * np.outer(n, n)
    a = np.array([1.0, 2.0])
    assert np.allclose([xl[1], yl[1]], a + r @ (p - a))
    assert np.allclose([vx[1], vy[1]], r @ v)
    rm = r @ m @ r
    assert np.allclose(ml[1], [rm[0, 0], rm[0, 1], rm[1, 1]])
    assert np.allclose(tl[1].reshape(2, 2), r @ t @ r)
    with pytest.raises(ValueError, match="both components"):
        plan.gather((v[:1], "vx"))


def test_case_checks_name_the_obstacle():
    raw = config.load(CASES / "building_2d.toml").as_dict()
    bad = {**raw, "obstacles": {"hut": [[0, 0], [1, 0]]}}
    with pytest.raises(CaseError, match=r"\[obstacles\] hut .*at least 3"):
        config.from_dict(bad, "x.toml")
    bad = {**raw, "obstacles": {"hut": [[0, 0], [1, 1], [2, 2]]}}
    with pytest.raises(CaseError, match="collinear"):
        config.from_dict(bad, "x.toml")
    one = config.load(CASES / "dambreak_1d.toml").as_dict()
    with pytest.raises(CaseError, match="2D case"):
        config.from_dict({**one, "obstacles": {"hut": SQUARE}}, "x.toml")


def test_no_lattice_particle_inside_a_building():
    from parsw.scenes import initial_particles
    case = config.load(CASES / "building_2d.toml").replace("dam_break", dam_x=12.0)
    p = initial_particles(case)
    ob = Obstacles(dict(case.obstacles))
    assert p.n > 0 and not ob.inside(p.x, p.y).any()
    assert p.n < (12.0 / 0.05) * (3.6 / 0.05)          # the building's nodes are dry
