"""Periodic redistribution (physics.md 8; the paper's second device): the particles are replaced
by new ones on a Cartesian lattice over the wet area only, with the surface elevation and the
velocity remapped by linear MLS (kernels/mls.py), the total water volume kept exactly and the
momentum kept.

Steps, on every rank for the lattice nodes of its own strip (ghosts give the neighbours' and the
walls' particles):
1. the lattice is the case's initial one (same origin and spacing, so still water is remapped
   onto the nodes it started on), over the wet particles' bounding box grown by their reach;
2. front detection: a node is kept where the Shepard sum S_k = sum_j w_j W_kj >= shepard_min
   (0.5: inside the wet area or on its edge) and the remapped depth exceeds particles.wet_depth,
   outside the obstacles and at least the wall gap (a quarter spacing) away from them;
3. eta and v by MLS (Shepard where the moment matrix is ill conditioned); h_k = eta_k - b(x_k)
   with b the bed itself (not its well-balancing correction: the summation sees the corrected
   bed again as soon as the depth is solved);
4. volumes m_k = D^d h_k / S_lattice as at t = 0; the volume difference V_old - V_new given to
   the moving water in proportion to m_k |v_k| (all scaled by V_old / V_new where nothing moves:
   volume exact to round-off, still water keeps its depth) and the momentum lost, P_old - P_new,
   given back to the moving water in proportion to |v_k| (momentum kept, still water untouched); l0 = hsml_factor D,
   the circular shape (elliptic kernels start afresh from the lattice), new global ids;
5. at a bore (the particles' compression sensor l max(-div v, 0) / c remapped to the node past
   [redistribution] bore_onset) the node's volume and momentum are blended, fully past
   bore_full, towards the locally conservative shares of the particles around it (each
   particle's volume and momentum shared among the nodes in its support by its kernel
   normalised over them: kernels/mls.remap_shares), so that the bore keeps its mass and
   momentum where they are and runs at the speed its jump conditions give.

When: every `redistribution.every` steps, and/or when the disorder of the cloud passes
`redistribution.disorder`: 1 - the mean over particles of the ratio of the smallest to the
largest spread of each particle's neighbours (eigenvalues of T_i = sum_j w_j W_ij x_ij x_ij^T, in
the particle's own kernel metric; Redistribution.disorder: 0.008 on a lattice, larger once
particles line up in columns and part), checked every `redistribution.check_every` steps. After a redistribution the
strips are rebalanced (Domain.rebalance) so every rank owns the same number of new particles."""
import numpy as np

from parsw.kernels.anisotropic import inverse_metric
from parsw.kernels.mls import mls_points, remap_shares
from parsw.kernels.neighbours import make_grid
from parsw.kernels.smoothing import KERNEL_IDS
from parsw.lattice import axes, initial_hsml, lattice_sum, make_particles, wall_gap
from parsw.parallel.mpi import MPI
from parsw.particles import Particles

RCOND = 1e-3        # det M / prod diag M below this: Shepard instead of the linear MLS


