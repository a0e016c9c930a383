"""Thacker: the planar surface oscillating in a paraboloid basin b = depth r^2 / radius^2
(Thacker 1981; analytic.thacker), exact at all times: the moving-shoreline test."""
import numpy as np

from parsw.analytic import thacker
from parsw.checks import REQUIRED, point, positive
from parsw.lattice import nodes, wet

SECTION = {
    "center": (point, REQUIRED, "centre of the paraboloid basin b = depth r^2 / radius^2 [m]"),
    "radius": (positive, REQUIRED, "R: radius where the bed reaches the rest level [m]"),
    "depth": (positive, REQUIRED, "z0: depth at the centre at rest [m]"),
    "amplitude": (positive, REQUIRED, "zeta: the shoreline's swing [m] (Thacker's planar surface)"),
}


def particles(case, window=None):
    t = case.thacker
    x, y, area = nodes(case, window)
    _, h, u, v = thacker(x, y, 0.0, t.center, t.radius, t.depth, t.amplitude, case.case.dim,
                         case.numerics.gravity)
    return wet(case, x, y, area, h, u, v)


def check(case, err):
    t = case.thacker
    if len(t.center) != case.case.dim:
        raise err(f"[thacker] center = {t.center!r}",
                  f"expected {'x' if case.case.dim == 1 else '[x, y]'} for a {case.case.dim}D case")
    if case.bed.shapes or case.bed.dem:
        raise err("[bed]", "the thacker scene sets its own paraboloid bed; remove [bed] shapes/dem")


def bed_shapes(case):
    t = case.thacker
    c = np.array(list(t.center) + [0.0] * (2 - len(t.center)))
    return [dict(type="paraboloid", center=c, radius=t.radius, depth=t.depth)]


def errors(case, parts, t, bed, comm=None):
    """Particle surface and velocity against Thacker's solution, relative to z0 and zeta omega,
    over the particles deeper than 5 % of z0 in the exact solution. With `comm`, parts are this
    rank's own particles: sums, counts and maxima are taken over the ranks (collective)."""
    th = case.thacker
    b = bed(parts["x"], parts["y"]) if bed is not None else 0.0
    eta_e, h_e, u_e, v_e = thacker(parts["x"], parts["y"], t, th.center, th.radius, th.depth,
                                   th.amplitude, case.case.dim, case.numerics.gravity)
    eta = parts["depth"] + b
    w = np.sqrt(2 * case.numerics.gravity * th.depth) / th.radius
    ref = th.amplitude * w
    du = np.hypot(parts["vx"] - u_e, parts["vy"] - v_e)
    deep = h_e > 0.05 * th.depth
    sums = np.array([np.sum(np.abs(eta - eta_e)[deep]), np.sum(du[deep]), np.count_nonzero(deep)])
    top = np.array([np.max(du[deep], initial=-np.inf)])
    if comm is not None:
        from parsw.parallel.mpi import MPI      # lazy: reading a case (config) starts no MPI
        total, largest = np.empty(3), np.empty(1)
        comm.Allreduce(sums, total, op=MPI.SUM)
        comm.Allreduce(top, largest, op=MPI.MAX)
        sums, top = total, largest
    n = sums[2]
    return dict(mean_surface_error_over_z0=float(sums[0] / n / th.depth),
                mean_velocity_error=float(sums[1] / n / ref),
                max_velocity_error=float(top[0] / ref)), None
