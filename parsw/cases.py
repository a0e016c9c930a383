"""Initial conditions: the particles of a scene, built identically on every rank (deterministic
global ids), and the strips that split them."""
import numpy as np

from parsw.particles import Particles


def wall_gap(case):
    """The closest a particle may come to a wall or an obstacle edge: a quarter of the initial
    spacing (lattice particles start half a spacing off the domain walls)."""
    return 0.25 * case.particles.spacing


def lattice_spacing(case):
    """(dx, dy) of the initial lattice; dy divides the y extent exactly (periodic sides)."""
    dx = case.particles.spacing
    if case.case.dim == 1:
        return dx, 1.0
    y0, y1 = case.domain.y
    ny = max(int(round((y1 - y0) / dx)), 1)
    return dx, (y1 - y0) / ny


def _columns(lo, hi, dx):
    """Cell-centred lattice coordinates lo + (i + 1/2) dx inside [lo, hi)."""
    n = int(np.floor((hi - lo) / dx + 1e-9))
    return lo + (np.arange(n) + 0.5) * dx


def dam_break(case):
    """Water at rest: depth_upstream on [x_lo, dam_x), depth_downstream on [dam_x, x_hi).

    Global arrays (x, y, depth0, area) on a cell-centred lattice, ordered by x then y."""
    d = case.dam_break
    x0, x1 = case.domain.x
    dx, dy = lattice_spacing(case)
    parts = [(_columns(x0, d.dam_x, dx), d.depth_upstream)]
    if d.depth_downstream > 0.0:
        # the downstream lattice continues the upstream one across the dam
        start = x0 + dx * np.floor((d.dam_x - x0) / dx + 1e-9)
        parts.append((_columns(start, x1, dx), d.depth_downstream))
    xs, hs = [], []
    for cols, h in parts:
        xs.append(cols)
        hs.append(np.full(cols.size, h))
    xc = np.concatenate(xs)
    hc = np.concatenate(hs)
    if case.case.dim == 1:
        return xc, np.zeros_like(xc), hc, np.full(xc.size, dx)
    y0, y1 = case.domain.y
    yc = _columns(y0, y1, dy)
    X, Y = np.meshgrid(xc, yc, indexing="ij")
    H = np.repeat(hc, yc.size)
    return X.ravel(), Y.ravel(), H, np.full(X.size, dx * dy)


def _lattice(case):
    """Cell-centred lattice over the whole domain: (x, y, area) arrays."""
    x0, x1 = case.domain.x
    dx, dy = lattice_spacing(case)
    xc = _columns(x0, x1, dx)
    if case.case.dim == 1:
        return xc, np.zeros_like(xc), np.full(xc.size, dx)
    yc = _columns(*case.domain.y, dy)
    X, Y = np.meshgrid(xc, yc, indexing="ij")
    return X.ravel(), Y.ravel(), np.full(X.size, dx * dy)


def _wet(case, x, y, area, h, u=None, v=None):
    """Keep the lattice points where the depth exceeds the dry threshold (friction.dry_depth),
    outside the obstacles and at least the wall gap (a quarter spacing) away from them."""
    keep = h > case.friction.dry_depth
    if case.obstacles:
        from parsw.obstacles import obstacles_of
        keep &= obstacles_of(case).clear(x, y, wall_gap(case))
    u = np.zeros_like(x) if u is None else np.broadcast_to(u, x.shape)
    v = np.zeros_like(x) if v is None else np.broadcast_to(v, x.shape)
    return x[keep], y[keep], h[keep], area[keep], u[keep].copy(), v[keep].copy()


def lake(case):
    """Still water at surface elevation eta over the bed, wherever eta > bed."""
    from parsw.bathymetry import bed_of
    x, y, area = _lattice(case)
    return _wet(case, x, y, area, case.lake.eta - bed_of(case)(x, y))


def thacker_scene(case):
    """Thacker's planar surface at t = 0 in its paraboloid (analytic.thacker)."""
    from parsw.analytic import thacker
    t = case.thacker
    x, y, area = _lattice(case)
    _, h, u, v = thacker(x, y, 0.0, t.center, t.radius, t.depth, t.amplitude, case.case.dim,
                           case.numerics.gravity)
    return _wet(case, x, y, area, h, u, v)


def solitary_scene(case):
    """A solitary wave on still water of level h0 over the bed, travelling towards +x."""
    from parsw.analytic import solitary
    from parsw.bathymetry import bed_of
    s = case.solitary
    x, y, area = _lattice(case)
    e, u = solitary(x, 0.0, s.depth, s.height, s.x0, case.numerics.gravity)
    return _wet(case, x, y, area, s.depth + e - bed_of(case)(x, y), u)


