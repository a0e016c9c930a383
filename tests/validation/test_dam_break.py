"""Dam breaks against the analytic solutions (physics.md 9a), at reduced resolutions.

Bounds: the errors of README's speed-against-error table with about 25 % headroom;
the order checks use two resolutions a factor 2 apart."""
import math

import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.scenes.dam_break import l1 as dam_break_l1
from parsw.simulation import Simulation
from tests.conftest import CASES


def run(name, spacing, **changes):
    case = config.load(CASES / name).replace("particles", spacing=spacing)
    for section, values in changes.items():
        case = case.replace(section, **values)
    sim = Simulation(case, comm=MPI.COMM_SELF.Dup())
    v0 = sim.total("volume")
    sim.run()
    parts = sim.gather()
    l1h, l1u, prof = dam_break_l1(case, parts, sim.t)
    return dict(l1h=l1h, l1u=l1u, prof=prof, parts=parts, dv=sim.total("volume") / v0 - 1, sim=sim)


def order(e_coarse, e_fine):
    return math.log(e_coarse / e_fine) / math.log(2.0)


@pytest.fixture(scope="module")
def ritter_1d():
    return run("dambreak_1d.toml", 4.0), run("dambreak_1d.toml", 2.0)


def test_ritter_1d_error_and_order(ritter_1d):
    coarse, fine = ritter_1d
    assert coarse["l1h"] < 0.0022
    assert fine["l1h"] < 0.0012
    assert fine["l1u"] < 0.022             # velocity / c0 over the exact wet part
    assert order(coarse["l1h"], fine["l1h"]) > 0.7
    assert order(coarse["l1u"], fine["l1u"]) > 0.5


def test_ritter_1d_volume_and_front(ritter_1d):
    _, fine = ritter_1d
    assert abs(fine["dv"]) < 1e-14         # water volume sum m_i kept to round-off
    # the depth at the dam is the exact 4/9 h0 = 4.444 m to 1 %, the front within 5 % of 2 c0 t
    prof = fine["prof"]
    at_dam = np.interp(1000.0, prof["x"], prof["depth"])
    assert at_dam == pytest.approx(4.444, rel=0.01)
    wet = prof["x"][prof["depth"] > 1e-3]
    assert wet.max() == pytest.approx(1000 + 2 * math.sqrt(9.81 * 10) * 30, rel=0.05)


def test_stoker_1d_error_and_order():
    coarse, fine = run("stoker_1d.toml", 10.0), run("stoker_1d.toml", 5.0)
    assert coarse["l1h"] < 0.0055
    assert order(coarse["l1h"], fine["l1h"]) > 0.7
    assert abs(fine["dv"]) < 1e-14
    # the middle state h_m = 3.962 m, u_m = 7.341 m/s is reached on its plateau
    prof = fine["prof"]
    mid = (prof["x"] > 1000 + 0.5 * 30) & (prof["x"] < 1000 + 8.5 * 30)
    assert np.median(prof["depth"][mid]) == pytest.approx(3.962, rel=0.01)
    assert np.median(prof["velocity"][mid]) == pytest.approx(7.341, rel=0.01)


def test_vila_form_1d():
    r = run("dambreak_1d.toml", 4.0, numerics=dict(momentum="vila"))
    assert r["l1h"] < 0.0035 and abs(r["dv"]) < 1e-14


def test_ritter_2d_planform_error():
    # periodic in y. With the isotropic kernel the columns of particles part along x where the
    # depth falls below about h0 / 7 (x-spacing grows as h0/h, l only as (h0/h)^(1/2)): the error
    # plateaus near 1.6 % (measured 1.62 % at dx = 10, 1.64 % at dx = 5, 0.39 % at dx = 2.5).
    coarse, fine = run("dambreak_2d.toml", 10.0), run("dambreak_2d.toml", 5.0)
    assert coarse["l1h"] < 0.02
    assert fine["l1h"] < 0.02
    assert abs(fine["dv"]) < 1e-14
    p = fine["parts"]
    # the flow stays uniform across y: particles of one column share depth to 2 %
    inner = (p["x"] > 100) & (p["x"] < 1200)
    x_round = np.round(p["x"][inner], 0)
    for xc in np.unique(x_round)[::40]:
        d = p["depth"][inner][x_round == xc]
        if d.size > 2:
            assert d.std() < 0.02 * d.mean()


def test_ritter_2d_muscl_vila_is_closer_than_vila():
    # the MUSCL-reconstructed Riemann pressure against the plain Vila form, both as shipped
    # otherwise (elliptic kernel, redistribution every 20), at dx 6.25 m; volume kept to
    # round-off
    muscl = run("dambreak_2d.toml", 6.25, numerics=dict(momentum="vila_muscl"))
    vila = run("dambreak_2d.toml", 6.25)
    assert muscl["l1h"] < 0.0011
    assert muscl["l1h"] < 0.85 * vila["l1h"]
    assert muscl["l1u"] < 0.035                  # 5.4 %)
    assert abs(muscl["dv"]) < 1e-14
