"""Errors against analytic solutions, measured the way the issue and ANUGA measure them."""
import numpy as np

from parsw.analytic import stoker
from parsw.kernels.interpolate import interpolate_points
from parsw.kernels.neighbours import bin_particles, cell_grid
from parsw.kernels.smoothing import KERNEL_IDS


def interpolate(case, parts, px, py):
    """SPH depth and velocity at points from gathered particles (dict of arrays)."""
    x, y = parts["x"], parts["y"]
    cell = 2.0 * float(parts["hsml"].max())
    # images across periodic y sides so that points near the sides see the whole support
    if case.case.dim == 2 and case.domain.y_sides == "periodic":
        y0, y1 = case.domain.y
        L = y1 - y0
        sel_lo = y < y0 + cell
        sel_hi = y > y1 - cell
        idx = np.concatenate([np.arange(x.size), np.flatnonzero(sel_lo), np.flatnonzero(sel_hi)])
        y = np.concatenate([y, y[sel_lo] + L, y[sel_hi] - L])
        x = x[idx]
    else:
        idx = np.arange(x.size)
    grid = cell_grid(x, y, cell)
    cs, ci = bin_particles(x, y, grid[0], grid[1], cell, grid[2], grid[3])
    h = np.empty(px.size)
    u = np.empty(px.size)
    v = np.empty(px.size)
    interpolate_points(px, py, x, y, parts["vx"][idx], parts["vy"][idx], parts["mass"][idx],
                       parts["depth"][idx], parts["hsml"][idx], KERNEL_IDS[case.numerics.kernel], case.case.dim,
                       grid[0], grid[1], cell, grid[2], grid[3], cs, ci, h, u, v)
    return h, u, v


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
