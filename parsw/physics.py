"""Right-hand side of the SWE-SPH equations for the terms a case enables.

`ShallowWater.evaluate(p)` is one evaluation (a leapfrog step, an RK stage): ghosts for the
current positions, the Newton-Raphson depth solve, ghosts of the new depths, then the
accelerations by the case's momentum form (parsw/forms.py) and the bed terms;
`ShallowWater.pre_step` and `post_step` are what the physics does before and after a step (the
friction's two halves; kernel shapes). The
kernels do the arithmetic; this class only wires them to the Domain."""
import time

import numpy as np

from parsw.bathymetry import bed_of
from parsw.forms import FORMS, Local
from parsw.kernels.anisotropic import evolve_metric, inverse_metric
from parsw.kernels.depth import solve_depth
from parsw.friction import friction_of
from parsw.kernels.friction import apply_manning, apply_manning_field
from parsw.kernels.momentum import renormalise, renormalise_dh
from parsw.kernels.neighbours import fit_cell, make_grid
from parsw.kernels.records import Sph, make_support
from parsw.kernels.smoothing import KERNEL_IDS
from parsw.lattice import hsml_cap, hsml_floor, initial_hsml
from parsw.parallel.ghosts import SKIN

CELL_QUANTILE = 0.9  # cells are CELL_SCALE (1 + SKIN) l_q wide, l_q this quantile of this rank's
CELL_SCALE = 0.7     # own l: a support box (half-width 2 l) spans 5-7 cells a side, so it overlaps
                     # little more than itself (wider cells give more candidates per pair, finer
                     # ones more cells to visit); a quantile of each rank's own particles, so
                     # that a strip of deep still water is not binned for the large particles of
                     # a front on another strip (docs/scaling.md, the cell size)


