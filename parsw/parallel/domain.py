"""The Domain: an MPI communicator, the strip edges along one axis (x, or y: [parallel] axis) and
the boundaries; it migrates particles between strips, rebalances them and does the global
reductions; its ghost layer (parallel/ghosts.py: Domain.ghosts) builds the ghost plans. Its
methods that take one coordinate (migrate, rebalance, the edges) take the coordinate along the
strips' axis (`along`).

A serial run is a 1-rank communicator on the same code path: it has no neighbour strips, and
its ghosts are only the boundary images."""
import sys

import numpy as np

from parsw.parallel.mpi import MPI

from parsw.boundaries import Boundaries, Open
from parsw.clock import PhaseClock
from parsw.parallel.ghosts import GhostLayer
from parsw.parallel.halo import GhostPlan
from parsw.parallel.strips import DecompositionError, owner_of


# rebalancing's histogram of the work (and count) along the strips: the coarse bins over the
# particles' range, then the bin of each edge cut into SUB_BINS (one Allreduce each)
HIST_BINS = 1024
SUB_BINS = 64


class Domain:
    """Strips along `axis` (0: x, 1: y) over `comm` (None: a duplicate of COMM_WORLD, so tags
    stay private). "Left" and "right" are the low and the high side along that axis. A strip of
    zero width is empty (a rank the domain has no room for: rebalance); the neighbours of a
    strip are the active strips beside it (_link).

    boundaries: the sides and obstacles (parsw.boundaries.Boundaries; None: open x ends, 1D),
    which contribute their images to the ghosts. With periodic ends along the axis the strips
    form a ring (the last strip's right neighbour is strip 0), ghosts across the seam are
    shifted by the period; one rank makes shifted images of its own particles instead.
    rebalance_every: steps between rebalancings on their own schedule (0: only with
    redistributions; `rebalance_due`)."""

    def __init__(self, edges, boundaries=None, comm=None, rebalance_every=0, axis=0):
        self.comm = MPI.COMM_WORLD.Dup() if comm is None else comm
        self.rank = self.comm.Get_rank()
        self.size = self.comm.Get_size()
        self.edges = np.asarray(edges, dtype=np.float64)
        if self.edges.size != self.size + 1:
            raise DecompositionError(f"{self.edges.size} strip edges for {self.size} ranks")
        if boundaries is None:
            boundaries = Boundaries(Open(0, 0, -np.inf), Open(0, 1, np.inf))
        self.boundaries = boundaries
        self.obstacles = boundaries.obstacles     # parsw.obstacles.Obstacles or None
        self.axis = int(axis)
        if self.axis == 1 and boundaries.y_lo is None:
            raise DecompositionError("strips along y need a 2D case")
        self.period = boundaries.period(self.axis)     # the ring's (lo, hi), or None
        self.rebalance_every = rebalance_every
        self.ghosts = GhostLayer(self)
        self.clock = PhaseClock()      # this rank's wall time by phase (parsw/clock.py)
        # where the end strips end: the sides across the strips unless open (a wall's images and
        # a buffer side's rows are made on its end strip only), a ring's period
        lo_side, hi_side = (boundaries.x_lo, boundaries.x_hi) if self.axis == 0 else \
            (boundaries.y_lo, boundaries.y_hi)
        self.ends = tuple(self.period) if self.period is not None else (
            lo_side.at if lo_side.kind != "open" else -np.inf,
            hi_side.at if hi_side.kind != "open" else np.inf)
        self.told_empty = False    # the notice of empty strips given (rank 0, once)
        self._link()

    def _link(self):
        """The chain of strips from the edges: the active strips (those of positive width) in
        rank order, each one's neighbours the active strips beside it; the first and the last
        of them hold the sides beyond the ends (GhostLayer.holds). A strip of zero width is
        empty: its rank owns nothing (owner_of never names it), exchanges no ghosts and takes
        part in the collectives only."""
        with np.errstate(invalid="ignore"):           # inf - inf: an empty strip at an open end
            w = np.diff(self.edges)
        active = [r for r in range(self.size) if w[r] > 0.0]
        self.active = np.array(active or [0], dtype=np.int64)
        self.empty = self.rank not in self.active
        m = self.active.size
        # the edges of the active strips alone
        self.chain_edges = np.concatenate([self.edges[self.active], [self.edges[-1]]])
        self.ring = self.period is not None and m > 1
        self.left = self.right = None
        self.link = None           # this rank's place in the chain (None: an empty strip)
        if not self.empty:
            i = int(np.searchsorted(self.active, self.rank))
            self.link = i
            if self.ring:
                self.left = int(self.active[(i - 1) % m])
                self.right = int(self.active[(i + 1) % m])
            else:
                self.left = int(self.active[i - 1]) if i > 0 else None
                self.right = int(self.active[i + 1]) if i < m - 1 else None

    # ----------------------------------------------------------------- reductions
    def min(self, value):
        with self.clock("collectives"):
            return self.comm.allreduce(float(value), op=MPI.MIN)

    def max(self, value):
        with self.clock("collectives"):
            return self.comm.allreduce(float(value), op=MPI.MAX)

    def sum(self, value):
        with self.clock("collectives"):
            return self.comm.allreduce(value, op=MPI.SUM)

    def any(self, flag):
        with self.clock("collectives"):
            return bool(self.comm.allreduce(bool(flag), op=MPI.LOR))

    def any_of(self, *flags):
        """(any rank's flag 0, any rank's flag 1, ...): several yes/no questions of one point of
        a step answered by one reduction (a collective)."""
        mine = np.array([1 if f else 0 for f in flags], np.int8)
        out = np.empty_like(mine)
        with self.clock("collectives"):
            self.comm.Allreduce(mine, out, op=MPI.MAX)
        return tuple(bool(v) for v in out)

    def sum_array(self, a):
        """The element-wise sum of a float64 array over the ranks (a collective)."""
        out = np.empty_like(a)
        with self.clock("collectives"):
            self.comm.Allreduce(a, out, op=MPI.SUM)
        return out

    def allgather(self, obj):
        """Every rank's obj, in rank order (a collective)."""
        with self.clock("collectives"):
            return self.comm.allgather(obj)

    # ----------------------------------------------------------------- ghosts
    def along(self, x, y):
        """The coordinate along the strips' axis of the positions (x, y)."""
        return x if self.axis == 0 else y

    def cross_range(self):
        """(lo, hi) of the sides across the strips (y's for strips along x, x's along y), or
        None where there are none (a 1D channel)."""
        other = 1 - self.axis
        return self.boundaries.range(other) if self.boundaries.across(other) else None

    def bounds(self):
        """(lo, hi) of this rank's strip: its edges; on a ring (periodic along the axis) the
        period's ends for the end strips; -inf / inf at the open outer ends otherwise."""
        if self.ring and not self.empty:
            x0, x1 = self.period
            lo = x0 if self.link == 0 else self.edges[self.rank]
            hi = x1 if self.link == self.active.size - 1 else self.edges[self.rank + 1]
            return float(lo), float(hi)
        return float(self.edges[self.rank]), float(self.edges[self.rank + 1])

    def ghost_plan(self, x, y, reach, drift, *extra, near=None, over=None):
        """The ghosts of the owned particles at (x, y): GhostLayer.plan."""
        return self.ghosts.plan(x, y, reach, drift, *extra, near=near, over=over)

    def holds(self, side):
        """Whether this rank holds a side (GhostLayer.holds)."""
        return self.ghosts.holds(side)

    def owns(self, s):
        """Mask of the coordinates s along the strips' axis that lie in this rank's strip."""
        return owner_of(s, self.edges) == self.rank

    def _swap_counts(self, to_left, to_right):
        """Tell the neighbours how many rows they get; return (from_left, from_right).
        Non-blocking, so that a ring of strips (periodic ends) cannot deadlock; with two ranks on a
        ring both neighbours are the same rank and the tags tell the directions apart."""
        got = np.zeros(2, np.int64)
        out = np.array([to_left, to_right], np.int64)
        reqs = []
        if self.left is not None:
            reqs.append(self.comm.Irecv(got[0:1], source=self.left, tag=22))
            reqs.append(self.comm.Isend(out[0:1], dest=self.left, tag=21))
        if self.right is not None:
            reqs.append(self.comm.Irecv(got[1:2], source=self.right, tag=21))
            reqs.append(self.comm.Isend(out[1:2], dest=self.right, tag=22))
        if reqs:
            with self.clock("exchange"):
                MPI.Request.Waitall(reqs)
        return int(got[0]), int(got[1])

    # ----------------------------------------------------------------- migration
    def rebalance_due(self, step, redistributed):
        """Whether the strips are rebalanced after this step: with every redistribution (the
        particles are new), and every `rebalance_every` steps; never on one rank."""
        every = self.rebalance_every
        return self.size > 1 and (redistributed or bool(every and step % every == 0))

    def _bracket(self, xs, cum, target, bins=256, few=64):
        """Histogram refinement over the values spread over all ranks (xs: this rank's, sorted;
        cum[i]: this rank's count or weight of its first i values): the bracket [lo, hi) holding
        the value where the global cumulative count or weight reaches `target`, narrowed by one
        Allreduce of `bins` sums a round until at most `few` values are in it (or it cannot
        narrow in floating point: tied values). Collective. Returns (i0, i1, base): this rank's
        values xs[i0:i1] in the bracket, the global count or weight below it."""
        lo = self.min(xs[0] if xs.size else np.inf)
        hi = np.nextafter(self.max(xs[-1] if xs.size else -np.inf), np.inf)
        base = cum[0] * 0                          # below lo: none (of cum's type)
        while True:
            i0, i1 = (int(i) for i in np.searchsorted(xs, [lo, hi]))
            n_in = self.sum(i1 - i0)
            if n_in <= few or not hi > lo:
                return i0, i1, base
            edges = np.linspace(lo, hi, bins + 1)
            edges[-1] = hi
            below = cum[np.searchsorted(xs, edges)]          # this rank's share below each edge
            total = np.empty_like(below)
            self.comm.Allreduce(below, total, op=MPI.SUM)
            j = int(np.searchsorted(total, target, side="right")) - 1   # total[j] <= target
            j = min(max(j, 0), bins - 1)
            base = total[j]
            if edges[j] == lo and edges[j + 1] == hi:     # no narrower in floating point: a tie
                few = n_in
            lo, hi = edges[j], edges[j + 1]

    def kth_smallest(self, xs, k, bins=256, few=64):
        """The k-th smallest (0-based) of the values spread over all ranks (xs: this rank's,
        sorted), without gathering them: the bracket of _bracket on the counts, its few values
        then gathered. Collective; exact (the same value as sorting all of them)."""
        i0, i1, base = self._bracket(xs, np.arange(xs.size + 1, dtype=np.int64), k, bins, few)
        pts = np.sort(np.concatenate(self.comm.allgather(xs[i0:i1])))
        return float(pts[k - int(base)])

    def balanced_edges(self, x):
        """Edges giving every rank the same number of the points x over all ranks, as
        strips.balanced_edges of all of them (half-way between the sorted points at the count
        quantiles), from O(bins) reductions instead of gathering every coordinate. Collective."""
        xs = np.sort(np.asarray(x, dtype=np.float64))
        n = self.sum(int(xs.size))
        edges = np.empty(self.size + 1)
        edges[0], edges[-1] = -np.inf, np.inf
        for r in range(1, self.size):
            k = (r * n) // self.size
            if n == 0:
                edges[r] = 0.0
            elif k <= 0:
                edges[r] = self.kth_smallest(xs, 0)
            elif k >= n:
                edges[r] = np.nextafter(self.kth_smallest(xs, n - 1), np.inf)
            else:
                edges[r] = 0.5 * (self.kth_smallest(xs, k - 1) + self.kth_smallest(xs, k))
        return edges

    def weighted_quantile(self, xs, ws, target, bins=256, few=64):
        """The point x* of the values xs (this rank's, sorted; weights ws >= 0) spread over all
        ranks where the weight of the points below reaches `target`: half-way between the
        point that reaches it and the one before. The bracket of _bracket on the weights, its
        few points then gathered. Collective."""
        cw = np.concatenate([[0.0], np.cumsum(ws)])
        i0, i1, base = self._bracket(xs, cw, target, bins, few)
        before = self.max(xs[i0 - 1] if i0 > 0 else -np.inf)      # the point below the bracket
        parts = self.comm.allgather((xs[i0:i1], ws[i0:i1]))
        pts = np.concatenate([q[0] for q in parts])
        wts = np.concatenate([q[1] for q in parts])
        order = np.argsort(pts, kind="stable")
        pts, wts = pts[order], wts[order]
        cum = float(base) + np.cumsum(wts)
        k = min(int(np.searchsorted(cum, target)), pts.size - 1)
        prev = pts[k - 1] if k > 0 else before
        return float(pts[k]) if not np.isfinite(prev) else 0.5 * (float(prev) + float(pts[k]))

    def weighted_edges(self, x, w):
        """Edges giving every rank the same total weight (a per-particle cost) of the points x
        over all ranks, from reductions. Collective."""
        order = np.argsort(np.asarray(x, dtype=np.float64), kind="stable")
        xs = np.asarray(x, dtype=np.float64)[order]
        ws = np.asarray(w, dtype=np.float64)[order]
        total = self.sum(float(ws.sum()))
        edges = np.empty(self.size + 1)
        edges[0], edges[-1] = -np.inf, np.inf
        for r in range(1, self.size):
            edges[r] = self.weighted_quantile(xs, ws, r * total / self.size) if total > 0 else 0.0
        return edges

    def tight(self, margin=1.2):
        """Whether the last ghost layers (edge_widths) came within 1/margin of a strip beside
        them: the strips should widen before the layer outgrows one (the same answer on every
        rank: the widths are allgathered)."""
        halo, over = self.ghosts.last_halo, self.ghosts.last_over
        if halo is None or self.size < 2:
            return False
        if over is not None:                     # supports reaching into an end strip
            ends = self.strip_widths(self.chain_edges, at_sides=True)
            if margin * over[0] > ends[0] or margin * over[1] > ends[-1]:
                return True
        # the halo against the strips as edge_widths checks it (a halo deeper than an end strip
        # asks for nothing beyond that strip's side)
        w = self.strip_widths(self.chain_edges)
        if self.ring:        # entry 0: the seam (between the last strip and strip 0), j + 1: edge j
            beside = np.minimum(np.roll(w, 1), w)
        else:
            beside = np.minimum(w[:-1], w[1:])
        return bool(halo.size == beside.size and np.any(margin * halo > beside))

    def widened(self, edges, min_width):
        """`edges` (of any number of strips) moved as little as possible so that every strip is
        at least min_width wide between the ends (`ends`; an end strip by an open side is
        unbounded): edges pushed right where a strip is too narrow, then left from the other
        end. Where the ends are too close for that, equal shares of the span between them (the
        widest the narrowest strip can be)."""
        e = np.array(edges, dtype=np.float64)
        k = e.size - 1
        lo, hi = self.ends
        prev = lo
        for r in range(1, k):
            if np.isfinite(prev) and e[r] < prev + min_width:
                e[r] = prev + min_width
            prev = e[r]
        nxt = hi
        for r in range(k - 1, 0, -1):
            if np.isfinite(nxt) and e[r] > nxt - min_width:
                e[r] = nxt - min_width
            nxt = e[r]
        if np.all(np.diff(e[1:-1]) >= 0) and \
                np.all(self.strip_widths(e, at_sides=True) >= min_width * (1.0 - 1e-9)):
            return e
        e[1:-1] = lo + (hi - lo) * np.arange(1, k) / k
        return e

    def strip_widths(self, edges, at_sides=False):
        """Width of each strip between `edges` (of any number of strips): an end strip ends at
        the ring's period, else it is unbounded (inf); at_sides: it ends at the side beyond it
        unless that is open (`ends`: a wall, a buffer side, which only the end strip images)."""
        edges = np.asarray(edges, dtype=np.float64)
        w = np.diff(edges)
        lo, hi = self.ends if at_sides else (self.period if self.ring else (-np.inf, np.inf))
        if w.size > 1:
            w[0] = edges[1] - lo
            w[-1] = hi - edges[-2]
        return w

    def strips_that_fit(self, min_width):
        """How many strips (1 .. size) of min_width fit between the ends (`ends`): all of
        them where a side is open (an end strip there is unbounded), else the span over
        min_width, at least 1."""
        lo, hi = self.ends
        if self.size < 2 or not (np.isfinite(lo) and np.isfinite(hi)) or not min_width > 0.0:
            return self.size
        return int(min(self.size, max(1, np.floor((hi - lo) / min_width * (1.0 + 1e-12)))))

    def histogram(self, s, weights=None):
        """Collective: the counts and weights of the values s over all ranks in HIST_BINS coarse
        bins over their range (one Allreduce of the range, one of the bins). Returns
        (bin edges, counts, weights or None) the same on every rank (weights None where some
        rank has none to give, or they sum to 0), or None where no rank has a value."""
        s = np.asarray(s, dtype=np.float64)
        ext = np.array([-s.min(), s.max()] if s.size else [-np.inf, -np.inf])
        got = np.empty(2)
        self.comm.Allreduce(ext, got, op=MPI.MAX)
        lo, hi = -got[0], got[1]
        if not lo <= hi:
            return None
        bins = max(HIST_BINS, 16 * self.size)
        be = np.linspace(lo, np.nextafter(hi, np.inf), bins + 1)
        be[-1] = np.nextafter(hi, np.inf)
        k = np.clip(np.searchsorted(be, s, side="right") - 1, 0, bins - 1)
        mine = np.zeros(2 * bins + 1)
        mine[:bins] = np.bincount(k, minlength=bins)
        if weights is not None:
            mine[bins:2 * bins] = np.bincount(k, weights=np.asarray(weights, float), minlength=bins)
        else:
            mine[-1] = 1.0                       # this rank has no weights
        tot = np.empty_like(mine)
        self.comm.Allreduce(mine, tot, op=MPI.SUM)
        counts, work = tot[:bins], tot[bins:2 * bins]
        return be, counts, (work if tot[-1] == 0.0 and work.sum() > 0.0 else None)

    def cuts(self, s, weights, be, h, k):
        """Collective: the edges (k + 1 of them, open outer ends) of k strips of equal shares of
        the histogram h (counts or weights over the bins `be`, histogram()): each edge's bin cut
        into SUB_BINS, their sums over all ranks in one Allreduce, the edge at the sub-bin
        boundary whose share below is nearest the target. The same on every rank."""
        s = np.asarray(s, dtype=np.float64)
        cum = np.concatenate([[0.0], np.cumsum(h)])
        total = cum[-1]
        edges = np.empty(k + 1)
        edges[0], edges[-1] = -np.inf, np.inf
        if k < 2:
            return edges
        targets = total * np.arange(1, k) / k
        nb = h.size
        j = np.clip(np.searchsorted(cum, targets, side="left") - 1, 0, nb - 1)   # the bins
        subs = np.empty((k - 1, SUB_BINS + 1))
        for i, b in enumerate(j):
            subs[i] = np.linspace(be[b], be[b + 1], SUB_BINS + 1)
            subs[i, -1] = be[b + 1]
        w = np.ones(s.size) if weights is None else np.asarray(weights, dtype=np.float64)
        kb = np.clip(np.searchsorted(be, s, side="right") - 1, 0, nb - 1)
        mine = np.zeros((k - 1, SUB_BINS))
        for i, b in enumerate(j):
            inside = kb == b
            if inside.any():
                q = np.clip(np.searchsorted(subs[i], s[inside], side="right") - 1, 0, SUB_BINS - 1)
                mine[i] = np.bincount(q, weights=w[inside], minlength=SUB_BINS)
        tot = np.empty_like(mine)
        self.comm.Allreduce(mine, tot, op=MPI.SUM)
        for i, b in enumerate(j):
            below = cum[b] + np.concatenate([[0.0], np.cumsum(tot[i])])
            q = int(np.argmin(np.abs(below - targets[i])))
            edges[i + 1] = subs[i, q]
        return np.maximum.accumulate(edges)

    def spread(self, edges):
        """The edges of k <= size strips given to the ranks: the first k - 1 strips to ranks
        0 .. k - 2, the last to rank size - 1, the ranks between holding empty strips (zero
        width at the last strip's low edge); a single strip to rank 0, the others empty at
        its open high end."""
        k = edges.size - 1
        if k == self.size:
            return np.asarray(edges, dtype=np.float64)
        if k == 1:
            out = np.full(self.size + 1, np.inf)
            out[0] = edges[0]
            return out
        out = np.full(self.size + 1, edges[k - 1])
        out[:k] = edges[:k]
        out[-1] = edges[-1]
        return out

    def rebalance(self, fields, x, weights=None, min_width=0.0):
        """Move the strip edges so that every rank owns the same number of particles or, with
        `weights` (a cost per particle, given on every rank), the same work, and send every
        particle to its new owner, however far. The edges come from one histogram of the
        counts and weights along the strips (histogram, cuts: three Allreduces, whatever the
        number of ranks), then every strip is made at least min_width wide (the ghost layer the
        next solve needs; widened). Where the ends have room for fewer strips of that width than
        there are ranks, that many strips are made and the other ranks hold empty strips
        (spread; said once on rank 0). Collective (one alltoall more); returns this rank's new
        fields dict (received blocks in source-rank order)."""
        x = np.asarray(x, dtype=np.float64)
        got = self.histogram(x, weights)
        if got is not None:
            be, counts, work = got
            k = self.strips_that_fit(min_width)
            cut = self.cuts(x, weights if work is not None else None, be,
                            work if work is not None else counts, k)
            self.edges = self.spread(self.widened(cut, min_width))
            self._link()
            self._tell_empty(k, min_width)
        owner = owner_of(x, self.edges)
        # only the particles that change owner travel (a rebalancing moves a few per cent: the
        # rest stays put rather than being copied, pickled and unpickled with them)
        moving = owner != self.rank
        sent = np.flatnonzero(moving)
        by_rank = owner[sent]
        send = [None if r == self.rank else
                {k: v[sent[by_rank == r]] for k, v in fields.items()} for r in range(self.size)]
        recv = self.comm.alltoall(send)
        kept = {k: v[~moving] for k, v in fields.items()} if moving.any() else fields
        recv[self.rank] = kept
        return {k: np.concatenate([recv[r][k] for r in range(self.size)]) for k in fields}

    def _tell_empty(self, k, min_width):
        """Rank 0 says once that some ranks hold empty strips."""
        if k < self.size and not self.told_empty and self.rank == 0:
            strips = f"{k} strip" + ("s" if k != 1 else "")
            print(f"parsw: {self.size - k} of {self.size} ranks hold empty strips (idle): the "
                  f"domain has room for {strips} of the {min_width:.4g} m the ghost layer needs "
                  f"along {'xy'[self.axis]}", file=sys.stderr, flush=True)
        self.told_empty = self.told_empty or k < self.size

    def migrate(self, fields, x):
        """Move owned particles whose x left this strip to their new owner (the neighbour strip
        in the chain of active strips, _link).

        fields: dict name -> array over owned particles (1D float or int64, or 2D float). Returns
        the new dict. Raises DecompositionError on every rank if any particle jumped further than
        one strip (the time step or the strips are wrong)."""
        owner = owner_of(x, self.edges)
        # the neighbours in the chain of active strips (on a ring of two both are the other one)
        go_right = (owner == self.right) if self.right is not None else np.zeros(owner.size, bool)
        go_left = ((owner == self.left) & ~go_right) if self.left is not None \
            else np.zeros(owner.size, bool)
        far = np.any((owner != self.rank) & ~go_left & ~go_right)
        far, moving = self.any_of(far, go_left.any() or go_right.any())     # one reduction
        if far:
            raise DecompositionError("a particle moved by more than one strip in one step")
        if not moving:
            return fields
        keep = ~(go_left | go_right)
        names = list(fields)
        n = x.shape[0]
        cols = np.column_stack([fields[k].reshape(n, -1).astype(np.float64) for k in names]) \
            if n else np.empty((0, sum(1 if fields[k].ndim == 1 else fields[k].shape[1] for k in names)))
        plan = GhostPlan(self.comm, np.flatnonzero(go_left), np.flatnonzero(go_right), n,
                         *self._swap_counts(int(go_left.sum()), int(go_right.sum())),
                         self.left, self.right)
        recv = plan.exchange(cols) if (self.left is not None or self.right is not None) \
            else np.empty((0, cols.shape[1]))
        merged = np.concatenate([cols[keep], recv])
        out = {}
        c = 0
        for k in names:
            a = fields[k]
            w = 1 if a.ndim == 1 else a.shape[1]
            block = merged[:, c] if w == 1 else merged[:, c:c + w]
            out[k] = block.astype(a.dtype) if a.dtype != np.float64 else block.copy()
            c += w
        return out

    # ----------------------------------------------------------------- collection
    def gather_to_root(self, fields):
        """Concatenate each owned array of `fields` on rank 0 (None elsewhere), in rank order."""
        parts = self.comm.gather(fields, root=0)
        if self.rank != 0:
            return None
        return {k: np.concatenate([p[k] for p in parts]) for k in fields}
