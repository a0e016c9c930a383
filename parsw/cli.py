"""Command line: `parsw run CASE.toml [--out DIR]`, `parsw bench [...]` (also under mpirun)."""
import argparse
import sys
import time
from pathlib import Path


def _parser():
    ap = argparse.ArgumentParser(prog="parsw", description="SPH shallow-water flood solver")
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a case file")
    run.add_argument("case", help="case file (TOML), e.g. cases/dambreak_2d.toml")
    run.add_argument("--out", help="output folder (default: out/<case name>)")
    run.add_argument("--quiet", action="store_true", help="no progress lines")
    sub.add_parser("keys", help="list every case-file key with its default and meaning")
    bench = sub.add_parser("bench", help="throughput benchmark on a 2D dam break")
    bench.add_argument("--particles", type=int, default=100_000, help="about this many particles")
    bench.add_argument("--steps", type=int, default=5, help="RK4 steps timed")
    bench.add_argument("--momentum", default="variational", choices=["variational", "vila"])
    return ap


def _fail(comm, msg, code=2):
    if comm.Get_rank() == 0:
        print(f"parsw: error: {msg}", file=sys.stderr, flush=True)
    return code


def main(argv=None):
    args = _parser().parse_args(argv)
    from mpi4py import MPI
    comm = MPI.COMM_WORLD
    try:
        if args.command == "run":
            return run(args, comm)
        if args.command == "keys":
            return keys()
        from parsw.bench import bench
        return bench(args, comm)
    except Exception as e:   # an error on one rank ends all ranks, never a hang
        print(f"parsw: rank {comm.Get_rank()}: error: {type(e).__name__}: {e}", file=sys.stderr,
              flush=True)
        if comm.Get_size() > 1:
            comm.Abort(1)
        return 1


class Progress:
    """Rank 0 prints time, step, dt, particles, wall time and ETA every `every` wall seconds."""

    def __init__(self, t_end, every=5.0):
        self.t_end = t_end
        self.every = every
        self.start = time.perf_counter()
        self.last = self.start

    def __call__(self, sim, dt):
        now = time.perf_counter()
        if now - self.last < self.every:
            return
        self.last = now
        n = sim.count()
        if sim.domain.rank == 0:
            wall = now - self.start
            eta = wall * (self.t_end - sim.t) / max(sim.t, 1e-300)
            print(f"t = {sim.t:9.3f} s  step {sim.step:7d}  dt = {dt:.3e} s  {n} particles  "
                  f"wall {wall:7.1f} s  ETA {eta:7.1f} s", flush=True)


def keys():
    """Print the case-file schema: [section] key = default  # meaning."""
    from parsw.config import REQUIRED, SCHEMA
    for section, table in SCHEMA.items():
        print(f"[{section}]")
        for key, (check, default, meaning) in table.items():
            d = "(required)" if default is REQUIRED else repr(default)
            print(f"  {key:16s} {d:14s} {meaning}; {getattr(check, 'expected', '')}")
    return 0


def run(args, comm):
    from parsw import config
    from parsw.io.atomic import check_writable
    try:
        case = config.load(args.case)
    except config.CaseError as e:
        return _fail(comm, str(e))
    out = Path(args.out) if args.out else Path("out") / case.case.name
    ok = None
    if comm.Get_rank() == 0:
        try:
            check_writable(out)
        except OSError as e:
            ok = f"{out}: output folder cannot be written ({e.strerror or e})"
    ok = comm.bcast(ok, root=0)
    if ok is not None:
        return _fail(comm, ok)

    from parsw.io.state import write_profile_csv, write_state
    from parsw.plot import plot_dam_break
    from parsw.report import dam_break_l1
    from parsw.simulation import Simulation

    t0 = time.perf_counter()
    sim = Simulation(case, comm=comm.Dup(),
                     progress=None if args.quiet else Progress(case.run.t_end))
    volume0 = sim.total("mass")
    t1 = time.perf_counter()
    sim.run()
    t2 = time.perf_counter()
    volume1 = sim.total("mass")
    n = sim.count()
    parts = sim.gather()
    if comm.Get_rank() == 0:
        state = out / "final.h5"
        write_state(state, parts, sim.t, sim.step, Path(args.case).read_text())
        l1h, l1u, prof = dam_break_l1(case, parts, sim.t)
        write_profile_csv(out / "profile.csv", prof)
        png = out / "depth.png"
        pictured = plot_dam_break(png, case, parts, prof, sim.t)
        print(f"{case.case.name}: {n} particles, {sim.step} steps to t = {sim.t:.3f} s on "
              f"{comm.Get_size()} rank(s): setup {t1 - t0:.2f} s, run {t2 - t1:.2f} s "
              f"({n * sim.step / max(t2 - t1, 1e-300):.3g} particle-steps/s)")
        print(f"L1 error of depth / h0 = {l1h:.4%}, of velocity / c0 = {l1u:.4%}; "
              f"volume change {volume1 / volume0 - 1:.1e}")
        print(f"state:   {state}")
        print(f"profile: {out / 'profile.csv'}")
        print(f"picture: {png}" if pictured else "picture: none (matplotlib is not installed)")
    return 0
