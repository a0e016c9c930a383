"""Boundaries: the sides of the domain and the interior obstacles. Each side is one object of a
small set of kinds (parsw/sides.py: wall, periodic, open; parsw/buffers.py: the buffer sides), owning everything that kind of side does: the images or buffer particles it
adds to the ghosts (parallel/ghosts.py asks it), what it does to particles after a step
(reflection off a wall, the periodic wrap, particles entering from a buffer or leaving through
an open side), how it reads in sampling (walls: mirror images) and its share of the volume
ledger.

  wall      reflecting: mirror images within reach, particles kept a quarter spacing off it
  periodic  with its partner side: images shifted by the period, particles wrap
  open      water runs on past the side (a truncated kernel); particles beyond it stay
  inflow    a discharge Q(t) [m^3/s; 1D: q(t), m^2/s] enters (optionally with an imposed depth:
            supercritical inflow)
  stage     the surface elevation eta(t) is imposed, the velocity from the outgoing Riemann
            invariant (water enters or leaves as the stage says)
  wave      an incident wave eta(t) over still water at `level` enters; what comes back leaves
            without reflection, and after the series ends the side goes on absorbing
  outflow   water leaves: transmissive (the interior state copied), or at a fixed stage, or
            absorbing towards still water at `level`

Sides come from `[domain] x_lo, x_hi` and, in 2D, `y_lo, y_hi` (or `y_sides` for both); the
buffer sides' values from `[boundary.<side>]` tables (parsw/config.py)."""
import numpy as np

from parsw.buffers import (SIDE_KEYS, SIDE_NAMES, BufferSide, Inflow, Outflow, Stage, Wave,
                           blocking, sample_times, series_max, side_values)
from parsw.lattice import wall_gap
from parsw.obstacles import obstacles_of
from parsw.sides import Open, Periodic, Side, Wall

__all__ = ["SIDE_KEYS", "SIDE_KINDS", "BUFFER_KINDS", "SIDE_NAMES", "Boundaries", "boundaries_of",
           "sampling_images", "Side", "Open", "Wall", "Periodic", "BufferSide", "Inflow",
           "Stage", "Wave", "Outflow", "blocking", "sample_times", "series_max", "side_values"]


SIDE_KINDS = {"wall": Wall, "open": Open, "periodic": Periodic, "inflow": Inflow,
              "stage": Stage, "wave": Wave, "outflow": Outflow}
BUFFER_KINDS = tuple(k for k, c in SIDE_KINDS.items() if issubclass(c, BufferSide))


def sampling_images(case, pts, cell):
    """The images every side of the case adds in point sampling (x sides, then y sides, so that
    corners get images of images): Side.sample_images of each side's kind."""
    d = case.domain
    for axis, names, (lo, hi) in ((0, ("x_lo", "x_hi"), d.x),) + (
            ((1, ("y_lo", "y_hi"), d.y),) if case.case.dim == 2 else ()):
        for end, name in enumerate(names):
            pts = SIDE_KINDS[getattr(d, name)].sample_images(pts, axis, end, lo, hi, cell)
    return pts


