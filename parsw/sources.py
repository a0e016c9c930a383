"""Water that enters inside the domain: sources (a discharge Q(t) over a disc or a polygon,
`[sources.<name>]`) and rain (`[rain]`, parsw/rain.py), with the losses to infiltration.

Both come to the ground over a zone (parsw/zones.py): the case's lattice nodes k (the initial lattice's, spacing
dx, dy, node area w = dx dy; dx in 1D) inside the area, clear of the obstacles. Over a step
[t, t + dt] node k receives the volume v_k = f_k int_t^{t+dt} s(t') dt' (s the series, its
interpolant integrated exactly: parsw/series.py; a source: f_k = 1 / N over its N nodes, so
that sum_k v_k = int Q dt; rain: f_k = w r_k, r_k the node's intensity). Where it goes:

  dry ground  a node outside every particle's kernel support (2 l_i / dx cells around the
              particle's lattice cell, rounded up, at least K = floor(2 l0 / dx), at most
              REACH K) keeps what it receives (its held volume H_k); once H_k reaches
              m* = w h* / S (a lattice particle of depth h* = max(new_depth,
              particles.wet_depth); S the lattice sum, parsw/lattice.py) a particle of volume
              H_k is made at rest on the node, and H_k = 0;
  wet ground  the volume of the covered nodes (and what they held) goes to the particles in the
              zone, particle i getting the share rho_i a_i / sum_j rho_j a_j, a_i = m_i / h_i
              its planform area and rho_i the zone's weight at the particle (a source: 1 inside
              its area; rain: the intensity there). With no particle in the zone it stays held.

The water brings no momentum (the shallow-water equations with rain or a source have it in the
mass equation alone): m v is kept, v scaled by m / (m + dm); C = l0 h0^(1/d) (l = C h^(-1/d))
scales with m^(1/d). A fed particle wider than SPLIT cells (m / h > SPLIT w: volumes grow along
the flow as the discharge does) is split in two (Feeds._split). Infiltration at a rate f
(`[rain] infiltration`) takes f a_i dt from each particle, never below m* (a film of depth h*
stays), and f w dt from what a dry node of the rain holds. The step (Simulation.time_step)
keeps the relative volume the feeds give per step below CFL x DEPTH_RATE, and before any water
no node receives more than m* in a step.

The held volumes, the node coverage and the shares' denominators are global (one sum over the
ranks per step), so every rank holds the same H_k and the particles made, with their global ids
(from the next free id, in zone and node order), are the same whatever the rank count; each is
made by the rank whose strip holds its node. The volume ledger books the volume fallen (sources,
rain: sum_k v_k), the volume infiltrated and the volume held (Simulation.volume_ledger):
stored + held = initial + in - out + remapped + sources + rain - infiltration.

A case without sources, rain or infiltration has no Feeds (feeds_of returns None) and does no
work for them."""
from pathlib import Path

import numpy as np

from parsw.kernels.smoothing import KERNEL_IDS
from parsw.lattice import column_index, initial_hsml, lattice_sum, row_index, spacing, wall_gap
from parsw.obstacles import inside_polygon, obstacles_of
from parsw.rain import infiltration_rate, rain_zone
from parsw.series import read_series
from parsw.zones import Zone, new_depth, zone_nodes

AREA_MIN = 1e-300       # a particle's depth floor in its planform area m / h
SPLIT = 2.0             # a fed particle wider than this many lattice cells is split in two
# the fewest lattice nodes a source may hold (1D, 2D): a particle and its neighbours (a particle
# alone has no depth gradient to spread by, and its summation depth degenerates)
NODES_MIN = {1: 3, 2: 9}


def source_check(v):
    """A [sources.<name>] value (named_tables.read_sources checks its keys)."""
    return isinstance(v, dict)


source_check.expected = ("a table {center = [x, y], radius = r, discharge = Q} or {polygon = "
                         "[[x, y], ...], discharge = Q}")


