"""The ghost layer of a strip: which particles of the strips beside it and which images of the
sides and obstacles each rank holds around its own, and how wide that layer is.

One GhostLayer per Domain (Domain.ghosts). It owns
- the side policy: which rank images which side (a side across the strips on the end strip
  that holds it, a side along them on every strip; periodic images on a single strip, the ring
  of strips otherwise) and holds which buffer rows (image_groups, buffer_rows, holds);
- the width policy: the full layer from each rank's largest support, the narrower halo at an
  edge from the supports that cross it (near_widths), how far each support may reach so that
  every pair stays local (halo_limits), supports reaching past an end strip (overreach), and
  the depth solve's rounds: a particle held at its support limit widens what held it and the
  ghosts are built again (begin, build, held);
- the plan (GhostPlan, parallel/halo.py) of one set of positions, whose images transform every
  field through one parsw.images.Image per side or edge.
The physics asks it for ghosts and tells it which particles were held; the sides only say what
their images are (Side.image_group)."""
import numpy as np

from parsw import images
from parsw.buffers import Buffer
from parsw.parallel.halo import GhostPlan
from parsw.parallel.strips import DecompositionError

SKIN = 0.1          # ghosts reach 2 (1 + SKIN) l (l_max, or the largest l near a strip edge):
                    # l may grow 10 % in a solve without a rebuild
MAX_NARROW_ROUNDS = 20   # rebuilds with narrowed halos before a solve falls back to the full width


