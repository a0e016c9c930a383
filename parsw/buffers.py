"""Buffer sides: inflow, stage, wave and outflow (physics.md 6, after Vacondio et al. 2012).

A buffer zone a
kernel support deep outside the side holds particles carrying the face state (depth h_B, normal
and tangential velocity), so that the fluid next to the side has full kernel support. Buffer
particles move with their column's normal velocity; those that cross the side inwards become
fluid (booked as volume in); fluid that crosses it outwards leaves the domain (booked as volume
out) and joins the buffer, so no row ever appears at the side itself; lattice rows appear only at
the buffer's outer end, and buffer particles past its depth are dropped. The unimposed variable
comes from the Riemann invariant carried by the outgoing characteristic, R- = v_n - 2 sqrt(g h)
(v_n the inward normal velocity), read from the fluid PROBE l0 inside the side:
  imposed v_n:  sqrt(h_B) = sqrt(h_I) + (v_n - v_I) / (2 sqrt g)
  imposed h_B:  v_n = v_I + 2 sqrt(g) (sqrt(h_B) - sqrt(h_I))
  incident wave over still depth d: R+ = 4 sqrt(g (d + eta)) - 2 sqrt(g d) (a simple wave into
            still water), h_B = ((R+ - R-) / 4)^2 / g, v_n = (R+ + R-) / 2
  supercritical outflow (v_I < -sqrt(g h_I)): everything copied from the interior; an inflow
            whose invariant gives supercritical water: the critical depth of its unit discharge.
The interior depth is the interior surface elevation over the bed at the side, h_I = eta_I - b,
so still water over a sloping bed reads as still. Two devices make the fluid take on the face
state, which it would otherwise feel only as a pressure through one kernel support (a stage
alone holds the interior some centimetres off the face depth): the fluid within RELAX l0 of the side is relaxed towards the
face's normal velocity, and a buffer that imposes a depth carries 2 face - interior (a
ghost cell for a Dirichlet value). A transmissive outflow reads its interior beyond that layer.
The buffer state is one per lattice column along the side, updated once per step from global
sums (the same on every rank), so buffers and entering particles are the same whatever the
strips.

Their values come from `[boundary.<side>]` tables (SIDE_KEYS; parsw/config.py)."""
from pathlib import Path

import numpy as np

from parsw.kernels.smoothing import KERNEL_IDS
from parsw.lattice import axes, initial_hsml, lattice_sum, spacing, wall_gap
from parsw.obstacles import Obstacles
from parsw.series import read_series
from parsw.sides import Side

SKIN = 0.1          # as parallel/ghosts.SKIN: the buffer is deep enough for l up to 2 l0 (1 + SKIN)
RELAX = 4.0         # the fluid within RELAX l0 (two kernel supports) of a buffer side is relaxed to the face state
PROBE = 2.0         # the interior state is read PROBE l0 (and half a spacing) inside a buffer side
CARRY = (0.5, 2.0)  # the range of the scale on an entering row's volume (BufferSide.carry)


class Buffer:
    """Buffer particles a rank adds to its local arrays (after the ghosts from the neighbour
    strips, before the boundary images: walls image buffers at corners). x, y and `values`:
    name -> array (n,) or (n, k) of every field the physics gathers (GhostPlan.gather)."""

    def __init__(self, x, y, values):
        self.x, self.y, self.values = x, y, values

    @property
    def n(self):
        return self.x.size

    @staticmethod
    def join(parts):
        parts = [b for b in parts if b.n]
        if not parts:
            return None
        if len(parts) == 1:
            return parts[0]
        return Buffer(np.concatenate([b.x for b in parts]), np.concatenate([b.y for b in parts]),
                      {k: np.concatenate([b.values[k] for b in parts]) for k in parts[0].values})


