"""The hybrid momentum form (parsw/forms.py "hybrid"): theta = 0 gives the eta_mean form
exactly, theta = 1 Vila's form exactly, the active mask of accel_vila leaves the other
particles' pairs out, and the sensor is 0 at rest and in smooth flow, fast or slow, and 1 at a
bore."""
import numpy as np
import pytest

from parsw import config
from parsw.forms import FORMS, Local
from parsw.kernels.momentum import accel_eta_mean, accel_vila, renormalise
from parsw.physics import ShallowWater

from .lattice import cells, jittered, sph, support
from .test_momentum import G, solve


def _setup(dim=2):
    x, y, vol, h0 = jittered(dim, n_side=9, depth=lambda x, y: 1.0 + 0.1 * x - 0.05 * y)
    n = x.size
    d, l, a = solve(x, y, vol, 1.3 * h0 ** (1.0 / dim), dim, 1)
    rng = np.random.default_rng(3)
    vx, vy = rng.normal(0, 0.3, n), (rng.normal(0, 0.3, n) if dim == 2 else np.zeros(n))
    grid = cells(x, y, 4.0)
    sup, num = support(l), sph(1, dim, G, (1.0, 1.0, 0.01))
    b = np.empty((n, 4))
    renormalise(x, y, vx, vy, vol, d, sup, grid, num, n, False, b, np.empty((0, 4)))
    eta = d + 0.05 * x
    return x, y, vx, vy, vol, d, a, eta, b, grid, sup, num, n


def _hybrid(theta, s):
    x, y, vx, vy, vol, d, a, eta, b, grid, sup, num, n = s
    loc = Local(x, y, vx, vy, vol, d, a, eta, b, None, None, theta)
    ax, ay, rate = np.empty(n), np.empty(n), np.empty(n)
    FORMS["hybrid"].sweep(loc, b, np.ones(n), sup, grid, num, n, ax, ay, rate)
    return ax, ay, rate


@pytest.mark.parametrize("dim", [1, 2])
def test_theta_zero_is_the_eta_mean_form_and_one_is_vilas(dim):
    s = _setup(dim)
    x, y, vx, vy, vol, d, a, eta, b, grid, sup, num, n = s
    ex, ey, er = np.empty(n), np.empty(n), np.empty(n)
    accel_eta_mean(x, y, vx, vy, vol, d, eta, b, np.ones(n), sup, grid, num, n, ex, ey, er)
    vxa, vya = np.empty(n), np.empty(n)
    accel_vila(x, y, vx, vy, vol, d, b, np.ones(n), sup, grid, num, n, np.ones(n, np.bool_),
               vxa, vya, np.empty(n))
    hx, hy, hr = _hybrid(np.zeros(n), s)
    assert np.array_equal(hx, ex) and np.array_equal(hy, ey) and np.array_equal(hr, er)
    hx, hy, hr = _hybrid(np.ones(n), s)
    assert np.allclose(hx, vxa, rtol=1e-13, atol=1e-13) and np.allclose(hy, vya, atol=1e-13)
    assert np.array_equal(hr, er)          # the continuity rate is the eta sweep's throughout
    theta = np.linspace(0.0, 1.0, n)
    hx, _, _ = _hybrid(theta, s)
    assert np.allclose(hx, (1 - theta) * ex + theta * vxa, atol=1e-13)


def test_the_active_mask_computes_only_the_active_particles_pairs():
    x, y, vx, vy, vol, d, a, eta, b, grid, sup, num, n = _setup(2)
    full_x, full_y = np.empty(n), np.empty(n)
    accel_vila(x, y, vx, vy, vol, d, b, np.ones(n), sup, grid, num, n, np.ones(n, np.bool_),
               full_x, full_y, np.empty(n))
    active = np.zeros(n, np.bool_)
    active[::7] = True
    mx, my = np.empty(n), np.empty(n)
    pairs = accel_vila(x, y, vx, vy, vol, d, b, np.ones(n), sup, grid, num, n, active, mx, my,
                       np.empty(n))
    assert np.allclose(mx[active], full_x[active], atol=1e-13)
    assert np.allclose(my[active], full_y[active], atol=1e-13)
    assert np.all(mx[~active] == 0.0) and np.all(my[~active] == 0.0)
    all_pairs = accel_vila(x, y, vx, vy, vol, d, b, np.ones(n), sup, grid, num, n,
                           np.ones(n, np.bool_), mx, my, np.empty(n))
    assert 0 < pairs < all_pairs


class _P:
    def __init__(self, depth, vx, hsml):
        self.depth, self.vx, self.vy, self.hsml, self.n = depth, vx, np.zeros_like(vx), hsml, vx.size


def test_the_sensor_is_zero_at_rest_and_in_smooth_flow_and_one_at_a_bore():
    raw = {"case": {"dim": 1, "scene": "lake"}, "domain": {"x": [0.0, 10.0]}, "lake": {"eta": 1.0},
           "bed": {"shapes": [{"type": "cap", "center": 5.0, "radius": 2.0, "height": 0.2}]},
           "particles": {"spacing": 0.1}, "numerics": {"momentum": "hybrid"}, "run": {"t_end": 1.0}}
    case = config.from_dict(raw, "/tmp/hybrid.toml")
    ph = ShallowWater.__new__(ShallowWater)
    ph.case, ph.g = case, 9.81
    h = np.full(4, 1.0)
    l = np.full(4, 0.13)
    c = np.sqrt(9.81)
    theta = ph.shock(_P(h, np.zeros(4), l), np.zeros(4))
    assert np.array_equal(theta, np.zeros(4))                  # at rest: exactly 0
    # a slow smooth wave (Fr 0.01, compression l / L c with L = 100 l): still 0
    assert ph.shock(_P(h, np.full(4, 0.01 * c), l), np.full(4, c / (100 * 0.13)))[0] == 0.0
    # a fast flow decelerating smoothly (Fr 2, over L = 10 l: a channel's transition): 0
    assert ph.shock(_P(h, np.full(4, 2.0 * c), l), np.full(4, c / (10 * 0.13)))[0] == 0.0
    # a bore closing at c over 1.5 l: 1; at 0.35 c over l: half way
    assert ph.shock(_P(h, np.zeros(4), l), np.full(4, c / (1.5 * 0.13)))[0] == 1.0
    assert ph.shock(_P(h, np.zeros(4), l), np.full(4, 0.35 * c / 0.13))[0] == \
        pytest.approx(0.5)


def test_a_shock_ramp_that_does_not_rise_is_refused():
    raw = {"case": {"dim": 1, "scene": "lake"}, "domain": {"x": [0.0, 10.0]}, "lake": {"eta": 1.0},
           "particles": {"spacing": 0.1}, "run": {"t_end": 1.0},
           "numerics": {"momentum": "hybrid", "shock_onset": 0.5, "shock_full": 0.2}}
    with pytest.raises(config.CaseError, match="shock_full"):
        config.from_dict(raw, "/tmp/hybrid.toml")
