"""The run loop: the one place that wires case, particles, domain, physics and integrator."""
import resource
import time

import numpy as np

from parsw import health
from parsw.bathymetry import hold_dem
from parsw.boundaries import boundaries_of
from parsw.integrator import INTEGRATORS
from parsw.kernels.cfl import NO_RATE, min_cfl_time, viscous_signal
from parsw.lattice import Window, axes, column_index, row_index
from parsw.parallel.domain import DecompositionError, Domain
from parsw.parallel.initial import strip_particles
from parsw.parallel.mpi import MPI
from parsw.parallel.strip_raster import StripRaster
from parsw.parallel.strips import owner_of
from parsw.parallel.ghosts import SKIN
from parsw.particles import FIELDS, Particles
from parsw.physics import DepthSolveError, ShallowWater
from parsw.redistribution import Redistribution
from parsw.sampling import interpolate_global
from parsw.scenes import rest_level, rest_particles
from parsw.sources import feeds_of


def make_domain(case, comm=None, edges=None, axis=0):
    """The strips along `axis` (0: x, 1: y) of `comm` (None: a duplicate of COMM_WORLD) with the
    case's boundaries: the given edges, or provisional ones (equal shares of the domain's extent
    along the axis) that the caller moves (Domain.rebalance)."""
    comm = MPI.COMM_WORLD.Dup() if comm is None else comm
    if edges is None:
        size = comm.Get_size()
        x0, x1 = case.domain.x if axis == 0 else case.domain.y
        edges = np.concatenate([[-np.inf], x0 + (x1 - x0) * np.arange(1, size) / size, [np.inf]])
    return Domain(edges, boundaries_of(case), comm, case.parallel.rebalance_every, axis)


# the most a particle's depth may rise in a step, relative and over CFL: particles closing in on
# each other (a bore overrunning at low viscosity, a sheet slamming into a wall) raise their depth
# rate before they overrun, where the sound-speed CFL does not see the closing pair
DEPTH_RATE = 0.25
# ... down to a tenth of the sound-speed step, no further: a compression the scheme does not
# resolve (a front slamming into a buffer's standing water) must not drive the step to collapse
RATE_FLOOR = 0.1


# how often a step (or an evaluation) is done again on widened strips where a ghost layer
# outgrew a strip, before the run stops
WIDEN_TRIES = 3

# the volume ledger's entries of sources and rain (a sum over ranks each)
FEED_BOOKS = dict(sources=0.0, rain=0.0, infiltration=0.0)


