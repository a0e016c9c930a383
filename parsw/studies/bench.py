"""`parsw bench`: throughput of a 2D dam break of about N particles (run it under mpirun -n P).

The timed steps start from a developed flow: the dam break at t = --develop seconds (10 s: the
rarefaction 100 m into the reservoir, the front 200 m out, Newton-Raphson doing real work), read
from a checkpoint that the first bench of that size makes (out/bench/, reused after). Reports, on
rank 0: JIT compile time (cold cache, in a subprocess) and warm start, wall time per step,
particle-steps per second, evaluations per step, Newton-Raphson iterations per particle per
evaluation, ns per particle per evaluation and share of the step for each part (depth solve,
renormalisation + velocity gradient, force, ghosts + cells, the rest), pair evaluations per
second of the force sweep, peak memory per particle, the reference sweep (plain depth summation
over the box of 2 l_max, cubic spline; compare ../shared/tools/ref_kernel.c) in candidate pairs
per second, and the snapshot and checkpoint cost."""
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

from parsw import config
from parsw.io.checkpoint import CheckpointError, check_checkpoint, read_checkpoint, write_checkpoint
from parsw.io.parallel_h5 import has_mpio
from parsw.io.snapshots import Snapshots
from parsw.kernels.depth import sum_depth
from parsw.kernels.neighbours import count_candidates, make_grid
from parsw.kernels.records import make_support
from parsw.parallel.mpi import MPI
from parsw.physics import FORCE_TERMS
from parsw.simulation import Simulation

CASE = """
[case]
name = "bench_dambreak_2d"
dim = 2
scene = "dam_break"
[domain]
x = [0.0, 2000.0]
y = [0.0, {width}]
[dam_break]
dam_x = 1000.0
depth_upstream = 10.0
[particles]
spacing = {spacing}
[numerics]
momentum = "{momentum}"
integrator = "{integrator}"
cfl = {cfl}
kernel_shape = "circular"
[redistribution]
every = 0
[parallel]
balance = "{balance}"
[run]
t_end = 1e9
"""


def bench_case(n_particles, momentum, integrator="leapfrog", cfl=0.5, balance="work"):
    """A 2D dam break (1000 m reservoir) with about n_particles on a lattice of spacing 1 m
    widened or narrowed across y (periodic), so every size has the same per-particle work."""
    spacing = 1.0
    width = max(round(n_particles / 1000.0), 4) * spacing
    return config.from_dict(_toml(CASE.format(width=width, spacing=spacing, momentum=momentum,
                                              integrator=integrator, cfl=cfl,
                                              balance=balance)), "<bench>")


def developed(case, comm, t_dev, folder="out/bench"):
    """A Simulation of `case` at t = t_dev, restarted from the checkpoint of a run to t_dev
    (made here the first time with the leapfrog at CFL 0.5, whatever the case's integrator: the
    state is the flow's, not the stepper's; on these ranks; any rank count reads it). Returns
    (sim, made_s): the seconds it took to make the checkpoint, or 0 when it was there."""
    maker = case.replace("numerics", integrator="leapfrog", cfl=0.5)
    path = Path(folder) / (f"developed_{case.domain.y[1]:g}m_{case.numerics.momentum}_"
                           f"t{t_dev:g}.h5")
    made = 0.0
    ok = False
    if comm.rank == 0 and path.exists():
        try:
            check_checkpoint(path, maker)
            ok = True
        except CheckpointError:
            ok = False
    if not comm.bcast(ok, root=0):
        t0 = time.perf_counter()
        sim = Simulation(maker, comm=comm.Dup()).run(t_end=t_dev)
        if comm.rank == 0:
            path.parent.mkdir(parents=True, exist_ok=True)
        write_checkpoint(path, sim, config.to_toml(maker), {})
        made = time.perf_counter() - t0
    return Simulation(case, comm=comm.Dup(), restart=read_checkpoint(path, comm)), made


def _toml(text):
    return tomllib.loads(text)


def _rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def cold_compile_seconds():
    """Seconds to import parsw and JIT-compile every kernel of a small run, empty Numba cache."""
    code = ("import time; t=time.perf_counter(); from parsw.studies.bench import bench_case; "
            "from parsw.simulation import Simulation; from parsw.parallel.mpi import MPI; "
            "s=Simulation(bench_case(2000,'variational'), comm=MPI.COMM_SELF); s.advance(s.time_step()); "
            "s=Simulation(bench_case(2000,'vila'), comm=MPI.COMM_SELF); s.advance(s.time_step()); "
            "print(time.perf_counter()-t)")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for k in [k for k in env if k.startswith(("OMPI_", "PMIX_"))]:
            del env[k]
        r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    return float(r.stdout.strip().splitlines()[-1]) if r.returncode == 0 else float("nan")


