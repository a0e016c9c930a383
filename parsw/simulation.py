"""The run loop: the one place that wires case, particles, domain, physics and integrator."""
import time

import numpy as np

from parsw.cases import global_particles
from parsw.integrator import rk4_step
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

    def __init__(self, case, comm=None, progress=None, edges=None):
        self.case = case
        allp = global_particles(case)
        self.domain = make_domain(case, allp.x, comm, edges)
        mine = owner_of(allp.x, self.domain.edges) == self.domain.rank
        self.state = allp.subset(np.flatnonzero(mine))
        self.physics = ShallowWater(case, self.domain)
        self.t = 0.0
        self.step = 0
        self.progress = progress
        self.wall = 0.0
        self.acc = self.physics.evaluate(self.state)      # depth at t = 0, k1 of the first step

    def time_step(self):
        """Global CFL step: CFL min_i l_i / (c_i + |v_i|)."""
        p = self.state
        local = min_cfl_time(p.vx, p.vy, p.depth, p.hsml, p.n, self.case.numerics.gravity)
        return self.case.numerics.cfl * self.domain.min(local)

    def advance(self, dt):
        """One RK4 step of length dt, then friction, periodic wrap and migration."""
        p = self.state
        rk4_step(p, self.physics.evaluate, dt, self.acc)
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

    def run(self, t_end=None, max_steps=None):
        t_end = self.case.run.t_end if t_end is None else t_end
        max_steps = self.case.run.max_steps if max_steps is None else max_steps
        start = time.perf_counter()
        while self.t < t_end * (1 - 1e-12) and self.step < max_steps:
            dt = min(self.time_step(), t_end - self.t)
            self.advance(dt)
            if self.progress is not None:
                self.progress(self, dt)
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
