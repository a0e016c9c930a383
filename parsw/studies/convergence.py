"""Speed against error: a dam-break case at several resolutions (also under mpirun).

    python -m parsw.studies.convergence CASE.toml SPACING [SPACING ...] [--set section.key=value ...]

prints, on rank 0, for each spacing: particles, steps, wall time of the run (setup and JIT apart),
L1 error of depth over the channel / h0, L1 of velocity / sqrt(g h0), and the observed order
log(e_coarse / e_fine) / log(dx_coarse / dx_fine)."""
import argparse
import math
import time

from parsw import config
from parsw.parallel.mpi import MPI
from parsw.scenes.dam_break import l1 as dam_break_l1
from parsw.simulation import Simulation


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m parsw.studies.convergence")
    ap.add_argument("case")
    ap.add_argument("spacing", type=float, nargs="+")
    ap.add_argument("--set", action="append", default=[], help="section.key=value overrides")
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    case = config.with_overrides(config.load(args.case), args.set)
    rows = []
    if comm.rank == 0:
        print(f"{case.case.name}: {case.numerics.momentum} momentum, {case.numerics.kernel}, "
              f"t = {case.run.t_end} s, {comm.size} rank(s) {' '.join(args.set)}")
        print(f"{'dx [m]':>8} {'particles':>10} {'steps':>7} {'wall [s]':>9} {'L1 h/h0':>10} "
              f"{'order':>6} {'L1 u/c0':>10} {'order':>6}")
    for dx in args.spacing:
        c = case.replace("particles", spacing=dx)
        sim = Simulation(c, comm=comm.Dup())
        comm.Barrier()
        t0 = time.perf_counter()
        sim.run()
        wall = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
        n = sim.count()
        parts = sim.gather()
        if comm.rank == 0:
            l1h, l1u, _ = dam_break_l1(c, parts, sim.t)
            oh = ou = float("nan")
            if rows:
                dx0, h0, u0 = rows[-1]
                oh = math.log(h0 / l1h) / math.log(dx0 / dx)
                ou = math.log(u0 / l1u) / math.log(dx0 / dx)
            rows.append((dx, l1h, l1u))
            print(f"{dx:8.3g} {n:10d} {sim.step:7d} {wall:9.2f} {l1h:10.3%} {oh:6.2f} {l1u:10.3%} {ou:6.2f}",
                  flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