FORCE_TERMS = 1.6    # a force sweep's cost per neighbour of a particle in depth-solve kernel terms
                     # (the bench's ns per term and per neighbour: `parsw bench` prints both)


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
        self.l0 = initial_hsml(case)
        self.floor = hsml_floor(case)
        self.form = FORMS[case.numerics.momentum]
        self.bed = bed_of(case)
        self.has_bed = not self.bed.flat          # a flat bed costs nothing: no bed term at all
        self.friction = friction_of(case)         # one n (uniform) costs nothing: the scalar kernel
        self.residual = None       # rest-state acceleration rasters (Simulation.balance_forces)
        self.all_shock = False     # the hybrid form as Vila's alone (its rest-state residual)
        self.terrain = self.has_bed and case.bed.terrain_following
        self.aniso = case.numerics.kernel_shape == "elliptic"
        self.grad = None          # velocity gradient of the owned particles (elliptic kernel)
        v = case.viscosity
        self.num = Sph(self.kind, self.dim, float(self.g), float(v.alpha), float(v.beta),
                       float(v.eps), float(v.switch_pair) if v.switch != "off" else 0.0)
        self.lmax = None
        self.cost = None          # per owned particle, (depth terms, neighbours) of the last solve
        self.dlnh = None          # d ln h / dt of the owned particles at the last evaluation
        self.stats = dict(evaluations=0, depth_s=0.0, force_s=0.0, ghost_s=0.0, renorm_s=0.0, pairs=0,
                          ghosts=0, rebuilds=0, edge_holds=0, nr_iter_max=0, nr_iterations=0, solves=0,
                          depth_terms=0, force_neighbours=0)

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
    def circle(n):
        """The circular kernel: M^-1 is never read, a_max = 1."""
        return np.empty((0, 3)), np.ones(n)

    def drift(self, p):
        """How far owned particles are outside this strip (and the range across it): ghost width
        margin (GhostLayer.drift)."""
        return self.domain.ghosts.drift(p.x, p.y)

    @property
    def narrow_halo(self):
        """Halos at the strip edges from the particles near them (GhostLayer.narrow)."""
        return self.domain.ghosts.narrow

    @narrow_halo.setter
    def narrow_halo(self, on):
        self.domain.ghosts.narrow = bool(on)

    def switch(self, p, compression):
        """Per-particle viscosity switch s in [0, 1] (alpha_ij = alpha (s_i + s_j) / 2) of
        [viscosity] switch = "compression": s = min(1, max(s_min, l max(-div v, 0) / (c K))) from
        the compression rate -div v (inf where unknown: s = 1). A bore (-div v ~ c / l) gets the
        full alpha, a long wave (-div v l / c ~ l / wavelength) little; a pair closing in fast
        gets it whatever its particles' switches say (momentum.pair_alpha: a thinning sheet that
        slams into a wall)."""
        v = self.case.viscosity
        c = np.sqrt(self.g * p.depth)
        s = np.maximum(compression, 0.0) * p.hsml / (c * v.switch_scale + 1e-300)
        return np.minimum(1.0, np.maximum(s, v.switch_min))

    def shock(self, p, compression):
        """The hybrid form's sensor theta in [0, 1] of the owned particles: the compression
        across a support against the wave speed, s = l max(-div v, 0) / c, ramped linearly from
        0 at [numerics] shock_onset to 1 at shock_full. A bore or a hydraulic jump closes the
        flow by about its wave speed over a few smoothing lengths (s = 0.3 - 1); a smooth flow
        changes over its own length L >> l (s ~ l / L: about 0.02 in the lee of SWASHES'
        subcritical bump at dx 0.1, an estimate; the steady bump has no particle at s >= 0.1 at
        its end), so the defaults (0.2, 0.5) give the conservative form to shocks alone. Water at rest has s = 0 exactly: the rest state sees
        only the eta_mean form."""
        nm = self.case.numerics
        c = np.sqrt(self.g * p.depth) + 1e-300
        sigma = np.maximum(compression, 0.0) * p.hsml / c
        return np.clip((sigma - nm.shock_onset) / (nm.shock_full - nm.shock_onset), 0.0, 1.0)

    def guess(self, p, dt):
        """First depths for the solve: the continuity equation over the dt since the last
        evaluation, h exp(dt d ln h/dt) (the last depths where that rate is not known)."""
        if dt == 0.0 or self.dlnh is None or self.dlnh.shape[0] != p.n:
            return p.depth
        return p.depth * np.exp(np.clip(dt * self.dlnh, -0.5, 0.5))

    def solve(self, p, dt=0.0):
        """Ghosts for the current positions and the Newton-Raphson depth solve of the owned
        particles (updates p.depth, p.hsml, p.alpha), from the guess after dt since the last
        evaluation. Returns what the force sweep needs.

        Every support may grow by the skin in the solve without a rebuild: the ghost layer
        (parallel/ghosts.py) bounds each l a_max (solve_depth's hsml_reach) by how far its
        ghosts reach, and a particle held at that bound below hsml_max is told back to it,
        which widens what held it; the solve is then done again."""
        dom = self.domain
        layer = dom.ghosts
        guess = self.guess(p, dt)
        st = self.stats
        st["evaluations"] += 1
        minv, amax = self.shape(p.metric()) if self.aniso else self.circle(p.n)
        # the largest semi-axis here, from the last solve (or carried by migrated particles)
        lq = float(np.quantile(p.hsml * amax, CELL_QUANTILE)) if p.n else 0.0
        if not lq > 0.0:               # no water here yet (a dry start, water to come in)
            lq = self.l0
        cell = CELL_SCALE * (1.0 + SKIN) * lq
        clock = dom.clock
        with clock("ghosts"):
            layer.begin(p.x, p.y, p.hsml * amax, self.cap, st)
        held = np.zeros(p.n, np.bool_)
        cost = np.empty((p.n, 2), np.int64)
        while True:
            t0 = time.perf_counter()
            with clock("ghosts"):
                plan, xl, yl, (ml, cl), limit = layer.build(p.x, p.y, p.hsml * amax,
                                                            (p.volume, "s", "volume"),
                                                            (p.hsml_coef, "s", "hsml_coef"))
            with clock("cells"):
                grid = make_grid(xl, yl, fit_cell(cell, xl, yl))
            t1 = time.perf_counter()
            with clock("depth"):
                worst, nfail, nheld, iters = solve_depth(
                    xl, yl, ml, cl, guess, p.n, self.kind, self.dim, self.tol, self.maxiter,
                    self.cap, limit, minv, amax, self.aniso, grid, p.depth, p.hsml, p.alpha,
                    self.floor, held, cost)
            t2 = time.perf_counter()
            st["ghost_s"] += t1 - t0
            st["depth_s"] += t2 - t1
            st["nr_iterations"] += iters
            st["solves"] += p.n
            again, failed = layer.held(held, nheld, nfail > 0)    # one reduction for both
            if not again:
                break
        self.lmax = layer.lmax
        self.cell = grid.cell
        self.cost = cost
        st["depth_terms"] += int(cost[:, 0].sum())
        st["force_neighbours"] += int(cost[:, 1].sum())
        if failed:
            raise DepthSolveError(f"depth solve did not converge to {self.tol:g} in "
                                  f"{self.maxiter} iterations for some particles")
        st["nr_iter_max"] = max(st["nr_iter_max"], worst)
        return plan, xl, yl, ml, grid

    @property
    def work(self):
        """Each owned particle's work in kernel terms at the last solve (None before one): its
        depth terms and its force pairs (the neighbours of the final l, FORCE_TERMS terms
        each). What work-balanced strips weigh."""
        c = self.cost
        return None if c is None else c[:, 0] + FORCE_TERMS * c[:, 1]

    def evaluate(self, p, dt=0.0):
        """Solve the depth of the owned particles at their current positions (updates p.depth,
        p.hsml, p.alpha; dt: the time since the last evaluation, for the first guess) and return
        their accelerations (ax, ay)."""
        plan, xl, yl, ml, grid = self.solve(p, dt)
        with self.domain.clock("forces"):
            return self._forces(p, plan, xl, yl, ml, grid)

    def _forces(self, p, plan, xl, yl, ml, grid):
        """The accelerations of the owned particles from their solved depths (evaluate); the
        gathers of the ghosts' fields are booked to the clock's "ghosts"."""
        st = self.stats
        clock = self.domain.clock
        t0 = time.perf_counter()
        form = self.form
        fields = [(p.vx, "vx", "vx"), (p.vy, "vy", "vy"), (p.depth, "s", "depth"),
                  (p.hsml, "s", "hsml"), (p.alpha, "s", "alpha")]
        bed = self.bed.at(p.x, p.y) if (self.has_bed or form.surface) else None
        if form.surface:
            fields.append((p.depth + bed[0], "s", "eta"))
        if self.aniso:
            fields.append((p.metric(), "m", "metric"))
        with clock("ghosts"):
            vx, vy, hl, ll, al, *rest = plan.gather(*fields)
        el = rest.pop(0) if form.surface else None
        minv_l = self.shape(rest[0])[0] if self.aniso else self.circle(plan.n_local)[0]
        sup = make_support(ll, minv_l, self.aniso)
        num = self.num
        ax = np.empty(p.n)
        ay = np.empty(p.n)
        rate = np.empty(p.n)
        t1 = time.perf_counter()
        switch = self.case.viscosity.switch != "off"
        renorm = form.renormalised or self.aniso
        b = None
        if renorm:
            # one sweep: the renormalisation B, and the velocity gradient that the elliptic
            # kernel and the viscosity switch need
            b = np.empty((p.n, 4))
            if form.reconstruct:           # ... and the depth gradient of the reconstruction
                grad = np.empty((p.n, 4))
                dh = np.empty((p.n, 2))
                renormalise_dh(xl, yl, vx, vy, ml, hl, sup, grid, num, p.n, b, grad, dh)
            else:
                want = self.aniso or switch or form.hybrid
                grad = np.empty((p.n if want else 0, 4))
                renormalise(xl, yl, vx, vy, ml, hl, sup, grid, num, p.n, want, b, grad)
            if self.aniso:
                self.grad = grad
        t2 = time.perf_counter()
        ghost_s = t1 - t0
        renorm_s = t2 - t1
        if switch:
            # -div v of this evaluation where the renormalisation sweep runs anyway; else the
            # continuity rate of the last one (no extra sweep; the pair criterion is immediate)
            if renorm:
                compression = -(grad[:, 0] + grad[:, 3])
            elif self.dlnh is not None and self.dlnh.shape[0] == p.n:
                compression = self.dlnh
            else:
                compression = np.full(p.n, np.inf)
            with clock("ghosts"):
                (sl,) = plan.gather((self.switch(p, compression), "s", "switch"))
            t3 = time.perf_counter()
            ghost_s += t3 - t2
            t2 = t3
        else:
            sl = np.ones(plan.n_local)
        bl = gl = dhl = None
        with clock("ghosts"):
            if form.ghost_b:
                (bl,) = plan.gather((b, "t", "renorm"))
            if form.reconstruct:
                gl, dhx, dhy = plan.gather((grad, "t", "grad"),
                                           (np.ascontiguousarray(dh[:, 0]), "vx", "dhx"),
                                           (np.ascontiguousarray(dh[:, 1]), "vy", "dhy"))
                dhl = np.column_stack([dhx, dhy])
        if form.ghost_b or form.reconstruct:
            t3 = time.perf_counter()
            ghost_s += t3 - t2                 # the ghosts' B is ghost work
            t2 = t3
        theta = None
        if form.hybrid:
            theta = (np.ones(p.n) if self.all_shock else
                     self.shock(p, -(grad[:, 0] + grad[:, 3])))
        loc = Local(xl, yl, vx, vy, ml, hl, al, el, bl, gl, dhl, theta)
        npairs = form.sweep(loc, b, sl, sup, grid, num, p.n, ax, ay, rate)
        self.dlnh = self.dim * rate / p.alpha
        if self.has_bed:
            form.bed_terms(p, bed, ax, ay, self.g, self.terrain, theta)
        if self.residual is not None:      # well-balancing: minus the rest state's residual
            rx, ry = self.residual[0].value(p.x, p.y), self.residual[1].value(p.x, p.y)
            if theta is not None:          # (of the hybrid form's conservative share)
                rx, ry = theta * rx, theta * ry
            ax -= rx
            ay -= ry
        st["ghost_s"] += ghost_s
        st["renorm_s"] += renorm_s
        st["force_s"] += time.perf_counter() - t2
        st["pairs"] += npairs
        st["ghosts"] = plan.n_local - plan.n_owned
        st["halo"] = plan.n_halo
        return ax, ay

    @property
    def has_friction(self):
        """Whether Manning friction acts anywhere (a map or zones, or one n > 0)."""
        return self.friction.uniform is None or self.case.friction.manning > 0.0

    def pre_step(self, p, dt):
        """What the physics does to the owned particles before the integrator's step of dt: the
        first half of the friction (friction_half). Returns the new velocity arrays (vx, vy),
        p's own left untouched (a step that is redone restarts from them), or None without
        friction."""
        if not self.has_friction:
            return None
        vx, vy = p.vx.copy(), p.vy.copy()
        self.friction_half(p, vx, vy, dt)
        return vx, vy

    def friction_half(self, p, vx, vy, dt):
        """Manning friction over dt / 2, implicit (kernels/friction.py), in place on vx, vy: one n
        everywhere (the scalar), or a map and zones (parsw/friction.py) read at p's positions.
        A step is Strang-split (Strang 1968): half the friction, the integrator's step of the
        forces over dt, the other half. The two halves at one depth make the exact friction
        flow over dt (the implicit map is that flow: v / (1 + k t |v|) composes), and the
        positions the integrator moves with see the velocity of mid-friction, so a steady flow
        that gravity drives against friction moves its water at the velocity it reports (a
        friction applied whole after the step moved positions with the velocity before it:
        MacDonald's supercritical channel carried 1.2 % more than its h u)."""
        fr = self.case.friction
        half = 0.5 * dt
        if self.friction.uniform is None:         # a map or zones: friction even where manning = 0
            n = self.friction.n_at(p.x, p.y)
            apply_manning_field(vx, vy, p.depth, p.n, half, self.g, n, fr.depth_floor)
        elif fr.manning > 0.0:
            apply_manning(vx, vy, p.depth, p.n, half, self.g, fr.manning, fr.depth_floor)

    def post_step(self, p, dt, grad):
        """What the physics does to the owned particles after the integrator's step of dt: the
        elliptic kernel's shape follows the stretching over the step, dM/dt = G M + M G^T (grad:
        the velocity gradient at the start of the step), and the second half of the friction
        (friction_half, at the particles' positions and depths after the step)."""
        if self.aniso:
            m = p.metric()
            evolve_metric(m, grad, p.n, dt, self.case.numerics.axis_ratio_max)
            p.set_metric(m)
        if self.has_friction:
            self.friction_half(p, p.vx, p.vy, dt)