class BufferSide(Side):
    """A side with a buffer zone (module docstring). Subclasses define `target`, the buffer
    state from the time and the interior state next to the side."""
    kind = None
    surface = True          # the face state fixes the surface (False: the depth) beyond it
    imposes = True          # the face state is imposed on the fluid next to the side (relax)
    probe_l0 = PROBE        # where the interior is read, in l0 inside the side

    def __init__(self, axis, end, at, params):
        super().__init__(axis, end, at)
        self.inward = 1.0 if end == 0 else -1.0
        self.params = params
        self.tang = None

    # ------------------------------------------------------------------ set-up
    def bind(self, case, bed, obstacles=None):
        """Lattice columns along the side, the bed under them, the buffer depth in rows, and
        the columns an obstacle blocks (`blocked`: no water enters or sits there)."""
        xs, ys, dx, dy = axes(case)
        self.dim = case.case.dim
        if self.axis == 0:
            self.tang = ys.copy()
            self.dn, self.width_t = dx, (dy if self.dim == 2 else 1.0)
        else:
            self.tang = xs.copy()
            self.dn, self.width_t = dy, dx
        dxs, dys = spacing(case)
        self.area = dxs * dys if self.dim == 2 else dxs
        self.l0 = initial_hsml(case)
        self.norm = lattice_sum(KERNEL_IDS[case.numerics.kernel], self.dim, self.l0, dxs, dys)
        self.g = case.numerics.gravity
        self.wet = case.particles.wet_depth
        self.rows = buffer_rows(self.l0, self.dn)
        px, py = self.points(self.at)
        self.bed = None if bed.flat else bed
        self.b = np.zeros(self.tang.size) if bed.flat else bed.at(px, py, corrected=False)[0]
        # the interior is read probe_l0 smoothing lengths (and half a spacing) inside the side
        self.probe = self.at + self.inward * (self.probe_l0 * self.l0 + 0.5 * self.dn)
        n = self.tang.size
        self.h, self.vn, self.vt = np.zeros(n), np.zeros(n), np.zeros(n)
        self.depth_max = (self.rows - 0.5) * self.dn       # the outermost row's distance
        self.blocked = blocked_columns(self, obstacles, wall_gap(case))
        self.open_width = np.where(self.blocked, 0.0, self.width_t)
        self.owed = 0.0          # volume due through the side not yet carried in (Inflow)
        self.clear()

    def clear(self):
        """No buffer particles."""
        self.bs = np.empty(0)                  # distance outside the side
        self.bt = np.empty(0)                  # tangential coordinate
        self.bm = np.empty(0)                  # volume
        self.bh = np.empty(0)                  # depth
        self.bb = np.empty(0)                  # bed under it
        self.bl = np.empty(0)                  # smoothing length
        self.bc = np.empty(0, np.int64)        # column (its state moves the particle)
        self.own = np.empty(0, bool)           # a fluid particle that left (keeps its volume)

    def points(self, s):
        """(x, y) of the columns at normal coordinate s."""
        s = np.broadcast_to(np.asarray(s, dtype=float), self.tang.shape)
        return (s, self.tang) if self.axis == 0 else (self.tang, s)

    def place(self, s, t):
        """(x, y) of points at distance s outside the side, tangential coordinate t."""
        c = self.at - self.inward * s
        return (c, t) if self.axis == 0 else (t, c)

    def column(self, t):
        """The column nearest each tangential coordinate."""
        if self.tang.size == 1:
            return np.zeros(np.shape(t), np.int64)
        k = np.rint((np.asarray(t) - self.tang[0]) / self.width_t).astype(np.int64)
        return np.clip(k, 0, self.tang.size - 1)

    # ------------------------------------------------------------------ state
    def rest(self, level):
        """The still state at surface `level` (well-balancing sees a lake go on through the
        side): the columns' state and full lattice rows."""
        self.set_state(np.maximum(level - self.b, 0.0), np.zeros_like(self.b), np.zeros_like(self.b))
        self.clear()
        self.refill()

    def set_state(self, h, vn, vt):
        dry = (h <= self.wet) | self.blocked
        self.h = np.where(dry, 0.0, h)
        self.vn = np.where(dry, 0.0, vn)
        self.vt = np.where(dry, 0.0, vt)
        # buffer particles carry the imposed depth (volumes scaled with it: they sit where they
        # are, so the depth the fluid sees through the side is h_B); no lattice particle in a
        # dry column, and the fluid that left a column now dry keeps what it had
        keep = ~(~self.own & (self.h[self.bc] <= 0.0))
        if not keep.all():
            self._take(keep)
        self._depths()

    def _depths(self):
        """Each buffer particle's depth from its column's face state: over the bed under it
        (the bed goes on through the side), a surface side keeps the face's surface elevation
        (still water stays still over a slope), a depth side (a discharge, a transmissive
        outflow) the face's depth (uniform flow goes on down its slope); volumes scale with the
        depth (they sit where they are)."""
        if self.bs.size == 0:
            self.bb = np.empty(0)
            return
        x, y = self.place(self.bs, self.bt)
        self.bb = self.bed.at(x, y, corrected=False)[0] if self.bed is not None \
            else np.zeros(self.bs.size)
        c = self.bc
        hf = self.h[c]
        h = np.maximum(hf + self.b[c] - self.bb, 0.0) if self.surface else hf
        wet = (hf > 0.0) & (h > 0.0)
        self.bm = np.where(wet, self.bm * h / np.where(wet, self.bh, 1.0), self.bm)
        self.bh = np.where(wet, h, self.bh)

    def target(self, t, hi, vi, ti):
        """(h_B, v_n, v_t) per column at time t from the interior depth h_I, inward normal and
        tangential velocities."""
        raise NotImplementedError

    def coming_time(self, t, t_end):
        """l0 over the fastest signal of the water this side can bring in over [t, t_end]
        (inf: none): the step of a run with no water yet (Simulation.time_step)."""
        return np.inf

    def _surface_time(self, series, t, t_end, base=0.0):
        """coming_time of water entering at surface base + series(t): a dam-break front into
        dry land, |v| + c up to 3 sqrt(g h) (Ritter: v = 2 c at the front)."""
        h = base + series_max(series, t, t_end) - float(np.min(self.b[~self.blocked],
                                                                initial=np.inf))
        return self.l0 / (3.0 * np.sqrt(self.g * h)) if h > self.wet else np.inf

    def due(self, a, b):
        """The volume the side's series lets in over [a, b] (None: what the rows carry)."""
        return None

    def carry(self, come, t, dt):
        """Give the lattice rows entering over the step [t, t + dt] (come: dict of
        Boundaries.exchange, the same on every rank) the volume due up to the latest time one
        of them crossed the side (t + dt - s / v_n, s its distance inside), shared in
        proportion to their own volumes: rows crossing one row spacing apart then each carry
        the series' integral over the time between them, however the steps fall. Each is
        scaled by no less than CARRY[0] and no more than CARRY[1] (a particle far lighter or
        heavier than its neighbours would disturb the depth it carries); what they do not
        carry (also a deficit: rows that entered with more than was due) and the volume due
        after that crossing wait for the next rows (self.owed). Fluid that left and comes back
        (`own`) keeps its own volume."""
        rows = ~come["own"]
        nominal = float(come["m"][rows].sum())
        if nominal <= 0.0:
            self.owed += self.due(t, t + dt)
            return
        vn = self.vn[come["c"][rows]]
        latest = t + dt - float(np.min(come["s"][rows] / np.where(vn > 0.0, vn, np.inf)))
        latest = min(max(latest, t), t + dt)
        owed = self.owed + self.due(t, latest)
        f = min(max(owed / nominal, CARRY[0]), CARRY[1])
        come["m"] = np.where(rows, come["m"] * f, come["m"])
        self.owed = owed - f * nominal + self.due(latest, t + dt)

    # the Riemann-invariant pieces, per column (arrays)
    @staticmethod
    def _leaving(h, vn, hi, vi, ti, g):
        """Where the water leaves (v_n < 0) the tangential velocity is copied from the fluid;
        supercritical outflow (v_I < -sqrt(g h_I)) copies the whole interior state. (The buffer moves at v_n, not with the fluid: moving it
        with the fluid keeps the spacing but lets the stage reach the fluid less.)"""
        out = vn < 0.0
        sup = vi < -np.sqrt(g * hi)
        # the face state is the mean of the fluid's and the buffer's: the buffer carries
        # 2 face - interior (as a ghost cell for a Dirichlet value), bounded to [1/2, 3/2] face
        h = np.where(hi > 0.0, np.clip(2.0 * h - hi, 0.5 * h, 1.5 * h), h)
        return (np.where(sup, hi, h), np.where(sup, vi, vn), np.where(sup | out, ti, 0.0))

    def _with_depth(self, h, hi, vi, ti):
        """Imposed depth: v_n from R- (module docstring)."""
        vn = vi + 2.0 * np.sqrt(self.g) * (np.sqrt(h) - np.sqrt(hi))
        return self._leaving(h, vn, hi, vi, ti, self.g)

    def _absorbing(self, level, eta, hi, vi, ti):
        """An incident simple wave eta over still water at `level`, R- from the interior."""
        g = self.g
        d = np.maximum(level - self.b, 0.0)
        rp = 4.0 * np.sqrt(g * np.maximum(d + eta, 0.0)) - 2.0 * np.sqrt(g * d)
        rm = vi - 2.0 * np.sqrt(g * hi)
        c = np.maximum(0.25 * (rp - rm), 0.0)
        return self._leaving(c * c / g, 0.5 * (rp + rm), hi, vi, ti, g)

    # ------------------------------------------------------------------ buffer particles
    def _take(self, keep):
        for k in ("bs", "bt", "bm", "bh", "bl", "bc", "own", "bb"):
            setattr(self, k, getattr(self, k)[keep])

    def _append(self, s, t, m, h, l, c, own):
        self.bs = np.concatenate([self.bs, s])
        self.bt = np.concatenate([self.bt, t])
        self.bm = np.concatenate([self.bm, m])
        self.bh = np.concatenate([self.bh, h])
        self.bl = np.concatenate([self.bl, l])
        self.bc = np.concatenate([self.bc, c]).astype(np.int64)
        self.own = np.concatenate([self.own, own]).astype(bool)
        self.bb = np.concatenate([self.bb, np.zeros(np.size(s))])

    def realign(self):
        """Buffer rows back on the case's lattice (after a redistribution put the fluid there):
        the fluid that left and the moving rows are replaced by rows at the nodes' distances."""
        self.clear()
        self.refill()

    def refill(self):
        """New lattice rows at the outer end of the wet columns whose rows do not move out (and
        in every empty wet column):
        from the outermost particle (or half a spacing off the side) on, one spacing apart,
        out to the buffer depth. A row thus appears where no fluid can see it."""
        n = self.tang.size
        outer = np.full(n, -0.5 * self.dn)
        if self.bs.size:
            np.maximum.at(outer, self.bc, self.bs)
        empty = np.bincount(self.bc, minlength=n) == 0
        # (an empty wet column gets its rows whatever the sign of v_n: at the start, after a
        # realignment, when it gets wet)
        grow = (self.h > 0.0) & ((self.vn >= 0.0) | empty)
        add = np.where(grow, np.floor((self.depth_max - outer) / self.dn + 1e-9), 0).astype(int)
        add = np.maximum(add, 0)
        if not add.any():
            self._depths()
            return
        cols = np.repeat(np.arange(n), add)
        k = np.concatenate([np.arange(1, a + 1) for a in add if a > 0])
        s = outer[cols] + k * self.dn
        h = self.h[cols]
        self._append(s, self.tang[cols], self.area * h / self.norm, h, np.full(cols.size, self.l0),
                     cols, np.zeros(cols.size, bool))
        self._depths()

    def velocity(self, c):
        """(vx, vy) of buffer particles in columns c."""
        vn, vt = self.vn[c] * self.inward, self.vt[c]
        vx, vy = (vn, vt) if self.axis == 0 else (vt, vn)
        return vx, (vy if self.dim == 2 else np.zeros_like(vx))

    def buffer(self, lo, hi, width, strip_axis=0):
        """The buffer particles this rank needs: of a side across the strips' axis all of them
        (the caller asks only on the end strip), of a side along it those with the tangential
        coordinate in the strip [lo - width, hi + width)."""
        sel = np.arange(self.bs.size)
        if self.axis != strip_axis:
            sel = sel[(self.bt >= lo - width) & (self.bt < hi + width)]
        if sel.size == 0:
            return None
        x, y = self.place(self.bs[sel], self.bt[sel])
        c = self.bc[sel]
        vx, vy = self.velocity(c)
        h, l, m = self.bh[sel], self.bl[sel], self.bm[sel]
        n = sel.size
        d = self.dim
        one, zero = np.ones(n), np.zeros(n)
        values = {
            "volume": m, "hsml_coef": l * h ** (1.0 / d), "vx": vx, "vy": vy, "depth": h,
            "hsml": l, "alpha": d * h, "eta": h + self.bb[sel],
            "metric": np.column_stack([one, zero, one]), "switch": one,
            "renorm": np.column_stack([one, zero, zero, one]), "grad": np.zeros((n, 4)),
            "dhx": zero, "dhy": zero, "shock": zero, "water": zero,
        }
        return Buffer(np.ascontiguousarray(x), np.ascontiguousarray(y), values)

    def advance(self, dt, left):
        """One step of the buffer: its particles move with their column's normal velocity; those
        that cross the side inwards are returned to become fluid (dict s (distance inside), t, m,
        h, l, c), those past the buffer depth are dropped, the fluid particles that `left`
        (dict s (distance outside), t, m, h, l; all ranks') join, and new rows fill in at the
        outer end. The same on every rank."""
        self.bs = self.bs - self.vn[self.bc] * dt
        enter = self.bs < 0.0
        come = dict(s=-self.bs[enter], t=self.bt[enter], m=self.bm[enter], h=self.bh[enter],
                    l=self.bl[enter], c=self.bc[enter], own=self.own[enter])
        self._take(~enter & (self.bs <= self.depth_max + 0.5 * self.dn))
        if left["s"].size:
            self._append(left["s"], left["t"], left["m"], left["h"], left["l"],
                         self.column(left["t"]), np.ones(left["s"].size, bool))
        self.refill()
        return come

    def relax(self, fields):
        """The fluid within RELAX l0 inside the side takes on the face's normal velocity,
        fully at the side and linearly less inwards: the state the Riemann invariants give is
        imposed on the water that crosses (the SPH fluid otherwise feels it only as a pressure
        through one kernel support, and a fixed stage holds the interior several per cent off)."""
        if not self.imposes:
            return
        c, t = (fields["x"], fields["y"]) if self.axis == 0 else (fields["y"], fields["x"])
        d = self.inward * (c - self.at)
        near = np.flatnonzero((d >= 0.0) & (d < RELAX * self.l0))
        if near.size == 0:
            return
        col = self.column(t[near])
        wet = self.h[col] > 0.0
        near, col = near[wet], col[wet]
        w = 1.0 - d[near] / (RELAX * self.l0)
        key = "vx" if self.axis == 0 else "vy"
        v = fields[key]
        vn = self.inward * v[near]
        v[near] = self.inward * (vn + w * (self.vn[col] - vn))

    def crossed(self, x, y):
        """Mask of particles that crossed the side outwards."""
        c = x if self.axis == 0 else y
        return (c < self.at) if self.end == 0 else (c > self.at)

    def state(self):
        out = {k: getattr(self, k).tolist() for k in
               ("h", "vn", "vt", "bs", "bt", "bm", "bh", "bl", "bc", "own")}
        out["owed"] = float(self.owed)
        return out

    def restore(self, s):
        for k in ("h", "vn", "vt"):
            a = np.asarray(s[k], dtype=float)
            if a.shape != self.tang.shape:
                raise ValueError(f"boundary state {k}: {a.shape[0]} columns, expected "
                                 f"{self.tang.size}")
            setattr(self, k, a)
        for k, dt in (("bs", float), ("bt", float), ("bm", float), ("bh", float), ("bl", float),
                      ("bc", np.int64), ("own", bool)):
            setattr(self, k, np.asarray(s[k], dtype=dt))
        self.owed = float(s.get("owed", 0.0))
        x, y = self.place(self.bs, self.bt)
        self.bb = self.bed.at(x, y, corrected=False)[0] if (self.bed is not None and self.bs.size) \
            else np.zeros(self.bs.size)