def reference_sweep(sim, repeats=3):
    """The reference depth sweep (the plain summation of the module docstring) on this rank's
    particles and ghosts: candidate pairs/s."""
    p = sim.state
    phys = sim.physics
    dom = sim.domain
    lmax = float(p.hsml.max())
    plan, xl, yl, ml = dom.ghost_plan(p.x, p.y, 2.0 * lmax, 0.0, (p.volume, "s"))
    g = make_grid(xl, yl, 2.0 * lmax)
    hs = np.full(p.n, lmax)
    out = np.empty(p.n)
    sum_depth(xl, yl, ml, hs, p.n, phys.kind, phys.dim, g, out)
    t0 = time.perf_counter()
    for _ in range(repeats):
        cand = sum_depth(xl, yl, ml, hs, p.n, phys.kind, phys.dim, g, out)
    return cand * repeats / (time.perf_counter() - t0)


def force_candidates(sim):
    """Candidate pairs one force sweep examines at the current state (this rank)."""
    p = sim.state
    dom = sim.domain
    phys = sim.physics
    reach = min(float(p.hsml.max()) * 1.1, phys.cap)
    fields = [(p.hsml, "s")] + ([(p.metric(), "m")] if phys.aniso else [])
    plan, xl, yl, ll, *m = dom.ghost_plan(p.x, p.y, 2.0 * reach, 0.0, *fields)
    minv = phys.shape(m[0])[0] if phys.aniso else np.empty((0, 3))
    sup = make_support(ll, minv, phys.aniso)
    g = make_grid(xl, yl, phys.cell)
    return count_candidates(xl, yl, sup.bx, sup.by, p.n, g)


def output_cost(sim, comm, repeats=3):
    """Seconds to write one snapshot and one checkpoint of sim (best of `repeats`, all ranks)."""
    d = tempfile.mkdtemp(prefix="parsw-bench-") if comm.Get_rank() == 0 else None
    d = comm.bcast(d, root=0)
    snaps = Snapshots(d, sim.domain.comm, "bench")
    best_s = best_c = float("inf")
    for k in range(repeats):
        comm.Barrier()
        t0 = time.perf_counter()
        snaps.write(sim)
        t1 = time.perf_counter()
        write_checkpoint(os.path.join(d, f"ckpt{k}.h5"), sim, "bench", {})
        t2 = time.perf_counter()
        best_s = min(best_s, comm.allreduce(t1 - t0, op=MPI.MAX))
        best_c = min(best_c, comm.allreduce(t2 - t1, op=MPI.MAX))
    comm.Barrier()
    if comm.Get_rank() == 0:
        shutil.rmtree(d, ignore_errors=True)
    return best_s, best_c


