"""`parsw bench`: throughput of a 2D dam break of about N particles (run it under mpirun -n P).

Reports, on rank 0: JIT compile time (cold cache, in a subprocess) and warm start, wall time per
RK4 step, particle-steps per second, pair evaluations per second of the depth and force sweeps,
peak memory per particle, and the reference sweep of the issue (plain depth summation over 3x3
cells of 2 l_max, cubic spline, l = 1.3 dx) in candidate pairs per second."""
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

from parsw import config
from parsw.io.parallel_h5 import has_mpio
from parsw.kernels.depth import sum_depth
from parsw.kernels.neighbours import bin_particles, cell_grid, count_candidates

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
[run]
t_end = 1e9
"""


def bench_case(n_particles, momentum):
    """A 2D dam break (1000 m reservoir) with about n_particles on a lattice of spacing 1 m
    widened or narrowed across y (periodic), so every size has the same per-particle work."""
    spacing = 1.0
    width = max(round(n_particles / 1000.0), 4) * spacing
    return config.from_dict(_toml(CASE.format(width=width, spacing=spacing, momentum=momentum)),
                            "<bench>")


def _toml(text):
    import tomllib
    return tomllib.loads(text)


def _rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def cold_compile_seconds():
    """Seconds to import parsw and JIT-compile every kernel of a small run, empty Numba cache."""
    code = ("import time; t=time.perf_counter(); from parsw.bench import bench_case; "
            "from parsw.simulation import Simulation; from mpi4py import MPI; "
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
    """The issue's reference depth sweep on this rank's particles and ghosts: candidate pairs/s."""
    p = sim.state
    phys = sim.physics
    dom = sim.domain
    lmax = float(p.hsml.max())
    plan, xl, yl, ml = dom.ghost_plan(p.x, p.y, 2.0 * lmax, 0.0, (p.mass, "s"))
    cell = 2.0 * lmax
    g = cell_grid(xl, yl, cell)
    cs, ci = bin_particles(xl, yl, g[0], g[1], cell, g[2], g[3])
    hs = np.full(p.n, lmax)
    out = np.empty(p.n)
    sum_depth(xl, yl, ml, hs, p.n, phys.kind, phys.dim, g[0], g[1], cell, g[2], g[3], cs, ci, out)
    t0 = time.perf_counter()
    for _ in range(repeats):
        cand = sum_depth(xl, yl, ml, hs, p.n, phys.kind, phys.dim, g[0], g[1], cell, g[2], g[3], cs, ci, out)
    return cand * repeats / (time.perf_counter() - t0)


def force_candidates(sim):
    """Candidate pairs one force sweep examines at the current state (this rank)."""
    p = sim.state
    dom = sim.domain
    phys = sim.physics
    reach = min(float(p.hsml.max()) * 1.1, phys.cap)
    plan, xl, yl, ll = dom.ghost_plan(p.x, p.y, 2.0 * reach, 0.0, (p.hsml, "s"))
    g = cell_grid(xl, yl, phys.cell)
    cs, ci = bin_particles(xl, yl, g[0], g[1], phys.cell, g[2], g[3])
    return count_candidates(xl, yl, ll, p.n, g[0], g[1], phys.cell, g[2], g[3], cs, ci)


def output_cost(sim, comm, repeats=3):
    """Seconds to write one snapshot and one checkpoint of sim (best of `repeats`, all ranks)."""
    from mpi4py import MPI
    from parsw.io.checkpoint import write_checkpoint
    from parsw.io.snapshots import Snapshots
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
        import shutil
        shutil.rmtree(d, ignore_errors=True)
    return best_s, best_c


def bench(args, comm):
    from parsw.simulation import Simulation
    rank, size = comm.Get_rank(), comm.Get_size()
    say = print if rank == 0 else (lambda *a, **k: None)
    t0 = time.perf_counter()
    warm = Simulation(bench_case(2000, args.momentum), comm=comm.Dup())
    warm.advance(warm.time_step())
    warm_s = comm.allreduce(time.perf_counter() - t0, op=__import__("mpi4py").MPI.MAX)
    rss0 = _rss_mb()
    case = bench_case(args.particles, args.momentum)
    sim = Simulation(case, comm=comm.Dup())
    n = sim.count()
    sim.advance(sim.time_step())                     # one untimed step
    st = sim.physics.stats
    base = dict(st)
    comm.Barrier()
    t0 = time.perf_counter()
    for _ in range(args.steps):
        sim.advance(sim.time_step())
    comm.Barrier()
    wall = time.perf_counter() - t0
    d = {k: st[k] - base[k] for k in ("depth_s", "force_s", "ghost_s", "pairs", "evaluations")}
    cand_force = force_candidates(sim) * d["evaluations"]
    ref = reference_sweep(sim)
    rss = _rss_mb()
    snap_s, ckpt_s = output_cost(sim, comm)
    comm.Barrier()
    cold = cold_compile_seconds() if rank == 0 else None   # last: it would slow the other ranks
    tot = lambda v: comm.allreduce(v)
    mx = lambda v: comm.allreduce(v, op=__import__("mpi4py").MPI.MAX)
    owned = comm.allgather(sim.state.n)
    solves = tot(sim.state.n) * d["evaluations"]
    pairs = tot(d["pairs"])
    cand_force = tot(cand_force)
    mem = mx((rss - rss0) * 1024 * 1024 / max(sim.state.n, 1))
    say(f"parsw bench: 2D dam break, {n} particles, {size} rank(s) (owned per rank {owned}), "
        f"{args.momentum} momentum, {args.steps} RK4 steps of {d['evaluations'] // args.steps} evaluations")
    say(f"  JIT compile, cold cache (subprocess)   {cold:8.2f} s" if cold is not None else "")
    say(f"  warm start (import + cached JIT + step) {warm_s:8.2f} s")
    say(f"  wall per step                          {wall / args.steps:8.3f} s")
    say(f"  particle-steps per second              {n * args.steps / wall:10.4g}")
    say(f"  depth solves per second (per rank)     {solves / mx(d['depth_s']) / size:10.4g}")
    say(f"  force sweep: interacting pairs/s       {pairs / mx(d['force_s']) / size:10.4g} per rank "
        f"(each pair once), candidates/s {cand_force / mx(d['force_s']) / size:10.4g}")
    say(f"  time split: depth {mx(d['depth_s']):.2f} s, force {mx(d['force_s']):.2f} s, "
        f"ghosts+cells {mx(d['ghost_s']):.2f} s, other {wall - mx(d['depth_s']) - mx(d['force_s']) - mx(d['ghost_s']):.2f} s")
    say(f"  reference depth sweep (3x3 cells of 2 l_max): {tot(ref) / size:10.4g} candidate pairs/s per rank")
    say(f"  peak memory per particle               {mem:8.0f} B")
    step = wall / args.steps
    say(f"  snapshot write (HDF5{' mpio' if has_mpio() else ''} + XDMF)        {snap_s:8.3f} s "
        f"= {snap_s / step:.1%} of a step")
    say(f"  checkpoint write                       {ckpt_s:8.3f} s = {ckpt_s / step:.1%} of a step")
    return 0