class Inflow(BufferSide):
    """A discharge Q(t) over the side (2D, m^3/s; 1D: q(t), m^2/s) at one normal velocity V
    for all columns: sum_j h_j(V) V w_j = Q with h_j from the outgoing invariant (subcritical;
    where that gives supercritical water, the critical depth), or the imposed `depth` as well
    (supercritical: both given)."""
    kind = "inflow"
    surface = False

    def due(self, a, b):
        """The exact integral of the discharge's interpolant over [a, b] (series.py)."""
        return max(self.params["discharge"].integral(a, b), 0.0)

    def coming_time(self, t, t_end):
        """At each sample time of the discharge (and depth) over [t, t_end]: the unit discharge
        q over the open columns, at the imposed depth or else the critical depth
        h_c = (q^2 / g)^(1/3) (what a dry inlet takes), the signal q / h + sqrt(g h)."""
        q_s, d_s = self.params["discharge"], self.params.get("depth")
        times = sample_times([q_s] + ([d_s] if d_s is not None else []), t, t_end)
        width = float(self.open_width.sum())
        q = np.maximum(np.array([q_s(a) for a in times]), 0.0) / max(width, 1e-300)
        h = (np.array([max(d_s(a), 0.0) for a in times]) if d_s is not None
             else (q * q / self.g) ** (1.0 / 3.0))
        wet = (q > 0.0) & (h > 0.0)
        if not wet.any():
            return np.inf
        return self.l0 / float(np.max(q[wet] / h[wet] + np.sqrt(self.g * h[wet])))

    def target(self, t, hi, vi, ti):
        q = max(self.params["discharge"](t), 0.0)
        w = self.open_width                # blocked columns carry none of the discharge
        depth = self.params.get("depth")
        if depth is not None:
            h = np.where(self.blocked, 0.0, max(depth(t), 0.0))
            total = float((h * w).sum())
            v = q / total if total > 0.0 else 0.0
            return h, np.full(hi.size, v), np.zeros(hi.size)
        sg2 = 2.0 * np.sqrt(self.g)
        # the discharge enters where the interior is wet (a dry inlet: over every column): a
        # column dry inside the side (a bank above the water) carries no invariant in, and
        # R- = 0 there would give it the depth V^2 / 4 g of a dam-break front however high
        # its bed, a film on the banks standing above the water beside it
        takes = (hi > 0.0) & ~self.blocked
        if not takes.any():
            takes = ~self.blocked          # (config refuses a side blocked whole)

        def depths(v):
            r = np.sqrt(hi) + (v - vi) / sg2
            return np.where(takes & (r > 0.0), r * r, 0.0)

        def flux(v):
            return float((depths(v) * v * w).sum())

        if q <= 0.0:              # no inflow: the still state the interior's invariant gives
            return depths(0.0), np.zeros(hi.size), np.zeros(hi.size)
        lo, up = 0.0, max(1e-3, float(np.max(np.abs(vi), initial=0.0)))
        while flux(up) < q:
            up *= 2.0
        for _ in range(200):                  # bisection: the flux grows with V
            mid = 0.5 * (lo + up)
            if flux(mid) < q:
                lo = mid
            else:
                up = mid
            if up - lo <= 1e-15 * up:
                break
        v = 0.5 * (lo + up)
        h = depths(v)
        wet = h > 0.0
        if wet.any() and v * v > self.g * float(np.mean(h[wet])):
            # supercritical: a discharge alone cannot fix the depth (both characteristics come
            # in), and the invariant would lock the inlet into a shallow jet; the critical depth
            # (q^2 / g)^(1/3) of the mean unit discharge is the least deep water that carries q
            hc = ((q / float(w[wet].sum())) ** 2 / self.g) ** (1.0 / 3.0)
            h = np.where(wet, np.maximum(h, hc), 0.0)
            v = q / float((h * w).sum())
        return h, np.full(hi.size, v), np.zeros(hi.size)


