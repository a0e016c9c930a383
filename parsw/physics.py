"""Right-hand side of the SWE-SPH equations for the terms a case enables.

`ShallowWater.evaluate(p)` is one RK stage's work: ghosts for the current positions, the
Newton-Raphson depth solve, ghosts of the new depths, then the accelerations. The kernels do the
arithmetic; this class only wires them to the Domain."""
import time

import numpy as np

from parsw.cases import hsml_cap
from parsw.kernels.anisotropic import inverse_metric, velocity_gradient
from parsw.kernels.depth import solve_depth
from parsw.bathymetry import bed_of
from parsw.kernels.momentum import accel_eta, accel_variational, accel_vila, renormalisation_matrix
from parsw.kernels.neighbours import bin_particles, cell_grid
from parsw.kernels.smoothing import KERNEL_IDS

SKIN = 0.1          # ghosts reach 2 l_max (1 + SKIN): l may grow 10 % in a solve without a rebuild
CELL_QUANTILE = 0.9  # cells are 2 (1 + SKIN) l_q wide, l_q this quantile of the owned l: most
                     # particles search 3x3 cells, the few large ones at fronts search more rings


class DepthSolveError(RuntimeError):
    """Newton-Raphson did not converge for some particles."""


class ShallowWater:
    """SWE-SPH physics of one case over one Domain."""

    def __init__(self, case, domain):
        self.case = case
        self.domain = domain
        self.dim = case.case.dim
        self.kind = KERNEL_IDS[case.numerics.kernel]
        self.g = case.numerics.gravity
        self.tol = case.numerics.depth_tol
        self.maxiter = case.numerics.depth_maxiter
        self.cap = hsml_cap(case)
        self.vila = case.numerics.momentum == "vila"
        self.bed = bed_of(case)
        self.has_bed = not self.bed.flat          # a flat bed costs nothing: no bed term at all
        self.eta_form = case.numerics.momentum == "eta_gradient"
        self.residual = None       # rest-state acceleration rasters (Simulation.balance_forces)
        self.terrain = self.has_bed and case.bed.terrain_following
        self.aniso = case.numerics.kernel_shape == "elliptic"
        self.grad = None          # velocity gradient of the owned particles (elliptic kernel)
        v = case.viscosity
        self.visc = (v.alpha, v.beta, v.eps)
        self.lmax = None
        self.stats = dict(evaluations=0, depth_s=0.0, force_s=0.0, ghost_s=0.0, pairs=0,
                          ghosts=0, rebuilds=0, nr_iter_max=0)

    def _bed_terms(self, p, bed, ax, ay):
        """Add the bed to the accelerations in place. On entry ax, ay are the internal forces -t
        (plain forms) or -g grad eta (eta form, bed included). Terrain-following (physics.md 3):
        a = -[(g + v.K v - t.grad b) / (1 + |grad b|^2)] grad b - t."""
        g = self.g
        _, bx, by, bxx, bxy, byy = bed
        if self.terrain:
            if self.eta_form:             # internal part: -g grad eta + g grad b = -g grad h
                ax += g * bx
                ay += g * by
            vkv = p.vx * (bxx * p.vx + bxy * p.vy) + p.vy * (bxy * p.vx + byy * p.vy)
            s = (g + vkv + ax * bx + ay * by) / (1.0 + bx * bx + by * by)
            ax -= s * bx
            ay -= s * by
        elif not self.eta_form:
            ax -= g * bx
            ay -= g * by

    def bed_at(self, x, y):
        """Bed elevation at points (zeros on a flat bed)."""
        return self.bed(x, y) if self.has_bed else np.zeros_like(np.asarray(x, dtype=float))

    @staticmethod
    def shape(metric):
        """(M^-1, a_max) of shape metrics (n, 3)."""
        n = metric.shape[0]
        minv = np.empty((n, 3))
        amax = np.empty(n)
        inverse_metric(metric, minv, amax)
        return minv, amax

    @staticmethod
    def _circle(n):
        """The circular kernel: M^-1 is never read, a_max = 1."""
        return np.empty((0, 3)), np.ones(n)

    def _drift(self, p):
        """How far owned particles are outside this strip (and the y range): ghost width margin."""
        if p.n == 0:
            return 0.0
        e = self.domain.edges
        r = self.domain.rank
        d = max(0.0, float(e[r] - p.x.min()), float(p.x.max() - e[r + 1]))
        if self.domain.y_kind is not None:
            y0, y1 = self.domain.y_range
            d = max(d, float(y0 - p.y.min()), float(p.y.max() - y1))
        return d

    def solve(self, p):
        """Ghosts for the current positions and the Newton-Raphson depth solve of the owned
        particles (updates p.depth, p.hsml, p.alpha). Returns what the force sweep needs."""
        dom = self.domain
        st = self.stats
        st["evaluations"] += 1
        minv, amax = self.shape(p.metric()) if self.aniso else self._circle(p.n)
        # the largest semi-axis here, from the last solve (or carried by migrated particles)
        self.lmax = float((p.hsml * amax).max()) if p.n else 0.0
        lq = dom.max(np.quantile(p.hsml * amax, CELL_QUANTILE) if p.n else 0.0)
        cell = 2.0 * (1.0 + SKIN) * lq
        drift = dom.max(self._drift(p))
        while True:
            t0 = time.perf_counter()
            reach = min(self.lmax * (1.0 + SKIN), self.cap)
            plan, xl, yl, ml, cl = dom.ghost_plan(p.x, p.y, 2.0 * reach, drift, (p.mass, "s"),
                                                 (p.hsml_coef, "s"))
            grid = cell_grid(xl, yl, cell)
            cs, ci = bin_particles(xl, yl, grid[0], grid[1], cell, grid[2], grid[3])
            t1 = time.perf_counter()
            worst, nfail, nheld = solve_depth(xl, yl, ml, cl, p.depth, p.n, self.kind, self.dim,
                                              self.tol, self.maxiter, self.cap, reach, minv, amax,
                                              self.aniso, grid[0], grid[1],
                                              cell, grid[2], grid[3], cs, ci,
                                              p.depth, p.hsml, p.alpha)
            t2 = time.perf_counter()
            st["ghost_s"] += t1 - t0
            st["depth_s"] += t2 - t1
            if not dom.any(nheld > 0):
                break
            st["rebuilds"] += 1
            if nheld > 0:
                self.lmax = min(self.lmax * (1.0 + 4 * SKIN), self.cap)
        self.cell = cell
        if dom.any(nfail > 0):
            raise DepthSolveError(f"depth solve did not converge to {self.tol:g} in "
                                  f"{self.maxiter} iterations for some particles")
        st["nr_iter_max"] = max(st["nr_iter_max"], worst)
        return plan, xl, yl, ml, grid, cell, cs, ci, minv, amax

    def evaluate(self, p):
        """Solve the depth of the owned particles at their current positions (updates p.depth,
        p.hsml, p.alpha) and return their accelerations (ax, ay)."""
        st = self.stats
        plan, xl, yl, ml, grid, cell, cs, ci, minv, amax = self.solve(p)
        t0 = time.perf_counter()
        fields = [(p.vx, "vx"), (p.vy, "vy"), (p.depth, "s"), (p.hsml, "s"), (p.alpha, "s")]
        bed = self.bed.at(p.x, p.y) if (self.has_bed or self.eta_form) else None
        if self.eta_form:
            fields.append((p.depth + bed[0], "s"))
        if self.aniso:
            fields.append((p.metric(), "m"))
        vx, vy, hl, ll, al, *rest = plan.gather(*fields)
        el = rest.pop(0) if self.eta_form else None
        minv_l, amax_l = self.shape(rest[0]) if self.aniso else self._circle(plan.n_local)
        ax = np.empty(p.n)
        ay = np.empty(p.n)
        va, vb, ve = self.visc
        args = (grid[0], grid[1], cell, grid[2], grid[3], cs, ci)
        if self.vila or self.aniso or self.eta_form:
            b = np.empty((p.n, 4))
            renormalisation_matrix(xl, yl, ml, hl, ll, minv_l, amax_l, self.aniso, p.n, self.kind,
                                   self.dim, *args, b)
        if self.aniso:
            self.grad = np.empty((p.n, 4))
            velocity_gradient(xl, yl, vx, vy, ml, hl, ll, b, minv_l, amax_l, p.n, self.kind, True,
                              *args, self.grad)
        if self.eta_form:
            t1 = time.perf_counter()
            npairs = accel_eta(xl, yl, vx, vy, ml, hl, ll, el, b, minv_l, amax_l, self.aniso, p.n,
                               self.kind, self.dim, self.g, va, vb, ve, *args, ax, ay)
        elif self.vila:
            (bl,) = plan.gather((b, "t"))
            t1 = time.perf_counter()
            npairs = accel_vila(xl, yl, vx, vy, ml, hl, ll, bl, minv_l, amax_l, self.aniso, p.n,
                                self.kind, self.dim, self.g, va, vb, ve, *args, ax, ay)
        else:
            t1 = time.perf_counter()
            npairs = accel_variational(xl, yl, vx, vy, ml, hl, ll, al, minv_l, amax_l, self.aniso,
                                       p.n, self.kind, self.dim, self.g, va, vb, ve, *args, ax, ay)
        if self.has_bed:
            self._bed_terms(p, bed, ax, ay)
        if self.residual is not None:      # well-balancing: minus the rest state's residual
            ax -= self.residual[0].value(p.x, p.y)
            ay -= self.residual[1].value(p.x, p.y)
        t2 = time.perf_counter()
        st["ghost_s"] += t1 - t0
        st["force_s"] += t2 - t1
        st["pairs"] += npairs
        st["ghosts"] = plan.n_local - plan.n_owned
        st["halo"] = plan.n_halo
        return ax, ay