def peak_rss_mb():
    """This process's peak resident memory so far [MB] (getrusage: kB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class Simulation:
    """One run of a case on a communicator. `run()` advances to t_end; `state` is the owned
    particles of this rank."""

    def __init__(self, case, comm=None, progress=None, edges=None, restart=None, axis=None):
        """edges: strip edges to start from (None: balanced on the count); axis: the strips'
        axis, 0 (x) or 1 (y) (None: the case's [parallel] axis; with edges given, the axis the
        case names, else x); restart: the dict of io.checkpoint.read_checkpoint, to continue a
        run from it (its axis kept)."""
        self.case = case
        self.progress = progress
        self.wall = 0.0
        self.rebalances = 0
        self.dt_first = self.dt_min = None      # the first CFL step of this process, run.dt_min
        self.dry_step = False                   # the last step had no water to limit it
        comm = MPI.COMM_WORLD.Dup() if comm is None else comm
        given = caller_edges = edges is not None
        if restart is None:        # each rank makes its own strip (parallel/initial.py)
            if axis is None and edges is not None:
                axis = {"y": 1}.get(case.parallel.axis, 0)
            mine, edges, _, axis = strip_particles(case, comm, edges, axis)
            self.t, self.step = 0.0, 0
            if not given and comm.allreduce(mine.n) == 0:
                # a dry start: no water to share the strips by (they would close up on a
                # side); equal shares of the domain until the water that comes in moves them
                edges, given = None, True
        else:                      # the strips keep the axis of the run continued
            mine = Particles(**restart["fields"])
            self.t, self.step = restart["time"], restart["step"]
            axis = restart.get("axis", 0)
            if restart["edges"] is not None:
                edges = restart["edges"]
        self.integrator = INTEGRATORS[case.numerics.integrator]
        self.domain = make_domain(case, comm, edges, axis)
        # strips shared by work move one step after a set-up by count or a restart at another
        # rank count, once every particle's work is known; strips given (edges) or a
        # checkpoint's stay until their schedule moves them
        self.balance_work = case.parallel.balance == "work" and self.domain.size > 1
        if restart is None:
            self.work_pending = self.balance_work and not given
        else:
            self.work_pending = self.balance_work and (restart["edges"] is None
                                                       or restart.get("work_pending", True))
        if restart is not None and restart["edges"] is None:
            # another rank count: this rank read a share of the rows; strips balanced on the
            # count (reductions), every particle sent to its owner
            d = self.domain.rebalance(dict(mine.as_dict(), _ax=restart["ax"], _ay=restart["ay"],
                                           **{k: restart[k] for k in ("grad", "dlnh")
                                              if restart[k] is not None}),
                                      self.domain.along(mine.x, mine.y))
            restart = dict(restart, ax=d.pop("_ax"), ay=d.pop("_ay"),
                           grad=d.pop("grad", None), dlnh=d.pop("dlnh", None),
                           edges=self.domain.edges)
            mine = Particles.from_dict(d)
        self.physics = ShallowWater(case, self.domain)
        self._hold_columns()
        self.redistribution = Redistribution(case, self.physics, self.domain)
        self.beta_max = self.residual_max = None
        self._strip_rasters = []          # the well-balancing rasters, held in strips
        bnd = self.domain.boundaries
        bnd.bind(case, self.physics.bed)
        level = rest_level(case)
        if level is not None:
            bnd.rest(level)         # buffer sides at rest: well-balancing sees the lake go on
        if level is not None and case.bed.well_balanced:     # (also on restart: fixed rasters)
            # the bed as the particles see it at rest (eta = level exactly at every particle:
            # exact balance for the eta-gradient form, exact surface readings for all forms) ...
            self.beta_max = self.balance_bed(level)
            if self.physics.form.residual_balance:
                # ... and the conservative forms' residual at rest removed
                self.residual_max = self.balance_forces(level)
        self.well_balancing = self._balancing_state(level)
        self.feeds = feeds_of(case)     # sources and rain inside the domain (None: none)
        if restart is not None:
            self.state = mine               # this rank's own block, in its own order
            self.acc = (restart["ax"], restart["ay"])
            self.physics.grad = restart["grad"]
            self.physics.dlnh = restart["dlnh"]
            self.n_global = self.count()
            self.particle_steps = 0
            self._restore_water(restart)
            return
        self.state = mine
        self.n_global = self.count()
        self.next_gid = self.n_global             # initial ids 0 .. n - 1
        v0 = self.total("volume")
        # each entry a sum over ranks: the global initial volume on rank 0 only
        self.ledger = dict(initial=v0 if self.domain.rank == 0 else 0.0, inflow=0.0,
                           outflow=0.0, remapped=0.0)
        if self.feeds is not None:
            self.ledger.update(FEED_BOOKS)
        if self.domain.boundaries.buffers:
            # the sides read the interior from solved depths, as after every step (the
            # lattice's nominal depths over the corrected bed are not the lake's surface)
            self.physics.solve(self.state)
        self.update_buffers()
        # depth at t = 0, k1 of the first step (strips the caller gave are kept: a ghost layer
        # that outgrows one stops the run here)
        self.acc = self.physics.evaluate(self.state) if caller_edges else self._evaluate_widening()
        self.particle_steps = 0       # sum over steps of the particle count (it changes at
                                      # redistributions and where water enters or leaves)

    # ------------------------------------------------------------------ water through the sides
    def update_buffers(self):
        """The buffer sides' state from the fluid next to them (collective; nothing without
        buffer sides)."""
        bnd = self.domain.boundaries
        if bnd.buffers:
            p, ph = self.state, self.physics
            comm = self.domain.comm
            bnd.update(p, ph.bed_at, self.t,
                       lambda q, px, py, eta, bed: interpolate_global(self.case, comm, q, px, py,
                                                                      eta, bed, capped=True),
                       lambda a: comm.Bcast(a, root=0), self.bed_points)

    def water_state(self):
        """What a checkpoint carries of the water through the sides (collective): the buffer
        sides' state, the next global id, the volume ledger as global sums."""
        led = self.volume_ledger(raw=True)
        out = dict(sides=self.domain.boundaries.state(), next_gid=int(self.next_gid),
                   ledger={k: led[k] for k in self.ledger})
        if self.feeds is not None:     # the water held on dry ground, node by node
            out["feeds"] = self.feeds.state()
        return out

    def _restore_water(self, restart):
        w = restart.get("water")
        root = self.domain.rank == 0
        if w is None:              # a checkpoint from before boundaries carried water
            self.next_gid = self.domain.max(float(self.state.gid.max()) if self.state.n else -1) + 1
            self.next_gid = int(self.next_gid)
            v = self.total("volume")
            self.ledger = dict(initial=v if root else 0.0, inflow=0.0, outflow=0.0, remapped=0.0)
            if self.feeds is not None:
                self.ledger.update(FEED_BOOKS)
            self.update_buffers()
            return
        self.domain.boundaries.restore(w["sides"])
        self.next_gid = int(w["next_gid"])
        self.ledger = {k: (float(v) if root else 0.0) for k, v in w["ledger"].items()}
        if self.feeds is not None:
            for k, v in FEED_BOOKS.items():
                self.ledger.setdefault(k, v)
            self.feeds.restore(w.get("feeds", {}))

    def volume_ledger(self, raw=False):
        """Collective: the water volume stored now, what entered and left through the sides and
        what redistribution changed, and the balance stored - (initial + in - out + remapped)
        relative to initial + in. The inflow is what an inflow's series let in, the exact
        integral of its discharge: what the particles that entered carry and what is in transit
        (the volume due that the next buffer rows are to carry in, BufferSide.carry), which
        counts with the stored water in the balance (raw: the particles' part alone, the
        entries a checkpoint carries, without in_transit or the balance). With sources or rain (parsw/sources.py) also the volume they
        brought (sources, rain), the volume infiltrated and the volume held on dry ground not
        yet in a particle (held), the balance then stored + held - (initial + in - out +
        remapped + sources + rain - infiltration) relative to initial + in + sources + rain."""
        led = self.ledger
        keys = list(led)
        held = self.feeds.held() if self.feeds is not None and self.domain.rank == 0 else 0.0
        loc = np.array([float(self.state.volume.sum()), held] + [led[k] for k in keys])
        if self.domain.size > 1:
            tot = np.empty_like(loc)
            self.domain.comm.Allreduce(loc, tot, op=MPI.SUM)
        else:
            tot = loc
        stored, held = float(tot[0]), float(tot[1])
        out = dict(stored=stored, **{k: float(v) for k, v in zip(keys, tot[2:])})
        if raw:
            return out
        # the same on every rank (the sides' state is global): not summed
        transit = self.domain.boundaries.in_transit()
        out["inflow"] += transit
        out["in_transit"] = transit
        initial, vin, vout, remap = (out[k] for k in ("initial", "inflow", "outflow", "remapped"))
        if self.feeds is None:
            scale = max(abs(initial) + abs(vin), 1e-300)
            return dict(out, balance=(stored + transit - (initial + vin - vout + remap)) / scale)
        src, rain, lost = out["sources"], out["rain"], out["infiltration"]
        scale = max(abs(initial) + abs(vin) + abs(src) + abs(rain), 1e-300)
        return dict(out, held=held, balance=(stored + held + transit - (
            initial + vin - vout + remap + src + rain - lost)) / scale)

    def _balancing_state(self, level):
        """What well-balancing does in this run (printed at the start, in run.json)."""
        case = self.case
        form = case.numerics.momentum
        if not (case.bed.shapes or case.bed.dem or self.physics.has_bed):
            return dict(state="not needed", reason="flat bed: no bed term", form=form)
        if not case.bed.well_balanced:
            return dict(state="off", reason="[bed] well_balanced = false", form=form)
        if level is None:
            return dict(state="off", form=form, reason=f"the {case.case.scene} scene has no "
                        "still-water state to balance (still water over its bed keeps the "
                        "summation's O(dx^2) currents)")
        how = ("bed correction" if self.residual_max is None
               else "bed correction and rest-state residual removed")
        return dict(state="on", form=form, how=how, level=level,
                    largest_bed_correction_m=self.beta_max,
                    largest_residual_m_s2=self.residual_max)

    def _rest_raster(self, level, values_of, source, install):
        """The StripRaster (parallel/strip_raster.py) of values_of(the rest particles of this
        rank's strip) at the initial lattice's nodes (0 at nodes dry at rest): each rank makes
        and holds only its strip's lattice lines (columns, or rows for strips along y), and a
        window of the lines its particles reach, given to install(rasters) now and after every
        rebalance."""
        dom = self.domain
        xs, ys, dx, dy = axes(self.case)
        lines = (xs, ys)[dom.axis]
        c0, c1 = StripRaster.columns_of(lines, dom.edges[dom.rank], dom.edges[dom.rank + 1])
        p = rest_particles(self.case, level, Window(c0, c1, dom.axis))
        vals = values_of(p)
        ix = column_index(self.case, p.x)
        iy = row_index(self.case, p.y)
        il, io = (ix - c0, iy) if dom.axis == 0 else (iy - c0, ix)
        blocks = []
        for v in vals:
            grid = np.zeros((c1 - c0, (ys, xs)[dom.axis].size))
            grid[il, io] = v
            blocks.append(grid)
        sr = StripRaster(dom.comm, xs, ys, dx, dy, c0, c1, blocks, source, dom.axis)
        self._strip_rasters.append((sr, install))
        install(self._window(sr))
        return sr

    def _window(self, sr):
        """Collective: the window of a strip raster for this rank's strip now."""
        dom = self.domain
        # the bed is read at the owned particles only, which stay within a step's travel
        # (< CFL l <= the cap) of the strip until they migrate; gauges and probe lines ask
        # collectively (bed_points)
        margin = 1.25 * self.physics.cap + 4.0 * self.case.particles.spacing
        return sr.window(dom.edges[dom.rank], dom.edges[dom.rank + 1], margin)

    def _refresh_windows(self):
        """After the strips moved: the DEM's columns and every strip raster's window anew
        (collective)."""
        self._hold_columns()
        for sr, install in self._strip_rasters:
            install(self._window(sr))

    def bed_points(self, x, y):
        """Collective: the bed (its well-balancing correction included) at points given alike on
        every rank (gauges, the buffer sides' probe lines), each answered by the rank whose strip
        holds it (no rank reads the DEM or the correction elsewhere)."""
        ph, dom = self.physics, self.domain
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if not ph.has_bed:
            return np.zeros(x.shape)
        mine = owner_of(dom.along(x, y), dom.edges) == dom.rank
        out = np.zeros(x.shape)
        if mine.any():
            out[mine] = ph.bed(x[mine], y[mine])
        if dom.size > 1:
            total = np.empty_like(out)
            dom.comm.Allreduce(out, total, op=MPI.SUM)
            return total
        return out

    def _hold_columns(self):
        """The DEM's and a Manning map's columns (rows for strips along y) under this rank's
        strip and a few smoothing lengths beyond (set-up and after every rebalance); a read
        beyond them (a particle that travelled further, a buffer side's band) reads a tile or
        window of its own (bathymetry.DemRaster, friction.MapColumns)."""
        dom = self.domain
        margin = 2.0 * self.physics.l0 + 4.0 * self.case.particles.spacing
        lo, hi = dom.edges[dom.rank] - margin, dom.edges[dom.rank + 1] + margin
        hold_dem(self.case, lo, hi, dom.axis)
        source = self.physics.friction.source          # a Manning map: its lines likewise
        if source is not None:
            source.hold(lo, hi, dom.axis)

    def balance_forces(self, level):
        """Well-balancing for the conservative forms (physics.md 5): the plain scheme's
        acceleration of still water at `level` (the summation-depth force and the analytic
        -g grad b do not cancel: O(dx^2) spurious currents) is evaluated once on the rest
        state's lattice and subtracted ever after, as a body-force raster fixed in space and
        bilinear between nodes. Still water then has zero acceleration exactly (its particles
        sit on the nodes) and stays still; moving water keeps the conservative pair forces.
        Returns the largest |residual| [m/s^2]."""
        def install(rasters):
            self.physics.residual = rasters
        ph = self.physics
        ph.all_shock = ph.form.hybrid      # the hybrid form: the residual of its Vila share
        try:
            return self._rest_raster(level, ph.evaluate, "well-balancing residual",
                                     install).largest
        finally:
            ph.all_shock = False

    def balance_bed(self, level):
        """Well-balancing of still water at surface `level` (physics.md 5): the summation depth
        of the rest state's lattice cannot equal level - b exactly (kernel smoothing of slopes,
        kinks and shorelines), so the bed the particles see is corrected by
        beta_k = level - h_k - b(x_k) at the lattice nodes k of the rest state, a raster fixed in
        space and bilinear between nodes (0 on nodes that are dry at rest). Still water then
        has eta = level at every particle to round-off and stays still under the eta-gradient
        momentum; elsewhere the correction is the O(dx^2) error of the summation itself.
        Returns the largest |beta| [m]."""
        def beta(p):
            self.physics.solve(p)
            return (level - p.depth - self.physics.bed(p.x, p.y),)
        def install(rasters):
            (self.physics.bed.correction,) = rasters
        return self._rest_raster(level, beta, "well-balancing bed", install).largest

    def _cfl_lengths(self):
        """The lengths the CFL step uses: l, or the smallest semi-axis l / a_max (det A = 1) of
        the elliptic kernel."""
        p = self.state
        if self.physics.aniso:
            return p.hsml / self.physics.shape(p.metric())[1]
        return p.hsml

    def time_step(self):
        """Global CFL step: CFL min(t_c, max(min(t_v, DEPTH_RATE / max_i max(d ln h_i / dt, 0)),
        RATE_FLOOR t_c)), t_c = min_i l_i / (c_i + |v_i|) the sound-speed step, t_v the same with
        the quadratic viscosity's signal speed 1.2 beta l_i max(d ln h_i / dt, 0) added
        (kernels/cfl.py): the compression limits from the last evaluation's continuity rate
        (docs/physics.md, time step), neither below a tenth of t_c."""
        p = self.state
        nm = self.case.numerics
        rate = self.physics.dlnh
        lengths = self._cfl_lengths()
        local = min_cfl_time(p.vx, p.vy, p.depth, lengths, NO_RATE, 0.0, p.n, nm.gravity)  # t_c
        if rate is not None and rate.shape[0] == p.n and p.n:
            squeezed = min_cfl_time(p.vx, p.vy, p.depth, lengths, rate, self.case.viscosity.beta,
                                    p.n, nm.gravity)
            fastest = float(np.max(rate))          # the fastest compression (depth rising)
            if fastest > 0.0:
                squeezed = min(squeezed, DEPTH_RATE / fastest)
            local = min(local, max(squeezed, RATE_FLOOR * local))
        bnd = self.domain.boundaries
        if bnd.buffers:
            local = min(local, bnd.cfl_time(nm.gravity))
        if self.feeds is not None and p.n:     # the water sources and rain give, per step
            local = min(local, self.feeds.rate_time(DEPTH_RATE))
        dt = self.domain.min(local)
        # no water anywhere yet (a dry start whose sides bring none at this time, as a
        # hydrograph starting at 0): the step the sides will need for the most water they bring
        # over the rest of the run (their own wave speed over the spacing); inf when none will
        # come (the run then steps to its next stop)
        self.dry_step = not np.isfinite(dt)
        if self.dry_step and bnd.buffers:
            dt = bnd.coming_time(self.t, self.case.run.t_end, nm.gravity)
        if self.dry_step and self.feeds is not None:
            # sources and rain on dry ground: no node gets more than a new particle's volume
            dt = min(dt, self.feeds.coming_time(self.t, self.case.run.t_end))
        return nm.cfl * dt

    def check_step(self, dt):
        """Stop every rank (health.RunFault) if the CFL step fell below run.dt_min (default
        1e-4 of the first step of this process, the first with water to limit it)."""
        if self.dry_step:                  # no water: no step to collapse (dt is global)
            return
        if self.dt_first is None:
            self.dt_first = dt
            dm = self.case.run.dt_min
            self.dt_min = dm if dm is not None else health.DT_MIN_FRACTION * dt
        if dt >= self.dt_min:              # dt is global: every rank returns here, or none
            return
        p, rate, lengths = self.state, self.physics.dlnh, self._cfl_lengths()
        extra = viscous_signal(lengths, rate if rate is not None and rate.shape[0] == p.n else None,
                               self.case.viscosity.beta)
        health.check_step(dt, self.dt_min, self.dt_first, p, lengths, self.case.numerics.gravity,
                          self.domain.comm, self.step, self.t, extra)

    def advance(self, dt):
        """One step of length dt: the integrator's step, the physics' post-step (kernel shapes,
        friction), the boundaries (walls, obstacles, periodic wrap), migration, redistribution
        and rebalancing when due; ends with the accelerations of the new state (evaluated here,
        or carried from the integrator's last evaluation)."""
        p = self.state
        ph, dom = self.physics, self.domain
        clock = dom.clock
        # (grad: the velocity gradient at the start of the step)
        with clock("integrator"):
            p, acc, grad = self._step_widening(p, dt)
        with clock("post_step"):
            ph.post_step(p, dt, grad)
        with clock("boundaries"):
            dom.boundaries.confine(p)
            carried = self._carry(p, acc)
            if dom.boundaries.buffers:              # water entering and leaving through the sides
                carried, created, v_in, v_out = dom.boundaries.exchange(
                    carried, dt, self.next_gid, dom, time=self.t)
                self.next_gid += created
                self.ledger["inflow"] += v_in
                self.ledger["outflow"] += v_out
            if self.feeds is not None:              # sources and rain inside the domain
                carried, created, booked = self.feeds.apply(carried, self.t, dt, self.next_gid,
                                                             dom)
                self.next_gid += created
                self.n_global += created
                for k, v in booked.items():
                    self.ledger[k] += v
        with clock("migration"):
            carried = dom.migrate(carried, dom.along(carried["x"], carried["y"]))
        p = Particles.from_dict(carried)
        ph.dlnh = carried.get("_dlnh")
        if dom.boundaries.buffers:
            self.n_global = dom.sum(p.n)
        self.t += dt
        self.step += 1
        self.particle_steps += self.n_global
        redist = self.redistribution.enabled and self.redistribution.due(self.step, p)
        if redist:
            # no water left inside the domain (it all ran out through open sides): nothing to
            # remap, the water past the sides runs on as it is (collective: redist is global)
            redist = dom.any(bool(p.n) and not dom.boundaries.past_open(p.x, p.y).all())
        if redist:
            try:
                with clock("redistribution"):
                    p = self.redistribution(p)
            except RuntimeError as e:        # no wet node: raised on every rank (after a sum)
                raise health.error_fault(e, self.step, self.t, p, cause="redistribution",
                                         collective=True) from None
            self.n_global = self.redistribution.last["particles_after"]
            self.next_gid = self.n_global                 # new ids 0 .. n - 1
            dom.boundaries.realign()                      # buffers continue the new lattice
            if dom.rank == 0:
                self.ledger["remapped"] += self.redistribution.last["volume_change"]
            acc = None                          # new particles: evaluate them
            ph.dlnh = ph.cost = None            # (on every rank: the carried keys must agree)
            carried = self._carry(p, None)
        by_work = self.work_pending and not redist
        # strips about to be outgrown by their ghost layer (a film spreading, supports growing)
        # widen now, not fail at the next solve
        widen = dom.tight() and not redist
        if dom.rebalance_due(self.step, redist) or by_work or widen:
            # shared by work: the kernel terms of each particle's last solve, when it has one
            # (not the new particles of a redistribution: those go by count, and by work the
            # step after, once solved)
            work = carried.get("_work") if self.balance_work and not redist else None
            need = self._ghost_width()
            if widen:        # wide enough for the layer as it grows: half again the last one,
                # and the end strips for the supports reaching into them from beside
                need = max(need, 1.5 * float(dom.ghosts.last_halo.max()))
                if dom.ghosts.last_over is not None:
                    need = max(need, 1.5 * max(dom.ghosts.last_over))
            with clock("rebalance"):
                carried = dom.rebalance(carried, dom.along(p.x, p.y), weights=work,
                                        min_width=need)
            p = Particles.from_dict(carried)
            ph.dlnh = carried.get("_dlnh")
            self.rebalances += 1
            self.work_pending = self.balance_work and work is None
            self._refresh_windows()
        self.state = p
        if acc is None:
            # new particles (a redistribution): the buffers read them once their depths are
            # solved (the remap's depth is eta - b over the uncorrected bed), as at the start
            with clock("redistribution"):
                self.acc = self._evaluate_widening()
            with clock("boundaries"):
                self.update_buffers()
        else:
            with clock("boundaries"):
                self.update_buffers()
            self.acc = (carried["_ax"], carried["_ay"])
            if "_grad" in carried:
                ph.grad = carried["_grad"]

    def _step_widening(self, p, dt):
        """The integrator's step from p; where a ghost layer outgrew a strip (a
        DecompositionError with its width, raised on every rank before any particle moved on)
        the step's start is restored, the strips widened (_widen) and the step done again.
        Returns (p, the integrator's accelerations, the velocity gradient at the start)."""
        ph = self.physics
        for tries in range(WIDEN_TRIES + 1):
            # the integrator assigns new positions and velocities; the solve writes these three
            keep = (p.x, p.y, p.vx, p.vy, p.depth.copy(), p.hsml.copy(), p.alpha.copy(),
                    ph.dlnh, ph.grad) if self.domain.size > 1 else None
            grad = ph.grad
            try:
                v = ph.pre_step(p, dt)       # the first half of the friction (new arrays)
                if v is not None:
                    p.vx, p.vy = v
                return p, self.integrator.step(p, ph.evaluate, dt, self.acc), grad
            except DecompositionError as e:
                if keep is None or e.width is None or tries == WIDEN_TRIES:
                    raise
                p.x, p.y, p.vx, p.vy, p.depth, p.hsml, p.alpha, ph.dlnh, ph.grad = keep
                p = self._widen(p, e.width, self.acc)

    def _evaluate_widening(self):
        """ph.evaluate(self.state), with the strips widened and the evaluation done again where
        a ghost layer outgrew a strip (as _step_widening)."""
        ph = self.physics
        for tries in range(WIDEN_TRIES + 1):
            p = self.state
            keep = (p.depth.copy(), p.hsml.copy(), p.alpha.copy(), ph.dlnh) \
                if self.domain.size > 1 else None
            try:
                return ph.evaluate(p)
            except DecompositionError as e:
                if keep is None or e.width is None or tries == WIDEN_TRIES:
                    raise
                p.depth, p.hsml, p.alpha, ph.dlnh = keep
                self._widen(p, e.width, None)

    def _widen(self, p, width, acc):
        """Collective: the strips rebalanced at least 1.5 `width` wide (a ghost layer or support
        that did not fit) and the full ghost width, with fewer strips than ranks where the
        domain has no room for more (Domain.rebalance); every particle sent to its owner with
        its accelerations `acc` (None: none yet). Returns the new state (self.state too)."""
        dom, ph = self.domain, self.physics
        carried = self._carry(p, acc)
        need = max(self._ghost_width(), 1.5 * float(width))
        work = carried.get("_work") if self.balance_work else None
        carried = dom.rebalance(carried, dom.along(p.x, p.y), weights=work, min_width=need)
        p = Particles.from_dict(carried)
        ph.dlnh = carried.get("_dlnh")
        if acc is not None:
            self.acc = (carried["_ax"], carried["_ay"])
            ph.grad = carried.get("_grad")
        self.rebalances += 1
        self.state = p
        self._refresh_windows()
        return p

    def _carry(self, p, acc):
        """The particle fields, with the continuity rate of the last evaluation (the next solve's
        guess, the viscosity switch) and the accelerations (and velocity gradient) of an
        integrator that evaluated the new state, so that they migrate with their particles."""
        d = p.as_dict()
        ph = self.physics
        if ph.dlnh is not None and ph.dlnh.shape[0] == p.n:
            d["_dlnh"] = ph.dlnh
        if self.balance_work and ph.cost is not None and ph.cost.shape[0] == p.n:
            d["_work"] = ph.work
        if acc is not None:
            d["_ax"], d["_ay"] = acc
            if ph.grad is not None:
                d["_grad"] = ph.grad
        return d

    def run(self, t_end=None, max_steps=None, hooks=()):
        """Advance to t_end (or max_steps). hooks: callables hook(sim, dt) run after each step;
        a hook with a next_stop() method (the next output time, or None) gets a step that ends
        exactly there."""
        t_end = self.case.run.t_end if t_end is None else t_end
        max_steps = self.case.run.max_steps if max_steps is None else max_steps
        hooks = list(hooks) + ([self.progress] if self.progress is not None else [])
        stops = [h.next_stop for h in hooks if hasattr(h, "next_stop")]
        start = time.perf_counter()
        clock = self.domain.clock
        while self.t < t_end * (1 - 1e-12) and self.step < max_steps:
            t_step = time.perf_counter()
            booked = clock.total()
            with clock("time_step"):
                dt_cfl = self.time_step()
            with clock("health"):
                self.check_step(dt_cfl)
            dt = min(dt_cfl, t_end - self.t)
            for stop in stops:
                ts = stop()
                if ts is not None and self.t < ts < self.t + dt:
                    dt = ts - self.t
            try:
                self.advance(dt)
            except DepthSolveError as e:         # raised on every rank (collective test)
                raise health.newton_fault(str(e), self.step + 1, self.t + dt) from None
            except health.RunFault:
                raise
            except DecompositionError as e:      # raised on every rank (after an allgather)
                raise health.error_fault(e, self.step + 1, self.t + dt, self.state,
                                         cause="decomposition", collective=True) from None
            except Exception as e:               # any other failure inside the step: a RunFault
                # (collective on one rank; on several, only the rank that raised knows of it)
                raise health.error_fault(e, self.step + 1, self.t + dt, self.state,
                                         collective=self.domain.size == 1) from e
            with clock("health"):
                health.check_state(self.state, self.domain.comm, self.step, self.t)
            with clock("output"):
                for h in hooks:
                    h(self, dt)
            # the Python between the phases: the step's wall time no phase holds
            clock.add("other", time.perf_counter() - t_step - (clock.total() - booked))
        self.wall += time.perf_counter() - start
        return self

    def total(self, name):
        """Global sum of a field (e.g. 'volume' gives the water volume)."""
        return self.domain.sum(float(getattr(self.state, name).sum()))

    def imbalance(self):
        """Largest rank's particle count over the mean (1 = perfectly balanced)."""
        return self._max_over_mean(self.state.n)

    def _max_over_mean(self, mine):
        """Collective: the largest rank's `mine` over the mean of all ranks' (1 = balanced)."""
        every = self.domain.comm.allgather(float(mine))
        return max(every) / max(sum(every) / len(every), 1e-300)

    def _ghost_width(self):
        """The narrowest strip a rebalancing may make (collective): the full ghost layer of the
        largest support anywhere, 2 (1 + SKIN) l_max a_max (capped), with 25 % to spare for
        the supports' growth before the next rebalancing (three times that with obstacles)."""
        ph = self.physics
        lmax = self.domain.max(ph.lmax if ph.lmax is not None else 0.0)
        width = 1.25 * 2.0 * min(lmax * (1.0 + SKIN), ph.cap)
        # near an obstacle the halo is the layer plus twice the image depth (GhostLayer.edge_widths)
        return 3.0 * width if self.domain.obstacles else width

    def work_imbalance(self):
        """Largest rank's work (the kernel terms of its particles' last solve: what balance =
        "work" shares) over the mean (1 = perfectly balanced). Collective."""
        w = self.physics.work
        return self._max_over_mean(w.sum() if w is not None else 0.0)

    def count(self):
        return self.domain.sum(self.state.n)

    def phases(self, since=None):
        """Collective: the wall seconds of each phase of the steps (parsw/clock.py) since the
        clock snapshot `since` (None: the whole run), over the ranks: {phase: {"max_s",
        "mean_s"}}, largest first by the mean (the same on every rank)."""
        clock = self.domain.clock
        mine = clock.since(since) if since is not None else clock.snapshot()
        every = self.domain.allgather(mine)
        names = sorted({k for d in every for k in d})
        out = {k: dict(max_s=max(d.get(k, 0.0) for d in every),
                       mean_s=sum(d.get(k, 0.0) for d in every) / len(every)) for k in names}
        return dict(sorted(out.items(), key=lambda kv: -kv[1]["mean_s"]))

    def memory(self, rss_start_mb=0.0):
        """Collective: the peak resident memory of the process so far [MB], largest rank and
        mean over ranks (and rss_start_mb, each rank's peak before the set-up: the interpreter
        and the libraries), and the ghost layer of the last evaluation: halo particles (copies
        from the neighbour strips) per owned particle, largest rank and over all ranks (the
        scaling study's peak_rss_mb_max and ghosts_per_owned)."""
        rss = peak_rss_mb()
        halo = int(self.physics.stats.get("halo", 0))
        mine = np.array([[rss, halo, self.state.n, rss_start_mb]], dtype=np.float64)
        allr = np.concatenate(self.domain.comm.allgather(mine))                 # (ranks, 4)
        ratio = allr[:, 1] / np.maximum(allr[:, 2], 1)
        return dict(peak_rss_mb_max=float(allr[:, 0].max()),
                    peak_rss_mb_mean=float(allr[:, 0].mean()),
                    start_rss_mb_max=float(allr[:, 3].max()),
                    owned_max=int(allr[:, 2].max()),
                    ghosts_per_owned=float(allr[:, 1].sum() / max(allr[:, 2].sum(), 1)),
                    ghosts_per_owned_max=float(ratio.max()))

    def gather(self):
        """All particles on rank 0 (None elsewhere), sorted by global id."""
        g = self.domain.gather_to_root(self.state.as_dict())
        if g is None:
            return None
        order = np.argsort(g["gid"], kind="stable")
        return {k: v[order] for k, v in g.items()}


__all__ = ["Simulation", "make_domain", "FIELDS"]
