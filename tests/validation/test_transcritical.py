"""A hydraulic jump held in place: SWASHES' transcritical flow over a bump with a shock (type 1,
domain 1, choice 3: q = 0.18 m^2/s in, h = 0.33 m out) reaches its steady state under the hybrid
momentum form (parsw/forms.py), which is the eta-gradient form at rest and Vila's conservative
form in the moving water and at the jump: the pool upstream at the depth set by the critical
flow at the crest, the jump within two spacings of SWASHES' position."""
import numpy as np
import pytest

from parsw import config
from parsw.simulation import Simulation
from tests.validation.test_boundaries import _swashes_steady

Q = 0.18


def jump_case(form, t_end, spacing=0.1):
    raw = {"case": {"dim": 1, "scene": "lake", "name": "jump"},
           "domain": {"x": [0.0, 25.0], "x_lo": "inflow", "x_hi": "outflow"},
           "boundary": {"x_lo": {"discharge": Q}, "x_hi": {"stage": 0.33}},
           "lake": {"eta": 0.33},
           "bed": {"shapes": [{"type": "cap", "center": 10.0, "radius": 2.0, "height": 0.2}]},
           "particles": {"spacing": spacing}, "numerics": {"momentum": form},
           "run": {"t_end": t_end}}
    return config.from_dict(raw, "/tmp/jump.toml")


def _jump_at(x, h, lo=10.5, hi=20.0, level=0.22):
    """Where the depth first rises through `level` downstream of the crest."""
    o = np.argsort(x)
    x, h = x[o], h[o]
    sel = (x > lo) & (x < hi)
    xs, hs = x[sel], h[sel]
    k = np.nonzero((hs[:-1] < level) & (hs[1:] >= level))[0]
    assert k.size, "no jump"
    return xs[k[0]] + (level - hs[k[0]]) / (hs[k[0] + 1] - hs[k[0]]) * (xs[k[0] + 1] - xs[k[0]])


@pytest.mark.slow      # 1,700 steps a minute of model time: ~15 s
def test_the_hybrid_form_holds_the_hydraulic_jump_over_a_bump():
    xr, hr, ur, topo = _swashes_steady(1, 1, 1, 3, 1000)
    sim = Simulation(jump_case("hybrid", 120.0)).run()
    p = sim.state
    pool = np.median(p.depth[(p.x > 2.0) & (p.x < 7.0)])
    assert pool == pytest.approx(np.interp(5.0, xr, hr), rel=3e-3)     # measured 0.15 %
    assert abs(_jump_at(p.x, p.depth) - _jump_at(xr, hr)) < 2 * 0.1     # measured 0.02 m
    inside = (p.x > 1.0) & (p.x < 24.0)
    ref = np.interp(p.x[inside], xr, hr)
    assert np.sum(np.abs(p.depth[inside] - ref)) / np.sum(ref) < 0.01   # measured 0.43 %
    q = p.depth[inside] * p.vx[inside]
    assert np.mean(np.abs(q - Q)) / Q < 0.02                            # measured 1.2 %
    assert abs(sim.volume_ledger()["balance"]) < 1e-12