class Stage(BufferSide):
    """The surface elevation eta(t) imposed; v_n from the outgoing invariant."""
    kind = "stage"

    def coming_time(self, t, t_end):
        return self._surface_time(self.params["stage"], t, t_end)

    def target(self, t, hi, vi, ti):
        h = np.maximum(self.params["stage"](t) - self.b, 0.0)
        return self._with_depth(h, hi, vi, ti)


class Wave(BufferSide):
    """An incident wave eta(t) (relative to `level`) entering, non-reflecting for what leaves;
    after the series ends, absorbing (eta = 0)."""
    kind = "wave"

    def coming_time(self, t, t_end):
        return self._surface_time(self.params["wave"], t, t_end, self.params.get("level", 0.0))

    def target(self, t, hi, vi, ti):
        s = self.params["wave"]
        eta = s(t) if t <= s.end else 0.0
        return self._absorbing(self.params.get("level", 0.0), eta, hi, vi, ti)


class Outflow(BufferSide):
    """Water leaves: transmissive (the interior state copied), at a fixed `stage`, or absorbing
    towards still water at `level`."""
    kind = "outflow"

    @property
    def surface(self):
        return "stage" in self.params or "level" in self.params

    @property
    def probe_l0(self):
        """A transmissive side's face state is the interior's: read beyond the relaxation layer
        (within it, the layer relaxed towards what it reads holds any state: a weir)."""
        return PROBE if self.surface else RELAX + 1.0

    def coming_time(self, t, t_end):
        if "stage" in self.params:
            return self._surface_time(self.params["stage"], t, t_end)
        return np.inf

    def target(self, t, hi, vi, ti):
        if "stage" in self.params:
            return self._with_depth(np.maximum(self.params["stage"](t) - self.b, 0.0), hi, vi, ti)
        if "level" in self.params:
            return self._absorbing(self.params["level"], 0.0, hi, vi, ti)
        return hi.copy(), vi.copy(), ti.copy()


