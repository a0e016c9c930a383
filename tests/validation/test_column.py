"""Cylindrical dam break on a flat dry bed (Rodriguez-Paz & Bonet 2005): a 1 m column of radius
0.5 m. At t = 0.3 s the depth along 16 rays agrees between rays (axisymmetry) and with a fine
1D radial finite-volume solution, and the particles' front is the same in every direction."""
import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.sampling import interpolate
from parsw.simulation import Simulation
from tests.conftest import CASES
from parsw.radial_reference import radial_dam_break


def test_cylindrical_dam_break_axisymmetric_and_matches_radial_reference():
    dx = 0.025
    case = config.with_overrides(config.load(CASES / "column_2d.toml"), [f"particles.spacing={dx}"])
    sim = Simulation(case, comm=MPI.COMM_SELF)
    v0 = sim.total("volume")
    sim.run(t_end=0.3)
    g = sim.gather()
    r = np.hypot(g["x"], g["y"])
    sector = (((np.arctan2(g["y"], g["x"]) + np.pi) / (2 * np.pi)) * 16).astype(int) % 16
    fronts = np.array([r[sector == k].max() for k in range(16)])
    rs = np.linspace(0.0, 1.6, 65)
    rays = []
    for k in range(16):
        a = -np.pi + (k + 0.5) * 2 * np.pi / 16
        rays.append(interpolate(case, g, rs * np.cos(a), rs * np.sin(a))[0])
    rays = np.array(rays)
    rr, hr, _ = radial_dam_break(0.5, 1.0, 2.5, 0.3, n=2000)
    href = np.interp(rs, rr, hr)
    assert np.max(rays.max(0) - rays.min(0)) < 0.02          # m, between rays
    assert np.mean(np.abs(rays.mean(0) - href)) < 0.005       # m, mean |h - h_ref| over r < 1.6 m
    assert rays[:, 0].mean() == pytest.approx(href[0], rel=0.03)
    assert fronts.max() - fronts.min() < 4 * dx
    ref_front = rr[np.flatnonzero(hr > 1e-3).max()]
    assert 0.8 * ref_front < fronts.mean() < ref_front        # thin front water lags, as in 1D
    assert sim.total("volume") == pytest.approx(v0, rel=1e-14)
