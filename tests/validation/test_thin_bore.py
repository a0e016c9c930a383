"""Bores over thin water (Stoker's wet-bed dam break at small downstream/upstream depth ratios)
at the speed of their jump conditions with the shipped settings of a 2D dam break (Vila's form,
the elliptic kernel, redistribution every 20 steps). The cause of the late bores was the
redistribution's MLS remap, which is not conservative across a bore: with the remap's
conservative blend turned off the same bore runs 4-8 % late (the evidence kept as a test)."""
import numpy as np
import pytest

from parsw import config
from parsw.analytic import stoker_state
from parsw.simulation import Simulation

H0, DAM, T = 0.4, 8.0, 4.0


def bore(ratio, spacing=0.1, **sets):
    raw = {"case": {"dim": 2, "scene": "dam_break"},
           "domain": {"x": [0.0, 20.0], "y": [0.0, 1.0], "y_sides": "periodic"},
           "dam_break": {"dam_x": DAM, "depth_upstream": H0, "depth_downstream": ratio * H0},
           "particles": {"spacing": spacing}, "run": {"t_end": T}}
    for k, v in sets.items():
        s, n = k.split(".")
        raw.setdefault(s, {})[n] = v
    sim = Simulation(config.from_dict(raw, "/tmp/bore.toml")).run()
    p = sim.state
    hm, um, speed = stoker_state(H0, ratio * H0)
    edges = np.arange(DAM, 20.0, spacing)
    cen = 0.5 * (edges[1:] + edges[:-1])
    idx = np.digitize(p.x, edges) - 1
    hb = np.array([p.depth[idx == i].mean() if np.any(idx == i) else np.nan
                   for i in range(cen.size)])
    ok = ~np.isnan(hb)
    cen, hb = cen[ok], hb[ok]
    level = 0.5 * (hm + ratio * H0)
    k = np.nonzero((hb[:-1] >= level) & (hb[1:] < level))[0][-1]
    at = cen[k] + (level - hb[k]) / (hb[k + 1] - hb[k]) * (cen[k + 1] - cen[k])
    plateau = (cen > DAM + (um - np.sqrt(9.81 * hm)) * T) & (cen < DAM + um * T)
    return (at - DAM) / (speed * T) - 1.0, np.median(hb[plateau]) / hm - 1.0


@pytest.mark.parametrize("ratio", [0.01, 0.05])
def test_a_bore_over_thin_water_runs_at_its_speed(ratio):
    late, deep = bore(ratio)
    assert abs(late) < 0.025, late
    assert abs(deep) < 0.04, deep


def test_without_the_conservative_blend_the_remap_makes_it_late():
    late, deep = bore(0.01, **{"redistribution.bore_onset": 100.0,
                               "redistribution.bore_full": 101.0})
    assert late < -0.05 and deep > 0.1, (late, deep)
