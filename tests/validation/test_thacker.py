"""Wet/dry fronts: Thacker's planar surface in a paraboloid (physics.md 9e) in 1D and 2D. Both
shorelines advance over dry ground and recede; the surface, the velocity and the shoreline are
compared with the exact periodic solution at quarter periods over a full period."""
import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.analytic import thacker_period
from parsw.scenes import SCENES
from parsw.simulation import Simulation
from tests.conftest import CASES


def shoreline_1d(t, th, g=9.81):
    """Exact wet interval of the 1D solution: roots of b = eta."""
    w = np.sqrt(2 * g * th.depth) / th.radius
    s = 2 * th.amplitude * th.depth / th.radius**2
    A = th.depth / th.radius**2
    C = -(th.depth - th.amplitude**2 * th.depth / th.radius**2 * np.cos(w * t) ** 2)
    return np.sort(np.roots([A, -s * np.cos(w * t), C]).real)


# 1D: leapfrog at CFL 0.5 measures 2.0e-4 / 3.1e-4 at worst (RK4 at CFL 0.4: 1.6e-4 / 2.7e-4, 3x the time)
@pytest.mark.parametrize("name,dx,tol", [("thacker_1d.toml", 50.0, dict(surface=3e-4, vel=1e-3)),
                                         ("thacker_2d.toml", 400.0, dict(surface=1.5e-2, vel=1.5e-2))])
def test_thacker_moving_shoreline(name, dx, tol):
    case = config.with_overrides(config.load(CASES / name), [f"particles.spacing={dx}"])
    th = case.thacker
    T = thacker_period(th.radius, th.depth)
    sim = Simulation(case, comm=MPI.COMM_SELF)
    volume = sim.total("volume")
    w = 2 * np.pi / T
    for frac in (0.25, 0.5, 0.75, 1.0):
        sim.run(t_end=frac * T)
        g = sim.gather()
        e = SCENES["thacker"].errors(case, g, sim.t, sim.physics.bed_at)[0]
        assert e["mean_surface_error_over_z0"] < tol["surface"], (frac, e)
        assert e["mean_velocity_error"] < tol["vel"], (frac, e)
        if case.case.dim == 1:
            lo, hi = shoreline_1d(sim.t, th)
            # the outermost particles sit half a spacing inside the exact shoreline
            assert abs(g["x"].min() - lo) < dx and abs(g["x"].max() - hi) < dx, (frac, g["x"].min(), lo)
        else:
            cx, cy = th.amplitude * np.cos(w * sim.t), -th.amplitude * np.sin(w * sim.t)
            r = np.hypot(g["x"] - cx, g["y"] - cy)
            assert abs(r.max() - th.radius) < dx, (frac, r.max())
    assert sim.total("volume") == pytest.approx(volume, rel=1e-14)