def bench(args, comm):
    rank, size = comm.Get_rank(), comm.Get_size()
    say = print if rank == 0 else (lambda *a, **k: None)
    t0 = time.perf_counter()
    warm = Simulation(bench_case(2000, args.momentum, args.integrator, args.cfl), comm=comm.Dup())
    warm.advance(warm.time_step())
    warm_s = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    rss0 = _rss_mb()
    case = bench_case(args.particles, args.momentum, args.integrator, args.cfl,
                      getattr(args, "balance", "work"))
    sim, made_s = developed(case, comm, args.develop)
    n = sim.count()
    sim.advance(sim.time_step())                     # one untimed step
    st = sim.physics.stats
    base = dict(st)
    clock0 = sim.domain.clock.snapshot()
    calls0 = dict(sim.domain.clock.calls)
    comm.Barrier()
    t0 = time.perf_counter()
    clock = sim.domain.clock
    for _ in range(args.steps):
        with clock("time_step"):
            dt = sim.time_step()
        sim.advance(dt)
    comm.Barrier()
    wall = time.perf_counter() - t0
    phases = sim.phases(since=clock0)
    reductions = (sim.domain.clock.calls.get("collectives", 0) - calls0.get("collectives", 0))
    d = {k: st[k] - base[k] for k in ("depth_s", "force_s", "ghost_s", "renorm_s", "pairs",
                                     "evaluations", "nr_iterations", "solves", "depth_terms",
                                     "force_neighbours")}
    cand_force = force_candidates(sim) * d["evaluations"]
    ref = reference_sweep(sim)
    rss = _rss_mb()
    snap_s, ckpt_s = output_cost(sim, comm)
    comm.Barrier()
    cold = cold_compile_seconds() if rank == 0 else None   # last: it would slow the other ranks
    tot = lambda v: comm.allreduce(v)
    mx = lambda v: comm.allreduce(v, op=MPI.MAX)
    owned = comm.allgather(sim.state.n)
    solves = tot(d["solves"])
    pairs = tot(d["pairs"])
    cand_force = tot(cand_force)
    evals = d["evaluations"]
    mem = mx((rss - rss0) * 1024 * 1024 / max(sim.state.n, 1))
    say(f"parsw bench: 2D dam break from t = {args.develop:g} s (developed; checkpoint "
        f"{'made in ' + format(made_s, '.1f') + ' s' if made_s else 'reused'}), {n} particles, "
        f"{size} rank(s) (owned per rank {owned}), {args.momentum} momentum, {args.integrator} at "
        f"CFL {args.cfl:g}: {args.steps} steps of {evals / args.steps:g} evaluations")
    say(f"  JIT compile, cold cache (subprocess)   {cold:8.2f} s" if cold is not None else "")
    say(f"  warm start (import + cached JIT + step) {warm_s:8.2f} s")
    say(f"  wall per step                          {wall / args.steps:8.3f} s")
    say(f"  particle-steps per second              {n * args.steps / wall:10.4g}")
    say(f"  Newton-Raphson iterations per particle per evaluation {tot(d['nr_iterations']) / max(solves, 1):.3f}")
    # ns per particle per evaluation (per rank: the slowest rank's time over its share)
    per = 1e9 * size / max(n * evals, 1)
    say(f"  phases of a step (parsw/clock.py; max and mean over the ranks, per step; share of "
        f"the wall):")
    for name, v in phases.items():
        say(f"    {name:16s} max {1e3 * v['max_s'] / args.steps:8.3f} ms  mean "
            f"{1e3 * v['mean_s'] / args.steps:8.3f} ms  {v['mean_s'] / wall:6.1%}  "
            f"({v['mean_s'] * per:8.0f} ns/particle/evaluation)")
    booked = sum(v["mean_s"] for v in phases.values())
    say(f"    accounted: {booked / wall:.1%} of the wall (the rest: outside the steps' phases); "
        f"Domain reductions and allgathers per step {reductions / args.steps:.1f}")
    say(f"  force sweep: interacting pairs/s       {pairs / mx(d['force_s']) / size:10.4g} per rank "
        f"(each pair once), candidates/s {cand_force / mx(d['force_s']) / size:10.4g}")
    # balance: each rank's kernel time (depth + renormalisation + force) and work (kernel terms)
    kern = np.array(comm.allgather(d["depth_s"] + d["renorm_s"] + d["force_s"]))
    work = np.array(comm.allgather(d["depth_terms"] + FORCE_TERMS * d["force_neighbours"]))
    say(f"  balance ({sim.case.parallel.balance}): kernel time per rank max/mean "
        f"{kern.max() / kern.mean():.3f}, work max/mean {work.max() / work.mean():.3f}, "
        f"rebalances {sim.rebalances}")
    say(f"  ns per depth-solve term {1e9 * tot(d['depth_s']) / max(tot(d['depth_terms']), 1):.2f}, "
        f"per force neighbour {1e9 * tot(d['force_s']) / max(tot(d['force_neighbours']), 1):.2f} "
        f"(their ratio: physics.FORCE_TERMS, {FORCE_TERMS:g})")
    say(f"  reference depth sweep (box of 2 l_max): {tot(ref) / size:10.4g} candidate pairs/s per rank")
    say(f"  peak memory per particle               {mem:8.0f} B")
    step = wall / args.steps
    say(f"  snapshot write (HDF5{' mpio' if has_mpio() else ''} + XDMF)        {snap_s:8.3f} s "
        f"= {snap_s / step:.1%} of a step")
    say(f"  checkpoint write                       {ckpt_s:8.3f} s = {ckpt_s / step:.1%} of a step")
    return 0
