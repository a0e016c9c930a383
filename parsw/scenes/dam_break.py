"""Dam break: water at rest behind a dam at x = dam_x, released at t = 0 (Ritter on a dry bed,
Stoker on a wet one; over a non-flat bed the depths are surface levels above the bed's zero)."""
import numpy as np

from parsw.checks import REQUIRED, finite, nonneg, positive
from parsw.lattice import columns, spacing, wet

SECTION = {
    "dam_x": (finite, REQUIRED, "position of the dam [m]"),
    "depth_upstream": (positive, REQUIRED, "depth behind the dam (x < dam_x) [m]; over a bed, "
                       "the surface level above the bed's zero"),
    "depth_downstream": (nonneg, 0.0, "depth in front of the dam [m]; 0 is a dry bed"),
}


def lattice(case):
    """depth_upstream on [x_lo, dam_x), depth_downstream on [dam_x, x_hi): global arrays (x, y,
    depth0, area) on a cell-centred lattice, ordered by x then y."""
    d = case.dam_break
    x0, x1 = case.domain.x
    dx, dy = spacing(case)
    parts = [(columns(x0, d.dam_x, dx), d.depth_upstream)]
    if d.depth_downstream > 0.0:
        # the downstream lattice continues the upstream one across the dam
        start = x0 + dx * np.floor((d.dam_x - x0) / dx + 1e-9)
        parts.append((columns(start, x1, dx), d.depth_downstream))
    xc = np.concatenate([cols for cols, _ in parts])
    hc = np.concatenate([np.full(cols.size, h) for cols, h in parts])
    if case.case.dim == 1:
        return xc, np.zeros_like(xc), hc, np.full(xc.size, dx)
    yc = columns(*case.domain.y, dy)
    X, Y = np.meshgrid(xc, yc, indexing="ij")
    return X.ravel(), Y.ravel(), np.repeat(hc, yc.size), np.full(X.size, dx * dy)


def particles(case):
    x, y, h, area = lattice(case)
    if case.bed.shapes or case.bed.dem:
        from parsw.bathymetry import bed_of
        h = h - bed_of(case)(x, y)
    return wet(case, x, y, area, h)


def check(case, err):
    d = case.dam_break
    x0, x1 = case.domain.x
    if not x0 < d.dam_x <= x1:
        raise err(f"[dam_break] dam_x = {d.dam_x}", f"expected a position inside ({x0}, {x1}]")
    if d.dam_x - x0 < 2 * case.particles.spacing:
        raise err(f"[particles] spacing = {case.particles.spacing}",
                  f"expected at most half the reservoir length {d.dam_x - x0} m (no water otherwise)")


def defaults(case):
    """A 2D dam break stretches along the flow and parts the particle columns at its thin front:
    the elliptic kernel and redistribution every 20 steps (L1 1.6 % at dx 10 and 5 without them,
    0.2 % and 0.1 % with); on a flat bed Vila's form (parsw workprecision cases/dambreak_2d.toml:
    0.108 % at dx 5 against 0.166 % with the variational form, at the same cost). The MUSCL Vila
    form is more accurate still (0.071 %) but not the default: the front's impact on an end wall
    at dx 10 stops it (tests/validation/test_stability.py), where Vila's survives."""
    if case.case.dim == 2:
        d = {"numerics.kernel_shape": "elliptic", "redistribution.every": 20}
        if _flat(case):
            d["numerics.momentum"] = "vila"
        return d
    return {}


def _flat(case):
    return not (case.bed.shapes or case.bed.dem)


def profile(case, parts, t, n_points=2000, n_lines=4):
    """Depth and velocity along the channel at n_points cell centres (averaged over n_lines
    lines across a 2D channel) with the exact solution (Ritter/Stoker): dict of arrays."""
    from parsw.analytic import stoker
    from parsw.sampling import interpolate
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


def l1(case, parts, t):
    """(L1 of depth over the channel / h0 (ANUGA's measure), L1 of velocity over the wet part of
    the exact solution / sqrt(g h0), profile)."""
    prof = profile(case, parts, t)
    h0 = case.dam_break.depth_upstream
    l1h = float(np.mean(np.abs(prof["depth"] - prof["depth_exact"])) / h0)
    wet_ = prof["depth_exact"] > 0
    c0 = np.sqrt(case.numerics.gravity * h0)
    l1u = float(np.mean(np.abs(prof["velocity"][wet_] - prof["velocity_exact"][wet_])) / c0)
    return l1h, l1u, prof


def errors(case, parts, t, bed):
    """Against Ritter/Stoker on a flat bed (nothing exact over a bed)."""
    if not _flat(case):
        return {}, None
    l1h, l1u, prof = l1(case, parts, t)
    return dict(l1_depth_over_h0=l1h, l1_velocity_over_c0=l1u), prof


def error_measure(case):
    return "ritter_l1" if _flat(case) else None