def sample_times(series, t, t_end):
    """t, t_end and the sample times of the series between them (where piecewise-linear series
    take their extremes over [t, t_end])."""
    inner = [s.t[(s.t > t) & (s.t < t_end)] for s in series if not s.constant]
    return np.unique(np.concatenate([[t, max(t, t_end)]] + inner))


def series_max(series, t, t_end):
    """The largest value of a series over [t, t_end]."""
    return max(series(a) for a in sample_times([series], t, t_end))


def buffer_rows(l0, dn):
    """Rows of a buffer zone: deep enough for a support of 2 l (l up to 2 l0 (1 + SKIN))."""
    return int(np.ceil(2.0 * (1.0 + SKIN) * 2.0 * l0 / dn)) + 1


def blocking(case, name):
    """(the names of the obstacles that block columns of the buffer side `name`, the mask of
    its blocked columns) of a 2D case, before any set-up (parsw/config.py refuses an inflow side
    blocked whole)."""
    axis, end = next(k for k, v in SIDE_NAMES.items() if v == name)
    xs, ys, dx, dy = axes(case)
    side = Side(axis, end, (case.domain.x, case.domain.y)[axis][end])
    side.inward = 1.0 if end == 0 else -1.0
    side.tang, side.dn = (ys, dx) if axis == 0 else (xs, dy)
    side.depth_max = (buffer_rows(initial_hsml(case), side.dn) - 0.5) * side.dn
    side.place = BufferSide.place.__get__(side)
    names = [k for k, poly in case.obstacles.items()
             if blocked_columns(side, Obstacles({k: poly}), wall_gap(case)).any()]
    return names, blocked_columns(side, Obstacles(dict(case.obstacles)), wall_gap(case))