class GhostLayer:
    """The ghosts of one Domain's strip (see the module docstring)."""

    def __init__(self, domain):
        self.dom = domain
        self.last_halo = None      # the ghost layers of the last plan (edge_widths; Domain.tight)
        self.last_reach = None     # the largest support range of any rank (edge_widths)
        self.last_over = None      # how far the supports beside the end strips reach into them,
                                   # or could a step later (edge_widths)
        self.narrow = True         # halos at the strip edges from the particles near them
        self.lmax = None           # the largest semi-axis l a_max of this rank (begin / held)

    # ----------------------------------------------------------------- which rank holds which side
    def holds(self, side):
        """Whether this rank holds a side: one across the strips' axis only on its end strip
        (the first or the last active strip), one along it on every strip."""
        dom = self.dom
        if side.axis != dom.axis:
            return True
        first, last = int(dom.active[0]), int(dom.active[-1])
        return dom.rank == (first if side.end == 0 else last)

    def image_groups(self, width):
        """The side image groups this rank adds to its ghosts, `width` deep, in order: the sides
        across the strips' axis it holds (periodic images only on a single strip: the ring of
        strips does it otherwise), then the sides along it (every strip). Each is (axis, image,
        select) with image a parsw.images.Image and select(x, y) the indices it images."""
        dom, b = self.dom, self.dom.boundaries
        ends = (b.x_lo, b.x_hi) if dom.axis == 0 else (b.y_lo, b.y_hi)
        along = (b.y_lo, b.y_hi) if dom.axis == 0 else (b.x_lo, b.x_hi)
        groups = []
        for side in ends:
            if side is None:
                continue
            holds = self.holds(side) if side.kind != "periodic" else dom.active.size == 1 \
                and dom.rank == int(dom.active[0])
            if holds and (g := side.image_group(width)) is not None:
                groups.append((side.axis,) + g)
        for side in along:
            if side is not None and (g := side.image_group(width)) is not None:
                groups.append((side.axis,) + g)
        return groups

    def buffer_rows(self, lo, hi, width):
        """The buffer particles this rank adds to its local arrays (boundaries.Buffer or None);
        lo, hi: its strip along the strips' axis (finite ends for the end strips)."""
        b = self.dom.boundaries
        if not b.buffers:
            return None
        return Buffer.join([r for s in b.buffers if self.holds(s)
                            and (r := s.buffer(lo, hi, width, self.dom.axis)) is not None])

    # ----------------------------------------------------------------- the depth solve's rounds
    def drift(self, x, y):
        """How far the points (this rank's owned particles) are outside its strip (and the range
        across it): the margin every ghost width adds."""
        if x.size == 0:
            return 0.0
        dom = self.dom
        lo, hi = dom.bounds()      # (on a ring the end strips end at the period)
        s, c = (x, y) if dom.axis == 0 else (y, x)
        d = max(0.0, float(lo - s.min()), float(s.max() - hi))
        cross = dom.cross_range()
        if cross is not None:
            d = max(d, float(cross[0] - c.min()), float(c.max() - cross[1]))
        return d

    def begin(self, x, y, support, cap, stats):
        """Start the ghosts of one depth solve of the owned particles at (x, y) whose supports
        (their largest semi-axes l a_max) are `support`, capped at `cap` (collective). The
        ghosts reach reach = (1 + SKIN) l_max of this rank deep (the boundary images and the
        cross direction that deep), and with narrow halos (several strips, no obstacles) the
        halo at each strip edge is 2 (1 + SKIN) times the largest l a_max of the particles of
        both strips whose supports cross it (near_widths) + drift, each particle's support
        bounded by halo_limits; stats: the counters rebuilds and edge_holds (held)."""
        dom = self.dom
        self.cap, self.stats, self.rounds = cap, stats, 0
        self.lmax = float(support.max()) if support.size else 0.0
        self.drift_now = dom.max(self.drift(x, y))
        self.along_now = dom.along(x, y)
        narrow = self.narrow and not dom.obstacles and dom.size > 1
        self.near = list(self.near_widths(self.along_now, np.minimum(support * (1.0 + SKIN), cap),
                                          self.drift_now)) if narrow else None

    def build(self, x, y, support, *extra):
        """The ghosts for the current supports: (plan, x_local, y_local, [extra_local], limit)
        with limit the bound on each owned particle's l a_max in this solve (an array, or the
        rank's reach where no edge bounds it)."""
        reach = min(self.lmax * (1.0 + SKIN), self.cap)
        over = self.overreach(self.along_now, np.minimum(support * (1.0 + SKIN), self.cap))
        plan, xl, yl, *rest = self.plan(x, y, 2.0 * reach, self.drift_now, *extra,
                                        near=self.near, over=over)
        if self.near is not None:
            self._left, self._right = self.halo_limits(plan, self.along_now, self.drift_now)
            edge = np.minimum(self._left, self._right)
            # bound by an edge where tighter than reach (beyond round-off: at the full width
            # the limits equal reach up to it, and a hold there is l_max's)
            self._bound = edge < reach * (1.0 - 1e-9)
            self._limit = np.where(self._bound, edge, reach)
        else:
            self._limit = reach
        return plan, xl, yl, rest, self._limit

    def held(self, held, n_held, failed=False):
        """After a solve with the last build's limits: held marks the owned particles held at
        their limit below the cap, n_held counts them. Whatever held them widens (the rank's
        l_max x 1.4, or the halo wanted at that edge x 1.4, from at least the held support, at
        most the full width; after MAX_NARROW_ROUNDS the full widths). Returns (whether the
        ghosts must be built again, whether any rank's solve failed: `failed` on this rank),
        both from one reduction (collective: the same answers on every rank)."""
        again, failed = self.dom.any_of(n_held > 0, failed)
        if not again:
            return False, failed
        st = self.stats
        st["rebuilds"] += 1
        self.rounds += 1
        near = self.near
        if n_held > 0:
            by_edge = held & self._bound if near is not None else np.zeros(held.size, np.bool_)
            if (held & ~by_edge).any():
                self.lmax = min(self.lmax * (1.0 + 4 * SKIN), self.cap)
            if by_edge.any():
                left, right = self._left, self._right
                for k, side in ((0, by_edge & (left <= right)), (1, by_edge & (left > right))):
                    if side.any():
                        want = max(near[k], 2.0 * float(self._limit[side].max()))
                        near[k] = min(want * (1.0 + 4 * SKIN), 2.0 * self.cap)
                        st["edge_holds"] += 1
        if near is not None and self.rounds >= MAX_NARROW_ROUNDS:
            self.near = None           # the full widths: the rounds of l_max alone
        return True, failed

    # ----------------------------------------------------------------- widths
    def edge_widths(self, reach, drift, near=None, over=None):
        """Ghost widths at the edges of the chain of active strips (_link), (halo, full): entry
        j is the edge between the active strips j and j + 1 (the ranks active[j], active[j + 1];
        with no empty strip, edge j + 1); with periodic ends (a ring) entry 0 is the seam
        between the last strip and strip 0 and entry j + 1 the edge j.
          full: max(reach of both strips) + drift, reach being each rank's 2 (1 + skin) l_max:
            the range of any pair that particles of the two strips can form across the edge
            (boundary images and buffer rows are taken that deep: ghost_plan).
          halo: the layer exchanged across the edge, min(max(near of both strips) + drift, full),
            near being what each rank wants at that edge (near_widths; None: its reach, so
            halo = full).
          over: how far this rank's supports reach past its (left, right) edge (overreach; None:
            not known): the supports of the strips beside the end strips must not reach past
            the side beyond an end strip, which only that strip images.
        Raises on every rank if a halo layer would reach past the strip beside it, or a support
        past the side beyond an end strip (DecompositionError.width: that layer or support)."""
        near_left, near_right = (reach, reach) if near is None else near
        over_left, over_right = (-np.inf, -np.inf) if over is None else over
        every = np.array(self.dom.allgather((float(reach), float(near_left), float(near_right),
                                              float(over_left), float(over_right))),
                         dtype=np.float64).reshape(self.dom.size, 5)
        rows = every[self.dom.active]                    # the active strips (empty ones hold nothing)
        m = rows.shape[0]
        at = self.dom.edges[self.dom.active[1:]]             # the chain's edges
        reaches, lefts, rights = rows[:, 0], rows[:, 1], rows[:, 2]
        self.last_reach = float(reaches.max())      # the largest support range on any rank
        if m == 1:                # a single strip (the others empty): no edge, no end beside
            self.last_halo = self.last_over = None
        if not self.dom.ring and m > 1 and over is not None:
            ends = self.dom.strip_widths(self.dom.chain_edges, at_sides=True)
            need = (rows[1, 3] + drift, rows[-2, 4] + drift)   # beside the low, the high end strip
            # for tight(): also the end strips' own supports reaching out past their edge (a
            # particle crossing it takes that support into the strip beside, so the supports
            # beside can jump in one step by that much: a film's tail thinning at the top of a
            # slope)
            self.last_over = (max(rows[1, 3], rows[0, 4]) + drift,
                              max(rows[-2, 4], rows[-1, 3]) + drift)
            for k, name in ((0, "low"), (1, "high")):
                if need[k] > ends[-k]:
                    raise DecompositionError(
                        f"kernel supports reach {need[k]:.4g} m into the strip by the {name} "
                        f"{'xy'[self.dom.axis]} side, which is {ends[-k]:.4g} m wide: that side's "
                        "images would be missing beyond it; use fewer ranks or other strip edges",
                        width=float(need[k]))
        full = np.maximum(reaches[:-1], reaches[1:]) + drift          # the chain's edges
        halo = np.minimum(np.maximum(rights[:-1], lefts[1:]) + drift, full)
        # an obstacle's mirror images are made from the local particles within the image depth
        # w (>= full) of its edges: an image within reach of an owned particle by a corner can
        # come from a particle up to full + 2 w away, so the halo is that deep near obstacles
        for j in range(m - 1):
            w = max(full[j], max(reaches) + drift)
            if self.dom.obstacles and self.dom.obstacles.near(self.dom.axis, at[j], full[j] + 2 * w):
                halo[j] = full[j] + 2.0 * w
        strip = self.dom.strip_widths(self.dom.chain_edges)
        if self.dom.ring:
            seam_full = max(reaches[0], reaches[-1]) + drift
            seam = min(max(lefts[0], rights[-1]) + drift, seam_full)
            w = max(seam_full, max(reaches) + drift)
            if self.dom.obstacles and any(self.dom.obstacles.near(self.dom.axis, x, seam_full + 2 * w)
                                      for x in self.dom.period):
                seam = seam_full + 2.0 * w
            if seam > strip[0] or seam > strip[-1]:
                raise DecompositionError(
                    f"ghost layer of {seam:.4g} m at the periodic seam is wider than an end strip "
                    f"({min(strip[0], strip[-1]):.4g} m): use fewer ranks or a finer resolution",
                    width=float(seam))
        if m > 1:
            self.last_halo = (np.concatenate([[seam], halo]) if self.dom.ring else halo).copy()
        for j, w in enumerate(halo):
            if w > strip[j] or w > strip[j + 1]:
                raise DecompositionError(
                    f"ghost layer of {w:.4g} m at the strip edge {'xy'[self.dom.axis]} = "
                    f"{at[j]:.6g} m is wider than a strip beside it "
                    f"({min(strip[j], strip[j + 1]):.4g} m): use fewer ranks, "
                    f"a finer resolution or a smaller hsml_max_factor", width=float(w))
        if self.dom.ring:
            return np.concatenate([[seam], halo]), np.concatenate([[seam_full], full])
        return halo, full

    def near_widths(self, x, reach, drift):
        """The halo widths this rank wants at its left and right edge (ghost_plan's `near`):
        2 max r_i over its particles i whose support can cross that edge, those within
        2 r_i + drift of it (0 where none, or no neighbour strip). x: the owned positions; reach:
        r_i, how far each support may reach here, (1 + skin) l_i a_max,i (capped). With these
        widths every owned particle keeps halo_limits of at least its r_i, so a solve that
        grows no l by more than the skin holds none at an edge: a counted one has
        2 r_i + drift <= w (the halo) and d >= -drift, so (d + w) / 2 and, beyond the halo,
        (d - drift) / 2 are >= r_i; an uncounted one has d >= 2 r_i + drift."""
        lo, hi = self.dom.bounds()
        left = right = 0.0
        if x.size:
            span = 2.0 * reach + drift
            if self.dom.left is not None and (m := x - lo < span).any():
                left = 2.0 * float(reach[m].max())
            if self.dom.right is not None and (m := hi - x < span).any():
                right = 2.0 * float(reach[m].max())
        return left, right

    def halo_limits(self, plan, x, drift):
        """How far the kernel support of each owned particle at x may reach towards the left and
        the right strip edge of `plan` (as half that distance: the bound on l a_max), so that
        every particle it can pair with is local and it is local wherever such a particle is
        owned: (left, right) arrays, inf where there is no neighbour strip. Towards an edge whose
        halo is w deep (ghosts: the neighbour's particles up to w beyond the edge; the own ones
        within w inside it go to the neighbour), with d the particle's distance inside its strip
        from the edge:
          sent (d < w): (d + w) / 2, its support ends w beyond the edge, where the ghosts end;
          not sent: (d - drift) / 2, its support ends drift inside this strip, where the
            neighbour's particles can begin: it pairs with none of them.
        drift must bound how far any particle is outside its strip (so inside this one). A pair
        across the edge with |x_i - x_j| < 2 max(l_i a_i, l_j a_j) (the depth sum of i needs j
        within 2 l_i a_i; the force sweep pairs within either support): the larger of the two
        is sent (were it not, its support would end before the neighbour's particles), and the
        other lies within its support, so within w of the edge on the other side (first rule):
        each is a ghost on the other's rank. Strips at least w wide (edge_widths) keep the
        supports off the strips beyond, as with the full widths."""
        lo, hi = self.dom.bounds()
        n = x.shape[0]
        left = np.full(n, np.inf)
        right = np.full(n, np.inf)
        if plan.left is not None:
            d = x - lo
            w = plan.w_left
            left = 0.5 * np.where(x < lo + w, d + w, d - drift)     # x < lo + w: as ghost_plan sends
        if plan.right is not None:
            d = hi - x
            w = plan.w_right
            right = 0.5 * np.where(x >= hi - w, d + w, d - drift)
        return left, right

    def overreach(self, s, reach):
        """How far the supports 2 r_i of this rank's particles at s (the coordinate along the
        strips; reach: r_i) reach past its (left, right) strip edge (-inf where none)."""
        if s.size == 0:
            return -np.inf, -np.inf
        lo, hi = self.dom.bounds()
        return float(np.max(2.0 * reach - (s - lo))), float(np.max(2.0 * reach - (hi - s)))

    def plan(self, x, y, reach, drift, *extra, near=None, over=None):
        """Plan the ghosts of the owned particles at (x, y): every particle of another strip or
        boundary image within the interaction range of an owned one. reach: this rank's
        2 (1 + skin) l_max; drift: how far any owned particle may be outside its strip; near:
        None (the halo at an edge is `full`, max(reach of both strips) + drift), or the widths
        this rank wants at its (left, right) edge (near_widths; edge_widths: the halo is
        max(near of both strips) + drift, at most full) - then the owned supports must stay
        within halo_limits. Boundary images and buffer rows are taken max(full at the rank's
        edges, reach + drift) deep either way (plan.width): what any local particle can need.
        Returns (plan, x_local, y_local, *extra_local) where extra are (array, kind) pairs or
        (array, kind, name) triples (halo.GhostPlan.gather). The images are those of
        image_groups (the sides this rank holds), then the obstacle edges' mirrors."""
        halo, full = self.edge_widths(reach, drift, near, over)
        lo, hi = self.dom.bounds()
        i, m = (self.dom.link or 0), self.dom.active.size      # this strip's place in the chain
        if self.dom.ring:               # entry k is the edge left of active strip k (0: the seam)
            k_left, k_right = i, (i + 1) % m
        else:
            k_left, k_right = i - 1, i
        w_left = halo[k_left] if self.dom.left is not None else 0.0
        w_right = halo[k_right] if self.dom.right is not None else 0.0
        width = max(full[k_left] if self.dom.left is not None else 0.0,
                    full[k_right] if self.dom.right is not None else 0.0, reach + drift)
        n = x.shape[0]
        s = self.dom.along(x, y)
        send_left = np.flatnonzero(s < lo + w_left) if self.dom.left is not None \
            else np.empty(0, np.int64)
        send_right = np.flatnonzero(s >= hi - w_right) if self.dom.right is not None \
            else np.empty(0, np.int64)
        n_from_left, n_from_right = self.dom._swap_counts(send_left.size, send_right.size)
        plan = GhostPlan(self.dom.comm, send_left, send_right, n, n_from_left, n_from_right,
                         self.dom.left, self.dom.right)
        plan.w_left, plan.w_right, plan.width = float(w_left), float(w_right), float(width)
        plan.clock = self.dom.clock
        dom = self.dom
        if dom.ring:                # rows across the seam arrive shifted by the period
            period = dom.period[1] - dom.period[0]
            if dom.link == 0:
                plan.seam_left = images.Shift(dom.axis, -period)
            if dom.link == m - 1:
                plan.seam_right = images.Shift(dom.axis, period)
        if dom.boundaries.buffers:      # buffer particles of the buffer sides this rank holds
            plan.buffer = self.buffer_rows(lo, hi, width)
        xl, yl = plan.gather((x, "px", "x"), (y, "py", "y"))
        # both sides of an axis select from the same particles (those before that axis' images):
        # an image made across one side must not be imaged back across the other
        base_axis, base = None, None
        for axis, image, select in self.image_groups(width):
            if axis != base_axis:
                base_axis, base = axis, (xl, yl)
            src = select(*base)
            self._add(plan, image, src)
            ix, iy = image.positions(xl[src], yl[src])
            xl, yl = np.concatenate([xl, ix]), np.concatenate([yl, iy])
        if dom.obstacles:
            # mirror images across the obstacle edges, of every particle so far (domain images
            # included: an obstacle at a periodic side or a wall); none of an obstacle image.
            # Their depth is the largest support range of all ranks, the same on every rank and
            # at any rank count (an image is needed only within a support of an owned particle;
            # a depth that varied with the strips would image across a thin building's far edge
            # at some rank counts and not at others)
            for line, src in dom.obstacles.image_groups(xl, yl, self.last_reach):
                image = images.Mirror(line)
                self._add(plan, image, src)
                ix, iy = image.positions(xl[src], yl[src])
                xl, yl = np.concatenate([xl, ix]), np.concatenate([yl, iy])
        rest = plan.gather(*extra) if extra else []
        return (plan, xl, yl, *rest)

    @staticmethod
    def _add(plan, image, src):
        plan.images.append((image, src))