class Redistribution:
    """The schedule and the remapping of one run (see the module docstring)."""

    def __init__(self, case, physics, domain):
        self.case = case
        self.physics = physics
        self.domain = domain
        r = case.redistribution
        self.every = r.every
        self.threshold = r.disorder
        self.check_every = r.check_every
        self.shepard_min = r.shepard_min
        self.count = 0
        self.last = {}

    @property
    def enabled(self):
        return bool(self.every or self.threshold)

    def due(self, step, p):
        """Whether to redistribute after step `step` (collective when the disorder is checked)."""
        if self.every and step % self.every == 0:
            return True
        if self.threshold and step % self.check_every == 0:
            return self.disorder(p) > self.threshold
        return False

    # ------------------------------------------------------------------ local particle sums
    def _local(self, p):
        """Owned + ghost particles around this strip: (x, y, fields, volume, depth, hsml, minv,
        aniso, grid, reach) with fields (eta, vx, vy) as an (n, 3) array."""
        ph = self.physics
        dom = self.domain
        aniso = ph.aniso
        minv, amax = ph.shape(p.metric()) if aniso else ph.circle(p.n)
        lmax = dom.max(float((p.hsml * amax).max()) if p.n else 0.0)
        reach = 2.0 * lmax * 1.001
        drift = dom.max(ph.drift(p))
        eta = p.depth + ph.bed_at(p.x, p.y)
        fields = [(p.volume, "s", "volume"), (p.depth, "s", "depth"), (p.hsml, "s", "hsml"),
                  (eta, "s", "eta"), (p.vx, "vx", "vx"), (p.vy, "vy", "vy"),
                  (self._shock(p), "s", "shock"), (np.ones(p.n), "s", "water")]
        if aniso:
            fields.append((p.metric(), "m", "metric"))
        plan, xl, yl, ml, hl, ll, el, ul, vl, sl, wl, *rest = dom.ghost_plan(p.x, p.y, reach,
                                                                             drift, *fields)
        if aniso:
            minv = np.empty((xl.size, 3))
            inverse_metric(rest[0], minv, np.empty(xl.size))
        # the remap reads the water only: a buffer side's particles (and their images) carry
        # its face state for the forces (2 face - interior where it imposes a depth), not the
        # water's surface; the owned and halo rows come first
        n_real = plan.n_owned + plan.n_halo
        if not wl.all():
            water = wl > 0.0
            xl, yl, ml, hl, ll, el, ul, vl, sl = (a[water] for a in (xl, yl, ml, hl, ll, el, ul,
                                                                      vl, sl))
            if aniso:
                minv = minv[water]
        grid = make_grid(xl, yl, max(reach, 1e-300))
        f = np.ascontiguousarray(np.column_stack([el, ul, vl, sl]))
        return xl, yl, f, ml, hl, ll, minv, aniso, grid, reach, n_real

    def _mls(self, local, px, py):
        xl, yl, f, ml, hl, ll, minv, aniso, grid, _, _ = local
        out = np.zeros((px.size, f.shape[1]))
        s = np.zeros(px.size)
        used = np.zeros(px.size, np.int64)
        t = np.zeros((px.size, 3))
        if xl.size:
            mls_points(np.ascontiguousarray(px, dtype=float), np.ascontiguousarray(py, dtype=float),
                       xl, yl, f, ml, hl, ll, minv, aniso, KERNEL_IDS[self.case.numerics.kernel],
                       self.case.case.dim, self.case.particles.spacing, RCOND,
                       grid, out, s, used, t)
        return out, s, used, t

    def _shock(self, p):
        """The compression sensor of the owned particles, sigma = l max(d ln h / dt, 0) / c
        from the continuity rate of the last evaluation (0 where it is not known): about 0.3 - 1
        in a bore, below 0.02 in a resolved smooth wave, 0 in an expanding flow."""
        rate = self.physics.dlnh
        if rate is None or rate.shape[0] != p.n:
            return np.zeros(p.n)
        c = np.sqrt(self.physics.g * p.depth) + 1e-300
        return np.maximum(rate, 0.0) * p.hsml / c

    def _conservative(self, local, px, py, area, h, val, keep):
        """Where a bore compresses the water (the compression sensor remapped to the node,
        theta = its ramp from [redistribution] bore_onset to bore_full), the node's volume and
        momentum are blended towards the locally conservative shares of the particles around it
        (kernels/mls.remap_shares): m = (1 - theta) m_MLS + theta m_shares, likewise m v. The
        MLS remap alone is not conservative across a bore (its volume and momentum defects go
        to all the moving water), and a bore over thin water then runs late: Stoker's bore at
        depth ratio 0.01 runs late and its plateau stands too deep (docs/physics.md 8).
        Returns (h, val, keep)."""
        xl, yl, f, ml, hl, ll, minv, aniso, grid, reach, n_real = local
        case = self.case
        nm = case.numerics
        r = case.redistribution
        theta = np.clip((val[:, 3] - r.bore_onset) / (r.bore_full - r.bore_onset), 0.0, 1.0)
        if not self.domain.any(bool(theta.any())):
            return h, val, keep
        xs, ys, dx, dy = axes(case)
        two_d = case.case.dim == 2
        ix = np.rint((px - xs[0]) / dx).astype(np.int64)
        iy = np.rint((py - ys[0]) / dy).astype(np.int64) if two_d else np.zeros(px.size, np.int64)
        m = np.zeros(px.size)
        mx = np.zeros(px.size)
        my = np.zeros(px.size)
        if px.size:
            # the window of every node the water particles here reach (so that each particle's
            # normalisation sees the same obstacles on every rank)
            n = n_real
            i0 = max(0, min(int(ix.min()), int(np.floor((xl[:n].min() - reach - xs[0]) / dx))))
            i1 = min(xs.size - 1, max(int(ix.max()), int(np.ceil((xl[:n].max() + reach - xs[0]) / dx))))
            j0, j1 = 0, 0
            if two_d:
                j0 = max(0, min(int(iy.min()), int(np.floor((yl[:n].min() - reach - ys[0]) / dy))))
                j1 = min(ys.size - 1, max(int(iy.max()), int(np.ceil((yl[:n].max() + reach - ys[0]) / dy))))
            admit = -np.ones((i1 - i0 + 1, j1 - j0 + 1), np.int64)
            if self.domain.obstacles:
                gx, gy = np.meshgrid(xs[i0:i1 + 1], ys[j0:j1 + 1], indexing="ij")
                clear = self.domain.obstacles.clear(gx.ravel(), gy.ravel(), wall_gap(case))
                admit[~clear.reshape(admit.shape)] = 0
            code = np.arange(1, px.size + 1)
            admit[ix - i0, iy - j0] = np.where(admit[ix - i0, iy - j0] == 0, 0, code)
            # the water particles only: owned and halo (not the buffers' or the walls' images;
            # along a periodic axis the lattice indices wrap instead)
            remap_shares(xl[:n], yl[:n], ml[:n], np.ascontiguousarray(f[:n, 1]),
                         np.ascontiguousarray(f[:n, 2]), ll[:n], minv[:n] if aniso else minv,
                         aniso, KERNEL_IDS[nm.kernel], case.case.dim, float(xs[0]), float(ys[0]),
                         dx, dy, xs.size, ys.size, case.domain.x_lo == "periodic",
                         two_d and case.domain.y_lo == "periodic", admit, i0, j0, m, mx, my)
        norm = lattice_sum(KERNEL_IDS[nm.kernel], case.case.dim, initial_hsml(case), dx, dy)
        m_mls = np.where(keep, area * np.maximum(h, 0.0) / norm, 0.0)
        mb = (1.0 - theta) * m_mls + theta * m
        pxb = (1.0 - theta) * m_mls * val[:, 1] + theta * mx
        pyb = (1.0 - theta) * m_mls * val[:, 2] + theta * my
        hb = mb * norm / area
        blend = theta > 0.0
        # nodes the MLS front detection drops stay dropped (the shares of a particle at a front
        # reach a support beyond it: no thin sheet spread ahead of the water), their volume to
        # step 4's correction
        keep = keep & np.where(blend, hb > case.particles.wet_depth, True)
        val = val.copy()
        safe = np.where(mb > 0.0, mb, 1.0)
        val[blend, 1] = (pxb / safe)[blend]
        val[blend, 2] = (pyb / safe)[blend]
        return np.where(blend, hb, h), val, keep

    def disorder(self, p):
        """1 - the mean over all particles of lambda_min / lambda_max of the spread of their
        neighbours, T_i = sum_j w_j W_ij x_ij x_ij^T, measured in the particle's own kernel metric
        (M_i^-1 T_i) with the elliptic kernel (collective; 0 in 1D)."""
        if self.case.case.dim == 1:
            return 0.0
        local = self._local(p)
        _, _, _, t = self._mls(local, p.x, p.y)
        if self.physics.aniso:
            mi, _ = self.physics.shape(p.metric())
            a = mi[:, 0] * t[:, 0] + mi[:, 1] * t[:, 1]
            b = mi[:, 0] * t[:, 1] + mi[:, 1] * t[:, 2]
            c = mi[:, 1] * t[:, 0] + mi[:, 2] * t[:, 1]
            d = mi[:, 1] * t[:, 1] + mi[:, 2] * t[:, 2]
        else:
            a, b, c, d = t[:, 0], t[:, 1], t[:, 1], t[:, 2]
        half = 0.5 * (a + d)
        root = np.sqrt(np.maximum(half * half - (a * d - b * c), 0.0))
        ratio = np.where(half + root > 0, (half - root) / np.where(half + root > 0, half + root, 1),
                         1.0)
        n = self.domain.sum(p.n)
        return 1.0 - self.domain.sum(float(ratio.sum())) / max(n, 1)

    # ------------------------------------------------------------------ the remap
    def nodes(self, p, reach):
        """This strip's lattice nodes inside the wet particles' bounding box grown by `reach`,
        line by line along the strips (by x then y; by y then x for strips along y)."""
        dom = self.domain
        xs, ys, dx, dy = axes(self.case)
        big = np.inf
        lo_x = dom.min(p.x.min() if p.n else big) - reach
        hi_x = dom.max(p.x.max() if p.n else -big) + reach
        if self.case.case.dim == 2:
            lo_y = dom.min(p.y.min() if p.n else big) - reach
            hi_y = dom.max(p.y.max() if p.n else -big) + reach
        else:
            lo_y, hi_y = -big, big
        e0, e1 = dom.edges[dom.rank], dom.edges[dom.rank + 1]
        if dom.axis == 0:
            xs = xs[(xs >= max(lo_x, e0)) & (xs < min(hi_x, e1))]
            ys = ys[(ys >= lo_y) & (ys <= hi_y)]
            X, Y = np.meshgrid(xs, ys, indexing="ij")
        else:
            xs = xs[(xs >= lo_x) & (xs <= hi_x)]
            ys = ys[(ys >= max(lo_y, e0)) & (ys < min(hi_y, e1))]
            Y, X = np.meshgrid(ys, xs, indexing="ij")
        return X.ravel(), Y.ravel(), dx * dy if self.case.case.dim == 2 else dx

    def __call__(self, p):
        """The new particles of this rank (collective; before rebalancing)."""
        dom = self.domain
        case = self.case
        local = self._local(p)
        n_before = dom.sum(p.n)
        # water past an open side has left the domain: it keeps its particles, and the remap
        # (onto the domain's lattice) keeps the volume inside, never refilling what left
        past = dom.boundaries.past_open(p.x, p.y)
        beyond = None
        if dom.any(past.any()):
            beyond = p.subset(np.flatnonzero(past))
            p = p.subset(np.flatnonzero(~past))
        px, py, area = self.nodes(p, local[-2])
        val, s, used, _ = self._mls(local, px, py)
        bed = self.physics.bed
        b = bed.at(px, py, corrected=False)[0] if self.physics.has_bed else np.zeros(px.size)
        h = val[:, 0] - b
        keep = (s >= self.shepard_min) & (h > case.particles.wet_depth)
        h, val, keep = self._conservative(local, px, py, area, h, val, keep)
        if dom.obstacles:
            # no node inside an obstacle or closer to it than the wall gap (lattice nodes can lie
            # anywhere near a slanted edge)
            keep &= dom.obstacles.clear(px, py, wall_gap(case))
        n_new = int(keep.sum())
        new = make_particles(case, px[keep], py[keep], h[keep], np.full(n_new, area),
                         val[keep, 1].copy(), val[keep, 2].copy())
        # volume exactly, then momentum. The volume the remap gained or lost (at fronts and kinks,
        # where the interpolation smooths) goes to the moving water, dm_k ~ m_k |v_k|, so that
        # still water keeps its depth exactly; uniformly where nothing moves
        speed = np.hypot(new.vx, new.vy)
        loc = np.array([float(p.volume.sum()), float(new.volume.sum()), float((new.volume * speed).sum())])
        tot = np.empty(3)
        dom.comm.Allreduce(loc, tot, op=MPI.SUM)
        v_old, v_new, v_moving = tot
        if v_new <= 0.0:
            raise RuntimeError("redistribution found no wet lattice node")
        dv = v_old - v_new
        # each volume scaled by 1 + dv |v_k| / sum_j m_j |v_j|: at least a half where the loss
        # is small enough (dv > -V_moving / (2 max |v|)), else every volume alike
        fastest = dom.max(float(speed.max()) if new.n else 0.0)
        if v_moving > 0.0 and dv > -0.5 * v_moving / fastest:
            new.volume *= 1.0 + dv * speed / v_moving
        else:
            new.volume *= v_old / v_new
        # momentum: the lost (P_old - P_new) goes to the moving water, dv_k ~ |v_k|, so that
        # still water stays exactly still (uniform where nothing moves)
        loc = np.array([float((p.volume * p.vx).sum()), float((p.volume * p.vy).sum()),
                        float((new.volume * new.vx).sum()), float((new.volume * new.vy).sum()),
                        float((new.volume * speed).sum())])
        tot = np.empty(5)
        dom.comm.Allreduce(loc, tot, op=MPI.SUM)
        dp = tot[0:2] - tot[2:4]
        weight = speed / tot[4] if tot[4] > 0.0 else np.full(new.n, 1.0 / v_old)
        new.vx += dp[0] * weight
        if case.case.dim == 2:
            new.vy += dp[1] * weight
        offset = dom.comm.exscan(n_new) if dom.size > 1 else 0
        new.gid += int(offset or 0)
        volume_change = dom.sum(float(new.volume.sum())) - v_old
        shepard = dom.sum(int((keep & (used == 0)).sum()))
        if beyond is not None:            # ids after all the new ones
            n_all = dom.sum(n_new)
            off = dom.comm.exscan(beyond.n) if dom.size > 1 else 0
            beyond.gid = n_all + int(off or 0) + np.arange(beyond.n, dtype=np.int64)
            new = Particles(**{k: np.concatenate([getattr(new, k), getattr(beyond, k)])
                               for k in new.as_dict()})
            n_new = new.n
        self.count += 1
        self.last = dict(particles_before=n_before, particles_after=dom.sum(n_new),
                         shepard_nodes=shepard, volume_change=volume_change)
        return new


__all__ = ["Redistribution"]