class Boundaries:
    """The sides (x_lo, x_hi; y_lo, y_hi in 2D, else None) and the interior obstacles
    (parsw.obstacles.Obstacles or None) of a case."""

    def __init__(self, x_lo, x_hi, y_lo=None, y_hi=None, obstacles=None, gap=0.0):
        self.x_lo, self.x_hi, self.y_lo, self.y_hi = x_lo, x_hi, y_lo, y_hi
        self.obstacles = obstacles
        self.gap = gap
        self.case = None
        self._probe_bed = None          # the bed at the buffer sides' probe lines (update)

    @property
    def sides(self):
        return [s for s in (self.x_lo, self.x_hi, self.y_lo, self.y_hi) if s is not None]

    @property
    def buffers(self):
        """The buffer sides, in side order."""
        return [s for s in self.sides if isinstance(s, BufferSide)]

    @property
    def x_period(self):
        """(x_lo, x_hi) when the x ends are periodic, else None."""
        return self.period(0)

    def period(self, axis):
        """(lo, hi) of the axis (0: x, 1: y) when its sides are periodic, else None."""
        lo = self.x_lo if axis == 0 else self.y_lo
        return (lo.lo, lo.hi) if lo is not None and lo.kind == "periodic" else None

    @property
    def y_range(self):
        return self.range(1)

    def range(self, axis):
        """(lo, hi) of the sides of an axis ((0, 0) for the y of a 1D channel)."""
        lo, hi = (self.x_lo, self.x_hi) if axis == 0 else (self.y_lo, self.y_hi)
        return (lo.at, hi.at) if lo is not None else (0.0, 0.0)

    def across(self, axis):
        """Whether the axis has sides (a 1D channel has none in y)."""
        return (self.x_lo if axis == 0 else self.y_lo) is not None

    def confine(self, p):
        """After a step: walls reflect, obstacles push out the particles in or too close to them,
        periodic sides wrap (y, then x)."""
        for side in self.sides:
            side.reflect(p, self.gap)
        if self.obstacles:
            self.obstacles.push_out(p.x, p.y, p.vx, p.vy, self.gap)
        for side in (self.y_lo, self.x_lo):
            if side is not None:
                side.wrap(p)

    # ------------------------------------------------------------------ buffer sides
    def bind(self, case, bed):
        """Set up the buffer sides over the case's lattice and bed (Simulation, once)."""
        self.case = case
        for s in self.buffers:
            s.bind(case, bed, self.obstacles)

    def rest(self, level):
        for s in self.buffers:
            s.rest(level)

    def realign(self):
        for s in self.buffers:
            s.realign()

    def past_open(self, x, y):
        """Mask of the points past an open side (water that ran out of the domain)."""
        m = np.zeros(np.shape(x), bool)
        for s in self.sides:
            if s.kind == "open" and np.isfinite(s.at):
                c = x if s.axis == 0 else y
                m |= (c < s.at) if s.end == 0 else (c > s.at)
        return m

    def cfl_time(self, g):
        """min l0 / (sqrt(g h_B) + |v_B|) over the wet buffer columns (inf without): water that is
        about to come in limits the step too (a dry start has no particle yet)."""
        t = np.inf
        for s in self.buffers:
            wet = s.h > 0.0
            if wet.any():
                t = min(t, float(np.min(s.l0 / (np.sqrt(g * s.h[wet]) + np.abs(s.vn[wet])
                                                   + np.abs(s.vt[wet])))))
        return t

    def in_transit(self):
        """The volume the buffer sides owe the fluid (BufferSide.carry): let in by their series,
        not yet carried by a particle (the same on every rank)."""
        return float(sum(s.owed for s in self.buffers))

    def coming_time(self, t, t_end, g):
        """The smallest BufferSide.coming_time: the step for the water the sides will bring
        over [t, t_end] when no water limits it yet (inf: none will come)."""
        return min((s.coming_time(t, t_end) for s in self.buffers), default=np.inf)

    def update(self, p, bed_at, t, sample, share, bed_points=None):
        """The buffer state of every buffer side at time t from the fluid next to it (collective:
        one sum of interpolation sums over the ranks, the result shared from rank 0 so that
        every rank holds the same state). bed_at(x, y): the (corrected) bed elevation, which
        with the depth gives the owned particles' surface elevation; bed_points(x, y): the
        same at the probe lines, given alike on every rank (collective, read once);
        sample(p, px, py, eta, bed): (depth, vx, vy, eta) at the points from every rank's
        particles p (sampling.interpolate_global, the surface capped); share(a): a float array
        broadcast in place from rank 0."""
        sides = self.buffers
        if not sides:
            return
        # only the particles that can reach a probe line (the sums cost O(particles) otherwise)
        if p.n:
            w = 2.0 * float(p.hsml.max()) * (1.0 if self.case.case.dim == 1 or
                                             self.case.numerics.kernel_shape != "elliptic"
                                             else self.case.numerics.axis_ratio_max)
            near = np.zeros(p.n, bool)
            for s in sides:
                c = p.x if s.axis == 0 else p.y
                near |= np.abs(c - s.probe) <= w
            p = p.subset(np.flatnonzero(near))
        eta = p.depth + bed_at(p.x, p.y)
        pts = [s.points(s.probe) for s in sides]
        px = np.concatenate([a for a, _ in pts])
        py = np.concatenate([b for _, b in pts])
        if self._probe_bed is None:        # the probe lines and the bed under them are fixed
            self._probe_bed = (bed_points or bed_at)(px, py)
        # the surface past the water's edge no higher than the water's own (sampling.py): a
        # column beyond a shoreline on a rising bank reads dry, not the kernel's tail as depth
        h, u, v, e = sample(p, px, py, eta, self._probe_bed)
        states, k = [], 0
        for s in sides:
            n = s.tang.size
            sl = slice(k, k + n)
            k += n
            wet = h[sl] > s.wet
            hi = np.where(wet, np.maximum(e[sl] - s.b, 0.0), 0.0)
            un, ut = (u[sl], v[sl]) if s.axis == 0 else (v[sl], u[sl])
            vi = np.where(wet, s.inward * un, 0.0)
            ti = np.where(wet, ut, 0.0) if s.dim == 2 else np.zeros(n)
            states.append(np.column_stack(s.target(t, hi, vi, ti)))
        flat = np.ascontiguousarray(np.concatenate(states))
        share(flat)
        k = 0
        for s in sides:
            n = s.tang.size
            s.set_state(flat[k:k + n, 0], flat[k:k + n, 1], flat[k:k + n, 2])
            s.refill()                    # rows where a column got wet (and at the start)
            k += n

    def exchange(self, fields, dt, next_gid, strips, time=None):
        """Water through the buffer sides over a step of dt (collective). Owned particles (the
        dict of fields that migrates) that crossed a buffer side outwards leave the fluid and
        join that side's buffer (booked as volume out; every rank's leavers are gathered so
        that all ranks keep the same buffers); buffer particles that crossed it inwards become
        particles of the rank that owns their place (booked as volume in; global ids from
        next_gid on in side and buffer order, the same whatever the strips; strip_axis: the
        axis the strips are cut along). A side whose series fixes the volume let in (an
        inflow's discharge: BufferSide.due over the step [time, time + dt]) gives its
        entering rows exactly that volume, any not yet carried waiting for the next rows
        (BufferSide.carry). Returns (fields, particles created over all ranks, volume in,
        volume out) (the volumes this rank's). strips: the Domain (its axis, allgather, which
        sides this rank holds and which places it owns)."""
        sides = self.buffers
        strip_axis = strips.axis
        x, y = fields["x"], fields["y"]
        for s in sides:
            s.relax(fields)
        gone = np.zeros(x.size, bool)
        lefts = []
        for s in sides:
            m = s.crossed(x, y) & ~gone
            gone |= m
            c, t = (x, y) if s.axis == 0 else (y, x)
            lefts.append(np.column_stack([np.abs(c[m] - s.at), t[m], fields["volume"][m],
                                          fields["depth"][m], fields["hsml"][m]]))
        v_out = float(fields["volume"][gone].sum())
        if gone.any():
            keep = ~gone
            fields = {k: a[keep] for k, a in fields.items()}
        if strips.size > 1:
            every = strips.allgather(lefts)
            lefts = [np.concatenate([r[k] for r in every]) for k in range(len(sides))]
        new, n_created = [], 0
        for s, lv in zip(sides, lefts):
            come = s.advance(dt, dict(s=lv[:, 0], t=lv[:, 1], m=lv[:, 2], h=lv[:, 3], l=lv[:, 4]))
            if time is not None and s.due(time, time) is not None:
                s.carry(come, time, dt)
            n = come["s"].size
            if n == 0:
                continue
            order = np.arange(n_created, n_created + n)
            n_created += n
            px, py = s.place(-come["s"], come["t"])
            mine = (np.full(n, strips.holds(s)) if s.axis == strip_axis
                    else strips.owns(px if strip_axis == 0 else py))
            if mine.any():
                new.append((s, {k: v[mine] for k, v in come.items()}, px[mine], py[mine],
                            next_gid + order[mine]))
        v_in = 0.0
        if new:
            add = {k: [] for k in fields}
            for s, c, px, py, gid in new:
                n = px.size
                d = s.dim
                vx, vy = s.velocity(c["c"])
                v_in += float(c["m"].sum())
                row = dict(x=px, y=py if d == 2 else np.zeros(n), vx=vx, vy=vy, volume=c["m"],
                           hsml_coef=c["l"] * c["h"] ** (1.0 / d), depth=c["h"].copy(),
                           hsml=c["l"].copy(), alpha=d * c["h"], mxx=np.ones(n), mxy=np.zeros(n),
                           myy=np.ones(n), gid=gid.astype(np.int64))
                for k, a in fields.items():
                    if k in row:
                        add[k].append(row[k])
                    else:        # carried stage data (accelerations, rates): 0 for new particles
                        add[k].append(np.zeros((n,) + a.shape[1:], a.dtype))
            fields = {k: np.concatenate([fields[k]] + add[k]).astype(fields[k].dtype)
                      for k in fields}
        return fields, n_created, v_in, v_out

    def state(self):
        """The buffer sides' state (JSON-able; a checkpoint carries it)."""
        return {s.name: s.state() for s in self.buffers}

    def restore(self, state):
        for s in self.buffers:
            if s.name not in state:
                raise ValueError(f"no state for the {s.kind} side {s.name}")
            s.restore(state[s.name])


def boundaries_of(case):
    """The Boundaries of a case ([domain] sides, [boundary.<side>] values, [obstacles], the
    wall gap)."""
    d = case.domain
    x0, x1 = d.x

    def side(kind, axis, end, lo, hi):
        if kind == "periodic":
            s = Periodic(axis, end, lo, hi)
        elif kind in BUFFER_KINDS:
            name = SIDE_NAMES[axis, end]
            s = SIDE_KINDS[kind](axis, end, (lo, hi)[end], side_values(case, name))
        else:
            s = SIDE_KINDS[kind](axis, end, (lo, hi)[end])
        s.name = SIDE_NAMES[axis, end]
        return s

    x_lo, x_hi = side(d.x_lo, 0, 0, x0, x1), side(d.x_hi, 0, 1, x0, x1)
    y_lo = y_hi = None
    if case.case.dim == 2:
        y0, y1 = d.y
        y_lo, y_hi = side(d.y_lo, 1, 0, y0, y1), side(d.y_hi, 1, 1, y0, y1)
    return Boundaries(x_lo, x_hi, y_lo, y_hi, obstacles_of(case), wall_gap(case))
