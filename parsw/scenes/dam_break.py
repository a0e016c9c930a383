"""Dam break: water at rest behind a dam at x = dam_x, released at t = 0 (Ritter on a dry bed,
Stoker on a wet one).

Each side of the dam is set by a depth or by a level, never both: depth_upstream /
depth_downstream are depths above the local bed (over a sloping bed the water follows the bed),
level_upstream / level_downstream are surface elevations (the water surface is flat and the
depth is level - bed, dry where the bed is above the level). On a flat bed (no [bed]) the two
mean the same. The upstream side needs one of its pair; the downstream side may have neither
(a dry bed in front of the dam)."""
import numpy as np

from parsw.analytic import stoker
from parsw.bathymetry import bed_of
from parsw.checks import REQUIRED, finite, nonneg, positive
from parsw.lattice import column_index, columns, spacing, wet, window_of
from parsw.sampling import interpolate, interpolate_global

SECTION = {
    "dam_x": (finite, REQUIRED, "position of the dam [m]"),
    "depth_upstream": (positive, None, "depth above the local bed behind the dam (x < dam_x) "
                       "[m]; or level_upstream, exactly one of the two"),
    "level_upstream": (finite, None, "surface elevation behind the dam [m] (a flat surface over "
                       "the bed: depth = level - bed); or depth_upstream, exactly one of the two"),
    "depth_downstream": (nonneg, None, "depth above the local bed in front of the dam [m]; 0 is "
                         "a dry bed (the default where level_downstream is not set either)"),
    "level_downstream": (finite, None, "surface elevation in front of the dam [m] (depth = "
                         "level - bed, dry where the bed is higher); or depth_downstream, at "
                         "most one of the two"),
}

PAIRS = {"upstream": ("depth_upstream", "level_upstream"),
         "downstream": ("depth_downstream", "level_downstream")}


def side(d, which):
    """(value, is_level) of one side of the dam: the depth or the level it was given by."""
    depth_key, level_key = PAIRS[which]
    level = getattr(d, level_key)
    if level is not None:
        return level, True
    return getattr(d, depth_key) or 0.0, False


def flat_depth(d, which):
    """The depth of one side on a flat bed (no [bed]: a level is then the depth)."""
    v, is_level = side(d, which)
    return max(v, 0.0) if is_level else v


def lattice(case, window=None):
    """The upstream side on [x_lo, dam_x), the downstream one on [dam_x, x_hi): arrays
    (x, y, value, area, is_level) on a cell-centred lattice, ordered by x then y, over the
    domain or the lines of a lattice.Window (lattice.nodes); value is the depth where
    is_level is false, the surface elevation where it is true."""
    d = case.dam_break
    x0, x1 = case.domain.x
    dx, dy = spacing(case)
    parts = [(columns(x0, d.dam_x, dx), *side(d, "upstream"))]
    down, down_is_level = side(d, "downstream")
    if down_is_level or down > 0.0:
        # the downstream lattice continues the upstream one across the dam
        start = x0 + dx * np.floor((d.dam_x - x0) / dx + 1e-9)
        parts.append((columns(start, x1, dx), down, down_is_level))
    xc = np.concatenate([cols for cols, _, _ in parts])
    hc = np.concatenate([np.full(cols.size, h) for cols, h, _ in parts])
    lc = np.concatenate([np.full(cols.size, lv) for cols, _, lv in parts])
    window = window_of(window)
    if window is not None and window.axis == 0:     # the columns' indices on the full lattice
        i = column_index(case, xc)
        keep = (i >= window.i0) & (i < window.i1)
        xc, hc, lc = xc[keep], hc[keep], lc[keep]
    if case.case.dim == 1:
        return xc, np.zeros_like(xc), hc, np.full(xc.size, dx), lc
    yc = columns(*case.domain.y, dy)
    if window is not None and window.axis == 1:     # rows: line by line, each by x
        yc = yc[window.i0:window.i1]
        Y, X = np.meshgrid(yc, xc, indexing="ij")
        return (X.ravel(), Y.ravel(), np.tile(hc, yc.size), np.full(X.size, dx * dy),
                np.tile(lc, yc.size))
    X, Y = np.meshgrid(xc, yc, indexing="ij")
    return (X.ravel(), Y.ravel(), np.repeat(hc, yc.size), np.full(X.size, dx * dy),
            np.repeat(lc, yc.size))


def particles(case, window=None):
    x, y, h, area, is_level = lattice(case, window)
    if not _flat(case):
        # a level is a surface elevation: the depth is what lies above the bed
        h = np.where(is_level, h - bed_of(case)(x, y), h)
    elif is_level.any():
        h = np.maximum(h, 0.0)
    return wet(case, x, y, area, h)


