"""Every image kind against every field kind, through the product's own path (GhostPlan.gather,
which the halo exchange and the physics use; the sampling images of the sides): a wall reverses
the normal component of a vector and the off-diagonals of a tensor and of a symmetric matrix,
a periodic shift moves positions only, an obstacle edge reflects all of them by R = I - 2 n n^T.
The expected values are written out here from the geometry (a + R (p - a), R v, R t R), apart
from parsw/images.py, so a wrong sign there fails one of these."""
import numpy as np
import pytest

from parsw import images
from parsw.boundaries import Periodic, Wall, sampling_images
from parsw.parallel.halo import GhostPlan

RNG = np.random.default_rng(26)
N = 7


def _fields():
    return dict(px=RNG.uniform(-3, 3, N), py=RNG.uniform(-3, 3, N), vx=RNG.normal(size=N),
                vy=RNG.normal(size=N), s=RNG.normal(size=N), t=RNG.normal(size=(N, 4)),
                m=RNG.normal(size=(N, 3)))


def _gathered(image, f):
    """The images of all N particles through a 1-rank GhostPlan holding one image group."""
    plan = GhostPlan(None, np.empty(0, int), np.empty(0, int), N, 0, 0, None, None)
    plan.images.append((image, np.arange(N)))
    out = plan.gather(*[(f[k], k) for k in ("px", "py", "vx", "vy", "s", "t", "m")])
    assert all(np.array_equal(o[:N], f[k]) for o, k in zip(out, f))    # the owned untouched
    return dict(zip(("px", "py", "vx", "vy", "s", "t", "m"), (o[N:] for o in out)))


def _reflection(r, a, f):
    """Expected images under the reflection p -> a + R (p - a)."""
    p = np.column_stack([f["px"], f["py"]])
    q = a + (p - a) @ r.T
    v = np.column_stack([f["vx"], f["vy"]]) @ r.T
    t = r @ f["t"].reshape(-1, 2, 2) @ r
    m = f["m"]
    ms = np.stack([np.stack([m[:, 0], m[:, 1]], -1), np.stack([m[:, 1], m[:, 2]], -1)], -2)
    ms = r @ ms @ r
    return dict(px=q[:, 0], py=q[:, 1], vx=v[:, 0], vy=v[:, 1], s=f["s"],
                t=t.reshape(-1, 4), m=np.column_stack([ms[:, 0, 0], ms[:, 0, 1], ms[:, 1, 1]]))


CASES = {
    "wall_x": (lambda: images.Wall(0, 1.25), np.diag([-1.0, 1.0]), np.array([1.25, 0.0])),
    "wall_y": (lambda: images.Wall(1, -0.5), np.diag([1.0, -1.0]), np.array([0.0, -0.5])),
}


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("kind", ["px", "py", "vx", "vy", "s", "t", "m"])
def test_a_wall_reflects_every_field_kind(name, kind):
    make, r, a = CASES[name]
    f = _fields()
    got = _gathered(make(), f)[kind]
    want = _reflection(r, a, f)[kind]
    assert np.allclose(got, want, rtol=0, atol=1e-12), (name, kind)


@pytest.mark.parametrize("kind", ["px", "py", "vx", "vy", "s", "t", "m"])
def test_an_obstacle_edge_reflects_every_field_kind(kind):
    angle = 0.7
    n = np.array([np.cos(angle), np.sin(angle)])
    a = np.array([1.0, 2.0])
    f = _fields()
    got = _gathered(images.Mirror((a[0], a[1], n[0], n[1])), f)[kind]
    want = _reflection(np.eye(2) - 2.0 * np.outer(n, n), a, f)[kind]
    assert np.allclose(got, want, rtol=0, atol=1e-12), kind


@pytest.mark.parametrize("axis", [0, 1])
@pytest.mark.parametrize("kind", ["px", "py", "vx", "vy", "s", "t", "m"])
def test_a_periodic_shift_moves_positions_only(axis, kind):
    f = _fields()
    got = _gathered(images.Shift(axis, -4.0), f)[kind]
    want = f[kind] - 4.0 if kind == ("px", "py")[axis] else f[kind]
    assert np.array_equal(got, want), (axis, kind)


def test_the_sides_give_their_images():
    """A Wall side's image is the wall reflection at its coordinate, a Periodic side's the shift
    to its partner (the low side forward, the high one back)."""
    f = _fields()
    for side, r, a in ((Wall(0, 1, 3.0), np.diag([-1.0, 1.0]), np.array([3.0, 0.0])),
                       (Wall(1, 0, -2.0), np.diag([1.0, -1.0]), np.array([0.0, -2.0]))):
        got, want = _gathered(side.image(), f), _reflection(r, a, f)
        for k in f:
            assert np.allclose(got[k], want[k], rtol=0, atol=1e-12), (side.axis, k)
    for end, shift in ((0, 10.0), (1, -10.0)):
        got = _gathered(Periodic(0, end, 0.0, 10.0).image(), f)
        assert np.array_equal(got["px"], f["px"] + shift) and np.array_equal(got["vx"], f["vx"])


