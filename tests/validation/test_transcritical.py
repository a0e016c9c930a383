"""Transcritical flows over SWASHES' bump (type 1, domain 1) reach their steady states with the
default momentum form for a lake over a bed (hybrid: eta_mean, exactly still at rest, with
Vila's conservative form where the sensor sees the jump): choice 2 (no shock: q = 1.53 m^2/s in, supercritical
out) and choice 3 (a hydraulic jump: q = 0.18 m^2/s in, h = 0.33 m out), depth L1 below 0.5 %
and discharge L1 below 1 % (over the particles, 1 m from the sides), the jump within two
spacings of SWASHES'. Choice 1 (subcritical) is tests/validation/test_boundaries.py's bump.
The eta-gradient form drains choice 3's pool (0.33 - 0.38 m against 0.414 m) and its step
collapses at t = 110 s; eta_mean alone holds this jump too (depth L1 0.45 %), not the stronger
jumps and bores of MacDonald's channels (tests/validation/test_macdonald.py)."""
import numpy as np
import pytest

from parsw import config
from parsw.simulation import Simulation
from tests.validation.test_boundaries import _swashes_steady

SPACING = 0.1


def bump_case(q, stage, t_end, form=None):
    raw = {"case": {"dim": 1, "scene": "lake", "name": "bump"},
           "domain": {"x": [0.0, 25.0], "x_lo": "inflow", "x_hi": "outflow"},
           "boundary": {"x_lo": {"discharge": q}, "x_hi": {"stage": stage}},
           "lake": {"eta": stage},
           "bed": {"shapes": [{"type": "cap", "center": 10.0, "radius": 2.0, "height": 0.2}]},
           "particles": {"spacing": SPACING}, "run": {"t_end": t_end}}
    if form:
        raw["numerics"] = {"momentum": form}
    return config.from_dict(raw, "/tmp/bump.toml")


def _jump_at(x, h, lo=10.5, hi=20.0, level=0.22):
    """Where the depth first rises through `level` downstream of the crest."""
    o = np.argsort(x)
    x, h = x[o], h[o]
    sel = (x > lo) & (x < hi)
    xs, hs = x[sel], h[sel]
    k = np.nonzero((hs[:-1] < level) & (hs[1:] >= level))[0]
    assert k.size, "no jump"
    return xs[k[0]] + (level - hs[k[0]]) / (hs[k[0] + 1] - hs[k[0]]) * (xs[k[0] + 1] - xs[k[0]])


def _errors(sim, xr, hr, q):
    p = sim.state
    inside = (p.x > 1.0) & (p.x < 24.0)
    ref = np.interp(p.x[inside], xr, hr)
    l1h = np.sum(np.abs(p.depth[inside] - ref)) / np.sum(ref)
    l1q = np.mean(np.abs(p.depth[inside] * p.vx[inside] - q)) / q
    return l1h, l1q


@pytest.mark.slow      # ~15 s
def test_the_default_form_holds_the_hydraulic_jump_over_a_bump():
    xr, hr, ur, topo = _swashes_steady(1, 1, 1, 3, 1000)
    case = bump_case(0.18, 0.33, 160.0)
    assert case.numerics.momentum == "hybrid"
    sim = Simulation(case).run()
    l1h, l1q = _errors(sim, xr, hr, 0.18)
    assert l1h < 0.005, l1h
    assert l1q < 0.01, l1q
    p = sim.state
    assert abs(_jump_at(p.x, p.depth) - _jump_at(xr, hr)) < 2 * SPACING
    pool = np.median(p.depth[(p.x > 2.0) & (p.x < 7.0)])
    assert pool == pytest.approx(np.interp(5.0, xr, hr), rel=2e-3)
    assert abs(sim.volume_ledger()["balance"]) < 1e-12


@pytest.mark.slow      # ~10 s
def test_the_default_form_reaches_the_transcritical_flow_without_a_shock():
    xr, hr, ur, topo = _swashes_steady(1, 1, 1, 2, 1000)
    sim = Simulation(bump_case(1.53, 0.66, 80.0)).run()     # the stage holds while subcritical
    l1h, l1q = _errors(sim, xr, hr, 1.53)
    assert l1h < 0.005, l1h
    assert l1q < 0.01, l1q


@pytest.mark.slow      # ~15 s
def test_the_eta_mean_form_alone_holds_the_bumps_jump_too():
    xr, hr, ur, topo = _swashes_steady(1, 1, 1, 3, 1000)
    sim = Simulation(bump_case(0.18, 0.33, 120.0, form="eta_mean")).run()
    p = sim.state
    pool = np.median(p.depth[(p.x > 2.0) & (p.x < 7.0)])
    assert pool == pytest.approx(np.interp(5.0, xr, hr), rel=3e-3)
    assert abs(_jump_at(p.x, p.depth) - _jump_at(xr, hr)) < 2 * SPACING
    l1h, l1q = _errors(sim, xr, hr, 0.18)
    assert l1h < 0.01 and l1q < 0.02, (l1h, l1q)