def check(case, err):
    d = case.dam_break
    for which, (depth_key, level_key) in PAIRS.items():
        given = [k for k in (depth_key, level_key) if getattr(d, k) is not None]
        if len(given) == 2:
            raise err(f"[dam_break] {depth_key} = {getattr(d, depth_key)}, {level_key} = "
                      f"{getattr(d, level_key)}", f"expected one of the two: {depth_key} (depth "
                      f"above the local bed) or {level_key} (surface elevation)")
        if not given and which == "upstream":
            raise err(f"[dam_break] {depth_key} / {level_key}", f"missing; expected one of the "
                      f"two: {depth_key} (depth above the local bed, a positive number) or "
                      f"{level_key} (surface elevation, a finite number)")
    if _flat(case) and d.level_upstream is not None and d.level_upstream <= 0.0:
        raise err(f"[dam_break] level_upstream = {d.level_upstream}", "expected a level above "
                  "the flat bed (0): no water behind the dam otherwise")
    x0, x1 = case.domain.x
    if not x0 < d.dam_x <= x1:
        raise err(f"[dam_break] dam_x = {d.dam_x}", f"expected a position inside ({x0}, {x1}]")
    if d.dam_x - x0 < 2 * case.particles.spacing:
        raise err(f"[particles] spacing = {case.particles.spacing}",
                  f"expected at most half the reservoir length {d.dam_x - x0} m (no water otherwise)")


def defaults(case):
    """Neither level_downstream nor depth_downstream given: a dry bed downstream. (The form, the
    kernel's shape and redistribution come from what the case contains: parsw/needs.py.)"""
    if case.dam_break.level_downstream is None:
        return {"dam_break.depth_downstream": 0.0}
    return {}


def _flat(case):
    return not (case.bed.shapes or case.bed.dem)


def profile(case, parts, t, n_points=2000, n_lines=4, comm=None):
    """Depth and velocity along the channel at n_points cell centres (averaged over n_lines
    lines across a 2D channel) with the exact solution (Ritter/Stoker): dict of arrays.
    parts: all the particles, or with `comm` this rank's own (each rank adds its particles'
    share of the kernel sums at every point, one sum over the ranks finishes them)."""
    x0, x1 = case.domain.x
    px = x0 + (np.arange(n_points) + 0.5) * (x1 - x0) / n_points
    if case.case.dim == 1:
        lines = [0.0]
    else:
        y0, y1 = case.domain.y
        lines = y0 + (np.arange(n_lines) + 0.5) * (y1 - y0) / n_lines
    # every line's points at once: one sum over the ranks
    qx, qy = np.tile(px, len(lines)), np.repeat(np.asarray(lines, dtype=float), px.size)
    h, u, _ = (interpolate(case, parts, qx, qy) if comm is None else
               interpolate_global(case, comm, parts, qx, qy))
    hs, us = h.reshape(len(lines), px.size), u.reshape(len(lines), px.size)
    d = case.dam_break
    he, ue = stoker(px, t, d.dam_x, flat_depth(d, "upstream"), flat_depth(d, "downstream"),
                    case.numerics.gravity)
    return dict(x=px, depth=np.mean(hs, axis=0), velocity=np.mean(us, axis=0),
                depth_exact=he, velocity_exact=ue)


def l1(case, parts, t, comm=None):
    """(L1 of depth over the channel / h0 (ANUGA's measure), L1 of velocity over the wet part of
    the exact solution / sqrt(g h0), profile); parts and comm as for profile."""
    prof = profile(case, parts, t, comm=comm)
    h0 = flat_depth(case.dam_break, "upstream")
    l1h = float(np.mean(np.abs(prof["depth"] - prof["depth_exact"])) / h0)
    wet_ = prof["depth_exact"] > 0
    c0 = np.sqrt(case.numerics.gravity * h0)
    l1u = float(np.mean(np.abs(prof["velocity"][wet_] - prof["velocity_exact"][wet_])) / c0)
    return l1h, l1u, prof


def errors(case, parts, t, bed, comm=None):
    """Against Ritter/Stoker on a flat bed (nothing exact over a bed); with `comm`, parts are
    this rank's own particles (collective; the same figures on every rank)."""
    if not _flat(case):
        return {}, None
    l1h, l1u, prof = l1(case, parts, t, comm)
    return dict(l1_depth_over_h0=l1h, l1_velocity_over_c0=l1u), prof


def error_measure(case):
    return "ritter_l1" if _flat(case) else None
