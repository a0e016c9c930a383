"""The run loop: the one place that wires case, particles, domain, physics and integrator."""
import time

import numpy as np

from parsw.cases import global_particles, needs_depth_match
from parsw.integrator import rk4_step
from parsw.kernels.anisotropic import evolve_metric
from parsw.kernels.cfl import min_cfl_time
from parsw.kernels.friction import apply_manning
from parsw.parallel.domain import Domain
from parsw.parallel.strips import balanced_edges, owner_of
from parsw.particles import FIELDS, Particles
from parsw.physics import ShallowWater


def make_domain(case, x_all, comm=None, edges=None):
    """Strips balanced on the initial particle count (or the given edges), with the case's
    boundaries."""
    from mpi4py import MPI
    comm = MPI.COMM_WORLD.Dup() if comm is None else comm
    if edges is None:
        edges = balanced_edges(x_all, comm.Get_size())
    d = case.domain
    walls = (d.x[0] if d.x_lo == "wall" else None, d.x[1] if d.x_hi == "wall" else None)
    y_kind = d.y_sides if case.case.dim == 2 else None
    y_range = tuple(d.y) if case.case.dim == 2 else (0.0, 0.0)
    return Domain(edges, walls, y_kind, y_range, comm)


class Simulation:
    """One run of a case on a communicator. `run()` advances to t_end; `state` is the owned
    particles of this rank."""

    def __init__(self, case, comm=None, progress=None, edges=None, restart=None):
        """restart: the dict of io.checkpoint.read_checkpoint, to continue a run from it."""
        self.case = case
        self.progress = progress
        self.wall = 0.0
        if restart is None:
            allp = global_particles(case)
            self.t, self.step = 0.0, 0
        else:
            allp = Particles(**restart["fields"])
            self.t, self.step = restart["time"], restart["step"]
            if restart["edges"] is not None:
                edges = restart["edges"]
        self.domain = make_domain(case, allp.x, comm, edges)
        if restart is not None and restart["edges"] is not None:
            self.state = allp               # this rank's own block, in its own order
            self.physics = ShallowWater(case, self.domain)
            self.acc = (restart["ax"], restart["ay"])
            self.physics.grad = restart["grad"]
            return
        mine = owner_of(allp.x, self.domain.edges) == self.domain.rank
        self.state = allp.subset(np.flatnonzero(mine))
        self.physics = ShallowWater(case, self.domain)
        self.match = None
        if needs_depth_match(case):
            self.match = self.match_depth()
        self.acc = self.physics.evaluate(self.state)      # depth at t = 0, k1 of the first step

    def match_depth(self, tol=1e-11, maxiter=100):
        """Scale the volumes until the summation depth equals the scene's depth at every particle
        (m_i <- m_i h_target / h_i): still water then starts with eta constant to round-off, so a
        well-balanced scheme keeps it still. Returns (iterations, largest relative mismatch)."""
        p = self.state
        target = p.depth.copy()
        err = np.inf
        for it in range(1, maxiter + 1):
            self.physics.solve(p)
            ratio = target / p.depth
            err = self.domain.max(float(np.max(np.abs(ratio - 1.0))) if p.n else 0.0)
            if err < tol:
                break
            p.mass = p.mass * ratio
        return it, err

    def time_step(self):
        """Global CFL step: CFL min_i l_i / (c_i + |v_i|)."""
        p = self.state
        hsml = p.hsml
        if self.physics.aniso:               # the smallest semi-axis l / a_max (det A = 1)
            hsml = p.hsml / self.physics.shape(p.metric())[1]
        local = min_cfl_time(p.vx, p.vy, p.depth, hsml, p.n, self.case.numerics.gravity)
        return self.case.numerics.cfl * self.domain.min(local)

    def advance(self, dt):
        """One RK4 step of length dt, then friction, periodic wrap and migration."""
        p = self.state
        grad = self.physics.grad              # velocity gradient at the start of the step
        rk4_step(p, self.physics.evaluate, dt, self.acc)
        if self.physics.aniso:
            # the kernel shape follows the stretching: dM/dt = G M + M G^T over the step
            m = p.metric()
            evolve_metric(m, grad, p.n, dt, self.case.numerics.axis_ratio_max)
            p.set_metric(m)
        fr = self.case.friction
        if fr.manning > 0.0:
            apply_manning(p.vx, p.vy, p.depth, p.n, dt, self.case.numerics.gravity, fr.manning,
                          fr.dry_depth)
        dom = self.domain
        if dom.y_kind == "periodic":
            y0, y1 = dom.y_range
            p.y = y0 + np.mod(p.y - y0, y1 - y0)
        self.state = p = Particles.from_dict(dom.migrate(p.as_dict(), p.x))
        self.t += dt
        self.step += 1
        self.acc = self.physics.evaluate(p)

    def run(self, t_end=None, max_steps=None, hooks=()):
        """Advance to t_end (or max_steps). hooks: callables hook(sim, dt) run after each step;
        a hook with a next_stop() method (the next output time, or None) gets a step that ends
        exactly there."""
        t_end = self.case.run.t_end if t_end is None else t_end
        max_steps = self.case.run.max_steps if max_steps is None else max_steps
        hooks = list(hooks) + ([self.progress] if self.progress is not None else [])
        stops = [h.next_stop for h in hooks if hasattr(h, "next_stop")]
        start = time.perf_counter()
        while self.t < t_end * (1 - 1e-12) and self.step < max_steps:
            dt = min(self.time_step(), t_end - self.t)
            for stop in stops:
                ts = stop()
                if ts is not None and self.t < ts < self.t + dt:
                    dt = ts - self.t
            self.advance(dt)
            for h in hooks:
                h(self, dt)
        self.wall += time.perf_counter() - start
        return self

    def total(self, name):
        """Global sum of a field (e.g. 'mass' gives the water volume)."""
        return self.domain.sum(float(getattr(self.state, name).sum()))

    def count(self):
        return self.domain.sum(self.state.n)

    def gather(self):
        """All particles on rank 0 (None elsewhere), sorted by global id."""
        g = self.domain.gather_to_root(self.state.as_dict())
        if g is None:
            return None
        order = np.argsort(g["gid"], kind="stable")
        return {k: v[order] for k, v in g.items()}


__all__ = ["Simulation", "make_domain", "FIELDS"]
