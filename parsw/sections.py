"""Cross sections: the discharge through the lines a case names in [sections], over time.

    Q(t) = integral over the line of h (v . n) ds   [m^3/s; in 1D, at a point x: Q = h u, m^2/s]

n is the unit normal to the RIGHT of the line's direction: for a segment from (x0, y0) to
(x1, y1), n = (dy, -dx) / L with dx = x1 - x0, dy = y1 - y0. Q > 0 where the water crosses from the
left of the line to its right when walking from its first point to its last (ANUGA's convention:
its get_intersecting_segments takes the segment normal "right hand side relative to line
direction", which get_flow_through_cross_section dots with the momentum). A line drawn in +y
(bottom to top) counts flow in +x as positive; in 1D flow in +x is positive.

h and v are the SPH interpolation of the particles at sample points along the line, as gauges
read them (sampling.py: Shepard depth, depth-weighted velocity, mirror images at walls, periodic
images): each segment is cut into pieces no longer than SAMPLE_FRACTION particle spacings and
integrated by the midpoint rule. Each rank adds its own particles' share of the interpolation
sums at every sample point (only its particles within a kernel's reach of the line or of a side,
whose images can reach the line) and one sum over the ranks finishes them, so Q is the same
wherever the strips lie.

Why interpolation and not counting the particles that cross the line in a step: Q is a rate at
one instant. A count gives the volume between two instants in whole particles' volumes, so a
series at a short interval jumps between 0 and a few particles' volumes per interval however
smooth the flow; and particles are created and removed by redistribution and buffer sides, which
a count would have to follow. The interpolated Q is evaluated after every step and the volume
that crossed a line by the end is its integral over the steps (trapezoid rule), not an exact count:
it carries the interpolation's smoothing error, not the particles' discreteness."""
from pathlib import Path

import numpy as np

from parsw.checks import finite
from parsw.io.atomic import atomic_path
from parsw.kernels.anisotropic import inverse_metric
from parsw.sampling import interpolate_global

# sample pieces along a line, at most this many particle spacings long
SAMPLE_FRACTION = 0.25
# the fields interpolate_global reads from the particles
_FIELDS = ("x", "y", "vx", "vy", "volume", "depth", "hsml")
_METRIC = ("mxx", "mxy", "myy")


def line(v):
    """A [sections] value of either dimension (the dimension's own form: line_problem)."""
    return finite(v) or (isinstance(v, list) and len(v) >= 1 and (
        all(finite(t) for t in v) or all(isinstance(p, list) for p in v)))


line.expected = ("a polyline [[x0, y0], [x1, y1], ...] of 2 or more distinct points (2D), or a "
                 "position x (1D)")


def line_problem(v, dim):
    """What is wrong with a [sections] value for a case of dimension dim, or None; the points
    ((x, y), ...) (in 1D: ((x, 0),)) where it is right."""
    if dim == 1:
        if finite(v) or (isinstance(v, list) and len(v) == 1 and finite(v[0])):
            return None, ((float(v if finite(v) else v[0]), 0.0),)
        return "expected a position x (1D: a section is a point of the channel)", None
    if not (isinstance(v, list) and all(isinstance(p, list) and len(p) == 2
                                        and all(finite(t) for t in p) for p in v)):
        return "expected a polyline [[x0, y0], [x1, y1], ...] of [x, y] points", None
    if len(v) < 2:
        return f"expected at least 2 points, not {len(v)}", None
    pts = tuple((float(a), float(b)) for a, b in v)
    for i in range(len(pts)):
        for j in range(i):
            if pts[i] == pts[j]:
                return (f"points {j} and {i} are the same, {list(pts[i])}; expected distinct "
                        "points"), None
    return None, pts


def case_problem(case):
    """(where, what) of the first section of a checked case that lies outside the domain or takes
    a gauge's name, or None."""
    x0, x1 = case.domain.x
    y0, y1 = case.domain.y if case.case.dim == 2 else (0.0, 0.0)
    for name, pts in case.sections.items():
        where = f"[sections] {name}"
        if name in case.gauges:
            return where, ("a gauge has this name too; expected a name of its own (both become "
                           "column names)")
        for k, (px, py) in enumerate(pts):
            if not (x0 <= px <= x1 and (case.case.dim == 1 or y0 <= py <= y1)):
                at = f"point {k}, {[px, py]}," if case.case.dim == 2 else f"x = {px:g}"
                return where, (f"{at} lies outside the domain x {case.domain.x}"
                               + (f", y {case.domain.y}" if case.case.dim == 2 else "")
                               + "; expected points inside it")
    return None


def sample_points(pts, dx):
    """(px, py, wx, wy): midpoints of the pieces of each segment of polyline pts (no piece longer
    than SAMPLE_FRACTION dx) and their length times the segment's unit normal (dy, -dx) / L, so
    that Q = sum_k h_k (vx_k wx_k + vy_k wy_k) (midpoint rule). A 1D section: its point, with
    w = (1, 0)."""
    if len(pts) == 1:
        return (np.array([pts[0][0]]), np.array([0.0]), np.ones(1), np.zeros(1))
    out = []
    for (ax, ay), (bx, by) in zip(pts[:-1], pts[1:]):
        ex, ey = bx - ax, by - ay
        length = float(np.hypot(ex, ey))
        n = max(1, int(np.ceil(length / (SAMPLE_FRACTION * dx))))
        s = (np.arange(n) + 0.5) / n
        piece = length / n
        out.append((ax + s * ex, ay + s * ey, np.full(n, piece * ey / length),
                    np.full(n, -piece * ex / length)))
    return tuple(np.concatenate([o[k] for o in out]) for k in range(4))


