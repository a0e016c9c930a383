"""Errors against analytic solutions, measured the way the issue and ANUGA measure them."""
import numpy as np

from parsw.analytic import stoker
from parsw.sampling import interpolate


def dam_break_profile(case, parts, t, n_points=2000, n_lines=4):
    """Depth and velocity along the channel at n_points cell centres (averaged over n_lines
    lines across a 2D channel) with the analytic solution: dict of arrays."""
    x0, x1 = case.domain.x
    px = x0 + (np.arange(n_points) + 0.5) * (x1 - x0) / n_points
    if case.case.dim == 1:
        lines = [0.0]
    else:
        y0, y1 = case.domain.y
        lines = y0 + (np.arange(n_lines) + 0.5) * (y1 - y0) / n_lines
    hs, us = [], []
    for yl in lines:
        h, u, _ = interpolate(case, parts, px, np.full(px.size, yl))
        hs.append(h)
        us.append(u)
    d = case.dam_break
    he, ue = stoker(px, t, d.dam_x, d.depth_upstream, d.depth_downstream, case.numerics.gravity)
    return dict(x=px, depth=np.mean(hs, axis=0), velocity=np.mean(us, axis=0),
                depth_exact=he, velocity_exact=ue)


def dam_break_l1(case, parts, t):
    """L1 error of depth over the channel divided by the upstream depth (ANUGA's measure), and
    the L1 error of velocity over the wet part of the exact solution divided by sqrt(g h0)."""
    prof = dam_break_profile(case, parts, t)
    h0 = case.dam_break.depth_upstream
    l1h = float(np.mean(np.abs(prof["depth"] - prof["depth_exact"])) / h0)
    wet = prof["depth_exact"] > 0
    c0 = np.sqrt(case.numerics.gravity * h0)
    l1u = float(np.mean(np.abs(prof["velocity"][wet] - prof["velocity_exact"][wet])) / c0)
    return l1h, l1u, prof


def scene_errors(case, parts, t, bed=None):
    """(errors dict, profile or None) of a finished run against what its scene is known to do:
    dam breaks on a flat bed against Ritter/Stoker (L1 as above), Thacker against its exact
    solution, still water against rest."""
    flat = not (case.bed.shapes or case.bed.dem)
    scene = case.case.scene
    if scene == "dam_break" and flat:
        l1h, l1u, prof = dam_break_l1(case, parts, t)
        return dict(l1_depth_over_h0=l1h, l1_velocity_over_c0=l1u), prof
    b = bed(parts["x"], parts["y"]) if bed is not None else 0.0
    if scene == "lake":
        eta = parts["depth"] + b
        return dict(max_speed=float(np.max(np.hypot(parts["vx"], parts["vy"]))),
                    max_surface_deviation=float(np.max(np.abs(eta - case.lake.eta)))), None
    if scene == "thacker":
        return thacker_errors(case, parts, t, b), None
    return {}, None


def thacker_errors(case, parts, t, b):
    """Particle surface and velocity against Thacker's solution, relative to z0 and zeta omega,
    and the shoreline: the exact one is where eta_exact = b; the particles' wet extent along the
    line through the centre."""
    from parsw.analytic import thacker
    th = case.thacker
    dim = case.case.dim
    eta_e, h_e, u_e, v_e = thacker(parts["x"], parts["y"], t, th.center, th.radius, th.depth,
                                   th.amplitude, dim, case.numerics.gravity)
    eta = parts["depth"] + b
    w = np.sqrt(2 * case.numerics.gravity * th.depth) / th.radius
    ref = th.amplitude * w
    du = np.hypot(parts["vx"] - u_e, parts["vy"] - v_e)
    deep = h_e > 0.05 * th.depth
    return dict(mean_surface_error_over_z0=float(np.mean(np.abs(eta - eta_e)[deep]) / th.depth),
                mean_velocity_error=float(np.mean(du[deep]) / ref),
                max_velocity_error=float(np.max(du[deep]) / ref))
