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
    run.add_argument("--quiet", action="store_true", help="no progress reports")
    run.add_argument("--restart", metavar="CHECKPOINT", help="continue from a checkpoint file")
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
    return run_case(args.case, args.out, comm, args.restart, args.quiet)


def run_case(case_path, out=None, comm=None, restart_path=None, quiet=False):
    """`parsw run` on a communicator (default: the world): validate, run, write. Returns the exit
    status (0, or 2 for bad input, reported on rank 0)."""
    if comm is None:
        from mpi4py import MPI
        comm = MPI.COMM_WORLD
    from parsw import config
    from parsw.io.atomic import check_writable
    from parsw.io.checkpoint import CheckpointError, check_checkpoint, read_checkpoint
    try:
        case = config.load(case_path)
    except config.CaseError as e:
        return _fail(comm, str(e))
    out = Path(out) if out else Path("out") / case.case.name
    problem = None
    if comm.Get_rank() == 0:
        try:
            check_writable(out)
        except OSError as e:
            problem = f"{out}: output folder cannot be written ({e.strerror or e})"
        if problem is None and restart_path:
            try:
                check_checkpoint(restart_path, case)
            except CheckpointError as e:
                problem = str(e)
    problem = comm.bcast(problem, root=0)
    if problem is not None:
        return _fail(comm, problem)

    from parsw.io.state import write_profile_csv, write_state
    from parsw.output import Output
    from parsw.plot import plot_dam_break
    from parsw.progress import Progress
    from parsw.report import dam_break_l1
    from parsw.simulation import Simulation

    case_text = Path(case_path).read_text()
    t0 = time.perf_counter()
    progress = None if quiet else Progress(case.run.t_end, case.output.progress_every)
    restart = read_checkpoint(restart_path, comm) if restart_path else None
    sim = Simulation(case, comm=comm.Dup(), progress=progress, restart=restart)
    output = Output(case, out, sim.domain.comm, case_text)
    if restart is None:
        output.begin(sim)
    else:
        output.restore(restart)
        if comm.Get_rank() == 0:
            print(f"restarted from {restart_path} at t = {sim.t:g} s, step {sim.step}", flush=True)
    volume0 = sim.total("mass")
    t1 = time.perf_counter()
    sim.run(hooks=[output])
    t2 = time.perf_counter()
    if progress is not None:
        progress.close(sim)
    written = output.finish(sim)
    volume1 = sim.total("mass")
    n = sim.count()
    parts = sim.gather()
    if comm.Get_rank() == 0:
        state = out / "final.h5"
        write_state(state, parts, sim.t, sim.step, case_text)
        l1h, l1u, prof = dam_break_l1(case, parts, sim.t)
        write_profile_csv(out / "profile.csv", prof)
        png = out / "depth.png"
        pictured = plot_dam_break(png, case, parts, prof, sim.t)
        steps = sim.step - (restart["step"] if restart else 0)
        print(f"{case.case.name}: {n} particles, {sim.step} steps to t = {sim.t:.3f} s on "
              f"{comm.Get_size()} rank(s): setup {t1 - t0:.2f} s, run {t2 - t1:.2f} s "
              f"({n * steps / max(t2 - t1, 1e-300):.3g} particle-steps/s)")
        print(f"L1 error of depth / h0 = {l1h:.4%}, of velocity / c0 = {l1u:.4%}; "
              f"volume change {volume1 / volume0 - 1:.1e}")
        print(f"state:   {state.resolve()}")
        print(f"profile: {(out / 'profile.csv').resolve()}")
        for p in written:
            print(f"output:  {Path(p).resolve()}")
        print(f"picture: {png.resolve()}" if pictured else "picture: none (matplotlib is not installed)")
    return 0