def in_area(spec, x, y, dim):
    """Mask of the points inside a source's area: a disc (2D) or an interval (1D) of `center`,
    `radius`, or a `polygon`."""
    if "polygon" in spec:
        return inside_polygon(np.asarray(spec["polygon"], float), np.asarray(x, float),
                              np.asarray(y, float))
    cx, cy = centre(spec, dim)
    if dim == 1:
        return np.abs(np.asarray(x) - cx) <= spec["radius"]
    return np.hypot(np.asarray(x) - cx, np.asarray(y) - cy) <= spec["radius"]


def centre(spec, dim):
    """(x, y) of a disc source's centre (1D: the interval's middle, y = 0)."""
    c = spec["center"]
    return (float(c), 0.0) if dim == 1 else (float(c[0]), float(c[1]))


def area_of(spec, dim):
    """((x_lo, y_lo), (x_hi, y_hi)): the box around a source's area (y 0 in 1D)."""
    if "polygon" in spec:
        pts = np.asarray(spec["polygon"], float)
        return tuple(pts.min(axis=0)), tuple(pts.max(axis=0))
    (cx, cy), r = centre(spec, dim), spec["radius"]
    if dim == 1:
        return (cx - r, 0.0), (cx + r, 0.0)
    return (cx - r, cy - r), (cx + r, cy + r)