def test_a_line_image_needs_both_components():
    plan = GhostPlan(None, np.empty(0, int), np.empty(0, int), 1, 0, 0, None, None)
    plan.images.append((images.Mirror((0.0, 0.0, 1.0, 0.0)), np.array([0])))
    with pytest.raises(ValueError, match="both components"):
        plan.gather((np.ones(1), "vx"))
    with pytest.raises(ValueError, match="columns"):
        plan.gather((np.ones((1, 3)), "t"))


def test_sampling_images_transform_velocity_signs_and_kernels():
    """Point sampling's images by a wall corner: positions mirrored, the velocity signs and the
    inverse metric's off-diagonal reversed once per wall (twice at the corner: restored)."""
    from parsw import config
    from tests.conftest import CASES as CASE_DIR
    case = config.load(CASE_DIR / "building_2d.toml")       # walls on all four sides
    (x0, x1), (y0, y1) = case.domain.x, case.domain.y
    assert {case.domain.x_lo, case.domain.y_lo} == {"wall"}
    x, y = np.array([x0 + 0.1]), np.array([y0 + 0.2])
    minv = np.array([[2.0, 0.3, 0.5]])
    idx, ix, iy, sx, sy, mi = sampling_images(case, [np.arange(1), x, y, np.ones(1), np.ones(1),
                                                     minv], 1.0)
    assert np.array_equal(idx, [0, 0, 0, 0])
    assert np.allclose(ix, [x0 + 0.1, x0 - 0.1, x0 + 0.1, x0 - 0.1])
    assert np.allclose(iy, [y0 + 0.2, y0 + 0.2, y0 - 0.2, y0 - 0.2])
    assert np.array_equal(sx, [1, -1, 1, -1]) and np.array_equal(sy, [1, 1, -1, -1])
    assert np.array_equal(mi[:, 1], 0.3 * sx * sy) and np.array_equal(mi[:, 0], [2.0] * 4)


MUTATIONS = [   # (what goes wrong, text in parsw/images.py, its mutant)
    ("a wall keeps the normal velocity", "(None if u is None else -u), v",
     "(None if u is None else u), v"),
    ("a y wall keeps the normal velocity", "return u, (None if v is None else -v)",
     "return u, (None if v is None else v)"),
    ("a wall keeps t's yx", "        out[:, 2] = -t[:, 2]\n", ""),
    ("a wall keeps t's xy", "        out[:, 1] = -t[:, 1]\n", ""),
    ("a wall keeps m's xy", "        out[:, 1] = -m[:, 1]\n", ""),
    ("a wall image on the wrong side", "2.0 * self.at - x", "2.0 * self.at + x"),
    ("an edge reflects vectors about its point", "mirror((0.0, 0.0, self.line[2], self.line[3]), u, v)",
     "mirror(self.line, u, v)"),
    ("an edge's tensor as R t", "(r @ t.reshape(-1, 2, 2) @ r)", "(r @ t.reshape(-1, 2, 2))"),
    ("a shift the wrong way", "(None if x is None else x + self.offset)",
     "(None if x is None else x - self.offset)"),
]


@pytest.mark.parametrize("what, old, new", MUTATIONS, ids=[m[0] for m in MUTATIONS])
def test_a_wrong_sign_in_the_product_fails_these_checks(what, old, new):
    """The product module's source with one sign wrong, loaded as a module: the checks above
    (run against its classes) must fail."""
    import types
    src = open(images.__file__).read()
    assert src.count(old) >= 1, f"the mutation no longer matches parsw/images.py: {old!r}"
    mutant = types.ModuleType("images_mutant")
    exec(compile(src.replace(old, new, 1), "images_mutant", "exec"), mutant.__dict__)
    f = _fields()
    n = np.array([np.cos(0.7), np.sin(0.7)])
    checks = [(mutant.Wall(0, 1.25), np.diag([-1.0, 1.0]), np.array([1.25, 0.0])),
              (mutant.Wall(1, -0.5), np.diag([1.0, -1.0]), np.array([0.0, -0.5])),
              (mutant.Mirror((1.0, 2.0, n[0], n[1])), np.eye(2) - 2.0 * np.outer(n, n),
               np.array([1.0, 2.0]))]
    wrong = []
    for image, r, a in checks:
        got, want = _gathered(image, f), _reflection(r, a, f)
        wrong += [k for k in f if not np.allclose(got[k], want[k], rtol=0, atol=1e-12)]
    got = _gathered(mutant.Shift(0, -4.0), f)
    wrong += [k for k in f if not np.array_equal(got[k], f[k] - 4.0 if k == "px" else f[k])]
    assert wrong, f"{what}: not caught"