def blocked_columns(side, obstacles, gap):
    """Mask of a buffer side's columns that an obstacle touches or overhangs: a point of the
    column from the buffer's outer end to a spacing inside the side (where its rows sit and
    enter) is inside an obstacle or closer than `gap` to one. No water sits or enters there."""
    n = side.tang.size
    if not obstacles:
        return np.zeros(n, bool)
    s = np.arange(-side.depth_max, side.dn + 1e-9 * side.dn, 0.5 * side.dn)   # outside > 0 in
    ss, tt = np.meshgrid(s, side.tang, indexing="ij")
    x, y = side.place(-ss.ravel(), tt.ravel())
    return ~obstacles.clear(np.asarray(x, float), np.asarray(y, float), gap).reshape(
        s.size, n).all(axis=0)


SIDE_NAMES = {(0, 0): "x_lo", (0, 1): "x_hi", (1, 0): "y_lo", (1, 1): "y_hi"}

# [boundary.<side>] keys of each buffer kind: key -> (required, a time series, meaning)

SIDE_KEYS = {
    "inflow": {"discharge": (True, True, "discharge Q(t) over the side [m^3/s] (1D: q(t) "
                             "[m^2/s]), linear between samples: the volume let in is its exact "
                             "integral (trapezoids)"),
               "depth": (False, True, "imposed depth h(t) [m] as well (supercritical inflow), "
                         "> 0 wherever the discharge is positive; default: from the outgoing "
                         "Riemann invariant (into dry land the critical depth (q^2/g)^(1/3) of "
                         "the unit discharge q)")},
    "stage": {"stage": (True, True, "surface elevation eta(t) [m]")},
    "wave": {"wave": (True, True, "incident wave eta(t) [m] above `level`; after the series "
                      "ends the side absorbs"),
             "level": (False, False, "still-water level [m] (default 0)")},
    "outflow": {"stage": (False, True, "fixed stage eta(t) [m] (default: transmissive)"),
                "level": (False, False, "absorbing towards still water at this level [m] "
                          "(default: transmissive)")},
}


def side_values(case, name):
    """The [boundary.<name>] values of a buffer side: series as parsw.series.Series (files
    relative to the case file), numbers as floats."""
    kind = getattr(case.domain, name)
    out = {}
    for key, value in case.boundary.get(name, {}).items():
        _, is_series, _ = SIDE_KEYS[kind][key]
        out[key] = read_series(value, Path(case.path).parent, f"[boundary.{name}] {key}") \
            if is_series else float(value)
    return out