class Feeds:
    """The sources and the rain of a run (Zones, in the case's order: sources, then rain) and
    the infiltration rate [m/s] on wet ground (with its film threshold m*)."""

    def __init__(self, zones, infiltration=0.0, film=0.0):
        self.zones = zones
        self.infiltration = float(infiltration)
        self.film = float(film)

    def rate_time(self, rise):
        """The step in which the water the feeds gave last (relative to the water it went to:
        d ln m / dt of the fastest-filling particle, and of each zone as a whole) raises no
        volume by more than the fraction `rise` (inf before any)."""
        rate = getattr(self, "rate", 0.0)
        return rise / rate if rate > 0.0 else np.inf

    def coming_time(self, t, t_end):
        """The step of a run with no water yet: a node receives at most m* per step."""
        return min((z.coming_time(t, t_end) for z in self.zones), default=np.inf)

    def held(self):
        """The volume held on dry ground now (the same on every rank)."""
        return float(sum(z.held.sum() for z in self.zones))

    def apply(self, fields, t, dt, next_gid, strips, case=None):
        """The water of [t, t + dt] given to the owned particles (the dict of fields that
        migrates; volumes changed in place) and to the dry nodes, and the particles made there
        (appended to fields on the rank whose strip holds them). Collective over `strips` (the
        Domain: its rank, size, sums and allgather, and which places it owns). Returns
        (fields, particles made over all ranks, {ledger entry: this rank's share})."""
        rank, size = strips.rank, strips.size
        x, y, vol, dep = fields["x"], fields["y"], fields["volume"], fields["depth"]
        area = vol / np.maximum(dep, AREA_MIN)
        case = case or self.case
        ci, cj = column_index(case, x), row_index(case, y)
        weights = [z.weight(x, y) for z in self.zones]
        loc = np.concatenate([z.occupancy(ci, cj, fields["hsml"]) for z in self.zones]
                             + [np.array([float((w * area).sum()) for w in weights]
                                         + [float(vol[w > 0.0].sum()) for w in weights])])
        tot = strips.sum_array(loc) if size > 1 else loc
        nz = len(self.zones)
        sums, zone_volumes = tot[tot.size - 2 * nz:tot.size - nz], tot[tot.size - nz:]
        root = 1.0 if rank == 0 else 0.0
        booked = {}
        gain = np.zeros(vol.size)
        made, off = [], 0
        self.rate = 0.0
        for z, w, total, held_by in zip(self.zones, weights, sums, zone_volumes):
            counts = tot[off:off + z.cells]
            off += z.cells
            v = z.factor * z.series.integral(t, t + dt)
            booked[z.book] = booked.get(z.book, 0.0) + root * float(v.sum())
            cov = z.covered(counts)
            if total > 0.0:          # wet ground: the covered nodes' water to the particles
                wet = float(v[cov].sum() + z.held[cov].sum())
                z.held[cov] = 0.0
                gain += wet * (w * area) / total
            else:
                z.held[cov] += v[cov]
            dry = ~cov
            z.held[dry] += v[dry]
            if z.loss > 0.0:
                lost = np.minimum(z.held[dry], z.loss * z.w * dt)
                z.held[dry] -= lost
                booked["infiltration"] = booked.get("infiltration", 0.0) + root * float(lost.sum())
            new = np.flatnonzero(dry & (z.held >= z.threshold))
            if new.size:
                made.append((z, new, z.held[new].copy()))
                held_by += float(made[-1][2].sum())
                z.held[new] = 0.0
            # the zone's water over the water in it now, per second (the next step's limit)
            if dt > 0.0 and held_by > 0.0:
                self.rate = max(self.rate, float(v.sum()) / dt / (held_by + float(v.sum())))
        if dt > 0.0 and vol.size:
            self.rate = max(self.rate, float(np.max(gain / np.maximum(vol, AREA_MIN))) / dt)
        before = vol.copy()
        vol += gain
        # the water added brings no momentum (it falls or wells up): m v kept
        fed = gain > 0.0
        if fed.any():
            keep = before[fed] / vol[fed]
            fields["vx"][fed] *= keep
            fields["vy"][fed] *= keep
        if self.infiltration > 0.0:
            lost = np.minimum(self.infiltration * area * dt, np.maximum(vol - self.film, 0.0))
            vol -= lost
            booked["infiltration"] = booked.get("infiltration", 0.0) + float(lost.sum())
        # a particle's smoothing length follows its volume, l = C h^(-1/d) with C ~ m^(1/d)
        changed = vol != before
        if changed.any():
            c = fields["hsml_coef"]
            c[changed] *= (vol[changed] / before[changed]) ** (1.0 / case.case.dim)
        n_made = int(sum(k.size for _, k, _ in made))
        if n_made:
            fields = self._make(fields, made, strips, next_gid)
        grown = np.zeros(fields["x"].size, bool)      # (the particles just made come last)
        grown[:gain.size] = fed
        fields, n_split = self._split(fields, grown, next_gid + n_made, strips, case)
        return fields, n_made + n_split, booked

    def _split(self, fields, fed, next_gid, strips, case):
        """Particles the feeds made larger than SPLIT lattice cells (planform area m / h > SPLIT
        w) are split in two of half the volume (C scaled by 2^(-1/d)), a quarter of their
        extent (a / 4 in 1D, sqrt(a) / 4 in 2D) before and behind their own place along their
        velocity (along x at rest), each with the parent's depth and velocity; the one behind
        keeps the parent's id, the one ahead takes the next free id in the order of the
        parents' ids over all ranks. Not where a half would leave the domain or enter an
        obstacle's gap. Returns (fields, particles added over all ranks)."""
        z = self.zones[0] if self.zones else None
        if z is None:
            return fields, 0
        x, y, vol, dep = fields["x"], fields["y"], fields["volume"], fields["depth"]
        area = vol / np.maximum(dep, AREA_MIN)
        big = np.flatnonzero(fed & (area > SPLIT * z.w))
        d = case.case.dim
        ax = ay = bx = by = np.empty(0)
        if big.size:
            speed = np.hypot(fields["vx"][big], fields["vy"][big])
            ex = np.where(speed > 0.0, fields["vx"][big] / np.where(speed > 0.0, speed, 1.0), 1.0)
            ey = np.where(speed > 0.0, fields["vy"][big] / np.where(speed > 0.0, speed, 1.0), 0.0)
            if d == 1:
                ex, ey = np.sign(ex) + (ex == 0.0), np.zeros(big.size)
            step = 0.25 * (area[big] if d == 1 else np.sqrt(area[big]))
            ax, ay = x[big] + step * ex, y[big] + step * ey
            bx, by = x[big] - step * ex, y[big] - step * ey
            ok = self._inside(case, ax, ay) & self._inside(case, bx, by)
            big, ax, ay, bx, by = big[ok], ax[ok], ay[ok], bx[ok], by[ok]
        parents = fields["gid"][big]
        every = np.concatenate(strips.allgather(parents)) if strips.size > 1 else parents
        if every.size == 0:
            return fields, 0
        order = np.searchsorted(np.sort(every), parents)
        add = {k: a[big].copy() for k, a in fields.items()}
        add["x"], add["y"] = ax, ay
        add["gid"] = (next_gid + order).astype(np.int64)
        x[big], y[big] = bx, by
        vol[big] *= 0.5
        add["volume"] = vol[big].copy()
        fields["hsml_coef"][big] *= 0.5 ** (1.0 / d)
        add["hsml_coef"] = fields["hsml_coef"][big].copy()
        return {k: np.concatenate([fields[k], add[k]]).astype(fields[k].dtype)
                for k in fields}, int(every.size)

    def _inside(self, case, x, y):
        """Mask of the points inside the domain and clear of the obstacles' gap."""
        x0, x1 = case.domain.x
        ok = (x > x0) & (x < x1)
        if case.case.dim == 2:
            y0, y1 = case.domain.y
            ok &= (y > y0) & (y < y1)
            if case.obstacles:
                if getattr(self, "_obstacles", None) is None:
                    self._obstacles = obstacles_of(case)
                ok &= self._obstacles.clear(x, y, wall_gap(case))
        return ok

    @staticmethod
    def _make(fields, made, strips, next_gid):
        """Particles at rest on the nodes made wet, of volumes m (depth m S / w on the lattice),
        those of this rank's strip appended to fields (carried stage data 0)."""
        add = {k: [] for k in fields}
        order = 0
        for z, k, m in made:
            gid = next_gid + order + np.arange(k.size, dtype=np.int64)
            order += k.size
            px, py = z.x[k], z.y[k]
            mine = strips.owns(px if strips.axis == 0 else py)
            if not mine.any():
                continue
            n = int(mine.sum())
            h = m[mine] * z.norm / z.w
            d = z.dim
            row = dict(x=px[mine], y=py[mine], vx=np.zeros(n), vy=np.zeros(n), volume=m[mine],
                       hsml_coef=z.l0 * h ** (1.0 / d), depth=h.copy(), hsml=np.full(n, z.l0),
                       alpha=d * h, mxx=np.ones(n), mxy=np.zeros(n), myy=np.ones(n),
                       gid=gid[mine])
            for key, a in fields.items():
                add[key].append(row[key] if key in row
                                else np.zeros((n,) + a.shape[1:], a.dtype))
        if not add["x"]:
            return fields
        return {k: np.concatenate([fields[k]] + add[k]).astype(fields[k].dtype) for k in fields}

    def state(self):
        """What a checkpoint carries: the volume each zone's nodes hold (JSON-able)."""
        return {z.name: z.state() for z in self.zones}

    def restore(self, state):
        for z in self.zones:
            if z.name not in state:
                raise ValueError(f"no held water for {z.name}")
            z.restore(state[z.name])