def column(case):
    """A cylindrical column of water (radius, depth) on the bed, dry around it."""
    from parsw.bathymetry import bed_of
    c = case.column
    x, y, area = _lattice(case)
    r2 = (x - c.center[0]) ** 2 + ((y - c.center[1]) ** 2 if case.case.dim == 2 else 0.0)
    h = np.where(r2 < c.radius**2, c.depth, 0.0) - np.where(r2 < c.radius**2, bed_of(case)(x, y), 0.0)
    return _wet(case, x, y, area, h)


def dam_break_scene(case):
    """The dam break; over a non-flat bed the depths are surface levels above the bed's zero."""
    x, y, h, area = dam_break(case)
    if case.bed.shapes or case.bed.dem:
        from parsw.bathymetry import bed_of
        h = h - bed_of(case)(x, y)
    return _wet(case, x, y, area, h)


SCENES = {"dam_break": dam_break_scene, "lake": lake, "thacker": thacker_scene,
          "solitary": solitary_scene, "column": column}


def rest_level(case):
    """The still-water surface of a scene over a non-flat bed (None: no rest state, or flat)."""
    if not (case.bed.shapes or case.bed.dem):
        return None
    if case.case.scene == "lake":
        return case.lake.eta
    if case.case.scene == "solitary":
        return case.solitary.depth
    return None


def lattice_axes(case):
    """(x centres, y centres, dx, dy) of the full initial lattice (y: [0] in 1D)."""
    x0, x1 = case.domain.x
    dx, dy = lattice_spacing(case)
    xs = _columns(x0, x1, dx)
    ys = _columns(*case.domain.y, dy) if case.case.dim == 2 else np.zeros(1)
    return xs, ys, dx, dy


def rest_particles(case, level):
    """The particles of still water at surface `level` over the case's bed (a lake)."""
    from parsw.bathymetry import bed_of
    x, y, area = _lattice(case)
    parts = _wet(case, x, y, area, level - bed_of(case)(x, y))
    return _particles(case, *parts)


def lattice_sum(kind, dim, hsml, dx, dy):
    """S = sum over an infinite lattice (spacing dx, dy) of w W(x_k, l), w = dx dy (dx in 1D).

    The summation depth of a lattice of volumes m = w h0 is S h0, not h0 (S = 1.0034 for the cubic
    spline at l = 1.3 dx in 1D): volumes are set to w h0 / S so that still water starts at h0."""
    from parsw.kernels.smoothing import kernel_w
    k = int(np.ceil(2.0 * hsml / min(dx, dy))) + 1
    offs = np.arange(-k, k + 1)
    if dim == 1:
        return dx * sum(kernel_w(kind, 1, abs(i * dx), hsml) for i in offs)
    return dx * dy * sum(kernel_w(kind, 2, float(np.hypot(i * dx, j * dy)), hsml)
                         for i in offs for j in offs)


def global_particles(case):
    """All particles of the scene at t = 0 as a Particles object (before the depth solve)."""
    return _particles(case, *SCENES[case.case.scene](case))


def _particles(case, x, y, depth0, area, vx, vy):
    """Particles on lattice points with volumes area h / S (S: lattice_sum)."""
    from parsw.kernels.smoothing import KERNEL_IDS
    dim = case.case.dim
    dx, dy = lattice_spacing(case)
    hsml0 = case.particles.hsml_factor * (dx if dim == 1 else np.sqrt(dx * dy))
    n = x.size
    norm = lattice_sum(KERNEL_IDS[case.numerics.kernel], dim, hsml0, dx, dy)
    return Particles(x=x, y=y, vx=vx, vy=vy, volume=area * depth0 / norm,
                     hsml_coef=hsml0 * depth0 ** (1.0 / dim), depth=depth0.copy(),
                     hsml=np.full(n, hsml0), alpha=dim * depth0, mxx=np.ones(n), mxy=np.zeros(n),
                     myy=np.ones(n), gid=np.arange(n, dtype=np.int64))


def hsml_cap(case):
    """Largest smoothing length allowed: hsml_max_factor times the initial l0."""
    dx, dy = lattice_spacing(case)
    l0 = case.particles.hsml_factor * (dx if case.case.dim == 1 else np.sqrt(dx * dy))
    return case.particles.hsml_max_factor * l0