class Sections:
    """The case's [sections]: their sample points, the discharge series (sampled with the gauges,
    every [output] gauge_every) and the volumes crossed since t = 0, checkpointed with the run."""

    def __init__(self, case):
        self.case = case
        self.names = list(case.sections)
        geo = [sample_points(case.sections[k], case.particles.spacing) for k in self.names]
        self.px, self.py, self.wx, self.wy = (np.concatenate([g[k] for g in geo]) if geo
                                              else np.zeros(0) for k in range(4))
        self.owner = np.concatenate([np.full(g[0].size, i) for i, g in enumerate(geo)]) \
            if geo else np.zeros(0, dtype=int)
        self.boxes = [(g[0].min(), g[0].max(), g[1].min(), g[1].max()) for g in geo]
        self.every = case.output.gauge_every
        self.times = []
        self.rows = []                       # Q (n_sections,) per sample
        self.next_t = 0.0
        self.volume = np.zeros(len(self.names))     # integral of Q dt since t = 0
        self.q_last = None                   # Q after the last step (for the trapezoid rule)

    def __bool__(self):
        return bool(self.names)

    def discharge(self, parts, comm):
        """Collective: Q (n_sections,) of the particles `parts` (this rank's; a Particles or a
        dict of arrays) over comm."""
        get = parts.__getitem__ if isinstance(parts, dict) else lambda k: getattr(parts, k)
        near = self._near(get)
        sub = {k: get(k)[near] for k in _FIELDS}
        if self.case.numerics.kernel_shape == "elliptic":
            sub.update({k: get(k)[near] for k in _METRIC})
        h, u, v = interpolate_global(self.case, comm, sub, self.px, self.py)
        return np.bincount(self.owner, weights=h * (u * self.wx + v * self.wy),
                           minlength=len(self.names))

    def _near(self, get):
        """This rank's particles whose kernel or images can reach a sample point: within the
        largest kernel support of a line's bounding box or of a side of the domain."""
        x, y, hsml = get("x"), get("y"), get("hsml")
        if x.size == 0:
            return np.zeros(0, dtype=bool)
        if self.case.numerics.kernel_shape == "elliptic":
            m = np.column_stack([get(k) for k in _METRIC])
            inv, amax = np.empty((x.size, 3)), np.empty(x.size)
            inverse_metric(m, inv, amax)
            reach = 2.0 * float((hsml * amax).max())
        else:
            reach = 2.0 * float(hsml.max())
        reach *= 1.0 + 1e-9
        d = self.case.domain
        keep = (x < d.x[0] + reach) | (x > d.x[1] - reach)
        if self.case.case.dim == 2:
            keep |= (y < d.y[0] + reach) | (y > d.y[1] - reach)
        for bx0, bx1, by0, by1 in self.boxes:
            keep |= ((x > bx0 - reach) & (x < bx1 + reach) & (y > by0 - reach)
                     & (y < by1 + reach))
        return keep

    def update(self, sim, dt=0.0):
        """Collective, after every step (dt its length; 0 at t = 0): Q now, the volume that
        crossed since the last step, and a sample of the series when one is due."""
        if not self.names:
            return
        q = self.discharge(sim.state, sim.domain.comm)
        if self.q_last is not None and dt > 0.0:
            self.volume += 0.5 * (self.q_last + q) * dt
        self.q_last = q
        if sim.t >= self.next_t * (1 - 1e-12) or self.every == 0:
            self.times.append(float(sim.t))
            self.rows.append(q)
            if self.every > 0:
                while self.next_t <= sim.t * (1 + 1e-12):
                    self.next_t += self.every

    def arrays(self):
        """(times (n,), Q (n, n_sections))."""
        if not self.rows:
            return np.zeros(0), np.zeros((0, len(self.names)))
        return np.array(self.times), np.stack(self.rows)

    def summary(self):
        """What run.json reports: the volume that crossed each section since t = 0 [m^3; in 1D
        m^2], positive as Q."""
        if not self.names:
            return {}
        return {"section_volumes": {k: float(v) for k, v in zip(self.names, self.volume)}}

    def write(self, out):
        """sections.csv: time, then Q of each section (columns <name>_Q). Rank 0 only."""
        if not self.names:
            return []
        t, q = self.arrays()
        table = np.column_stack([t, q]) if t.size else np.zeros((0, 1 + len(self.names)))
        cols = ["time"] + [f"{k}_Q" for k in self.names]
        csv = Path(out) / "sections.csv"
        with atomic_path(csv) as tmp:
            np.savetxt(tmp, table, delimiter=",", header=",".join(cols), comments="", fmt="%.12g")
        return [csv]

    def state(self):
        t, q = self.arrays()
        return dict(times=t, values=q, volume=self.volume.copy(),
                    q_last=np.zeros(0) if self.q_last is None else self.q_last,
                    next_t=self.next_t)

    def restore(self, st):
        self.times = [float(v) for v in st["times"]]
        self.rows = [np.asarray(r, dtype=float) for r in st["values"]]
        self.next_t = float(st["next_t"])
        vol, q = np.asarray(st["volume"], dtype=float), np.asarray(st["q_last"], dtype=float)
        if vol.size == len(self.names):
            self.volume = vol.copy()
        self.q_last = q.copy() if q.size == len(self.names) else None


def read_sections_csv(path):
    """(names, times, Q (n, n_sections)) of a sections.csv."""
    path = Path(path)
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2).reshape(-1, len(header))
    return [c[:-2] for c in header[1:]], data[:, 0], data[:, 1:]