def source_zone(case, name, spec):
    """The Zone of `[sources.<name>]`: its nodes, each 1 / N of the discharge."""
    dim = case.case.dim
    x, y = zone_nodes(case, lambda a, b: in_area(spec, a, b, dim))
    q = read_series(spec["discharge"], Path(case.path).parent, f"[sources.{name}] discharge")

    def weight(px, py):
        return in_area(spec, px, py, dim).astype(np.float64)

    return Zone(case, f"[sources.{name}]", "sources", x, y, np.full(x.size, 1.0 / max(x.size, 1)),
                q, weight, new_depth(case, spec.get("new_depth")))


def feeds_of(case):
    """The Feeds of a case, or None when it has no source, no rain and no infiltration."""
    zones = [source_zone(case, name, spec) for name, spec in case.sources.items()]
    rain = rain_zone(case)
    if rain is not None:
        zones.append(rain)
    f = infiltration_rate(case)
    if not zones and f <= 0.0:
        return None
    feeds = Feeds(zones, f, _film(case))
    feeds.case = case
    return feeds


def _film(case):
    """m* of the rain's new_depth: the volume infiltration leaves a particle."""
    dx, dy = spacing(case)
    norm = lattice_sum(KERNEL_IDS[case.numerics.kernel], case.case.dim, initial_hsml(case), dx, dy)
    w = dx * dy if case.case.dim == 2 else dx
    return w * new_depth(case, case.rain.new_depth) / norm


__all__ = ["Feeds", "feeds_of", "source_zone", "in_area", "area_of", "source_check"]
