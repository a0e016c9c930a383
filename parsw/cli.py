"""Command line: `parsw run CASE.toml [--out DIR]`, `parsw keys`, `parsw plot`, `parsw bench`,
`parsw workprecision` (also under mpirun). This module parses the arguments and hands each
command to its module (runner.py, dry_run.py, plot.py, studies/); it imports them when the
command runs, so that `parsw --help` loads neither numpy nor numba, MPI nor h5py."""
import argparse
import re
import sys
from pathlib import Path

from parsw import __version__
from parsw.exits import SelfComm, closed_pipe, fail, internal_error, io_error


def _parser():
    ap = argparse.ArgumentParser(prog="parsw", description="SPH shallow-water flood solver")
    ap.add_argument("--version", action="version", version=f"parsw {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a case file")
    run.add_argument("case", help="case file (TOML), e.g. cases/dambreak_2d.toml")
    run.add_argument("--out", help="output folder (default: out/<case name>)")
    run.add_argument("--quiet", action="store_true", help="no progress reports")
    run.add_argument("--restart", metavar="CHECKPOINT", help="continue from a checkpoint file")
    run.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                     help="override a case key (repeatable), e.g. --set particles.spacing=5")
    run.add_argument("--dry-run", action="store_true",
                     help="validate the case, print its particle count, memory and the physics it "
                          "turns on, and stop")
    sub.add_parser("keys", help="list every case-file key with its default and meaning")
    plot = sub.add_parser("plot", help="PNG map of a snapshot, final.h5 or a flood.h5 layer")
    plot.add_argument("snapshot", help="snapshots/snap_NNNNNN.h5, final.h5 or flood.h5 of a run, "
                      "or an XDMF index (snapshots.xdmf: its last snapshot)")
    plot.add_argument("--out", help="PNG file (default: beside the snapshot, .png)")
    plot.add_argument("--field", help="what to draw: depth (default), eta, speed, hazard (depth x "
                      "speed) or bed for particles; for flood.h5 a layer: max_depth (default), "
                      "max_eta, max_speed, max_depth_speed, arrival_time, wet_duration, hazard_aidr, "
                      "hazard_rating, hazard_rating_class")
    pg = sub.add_parser("plot-gauges", help="PNG of gauge series, against a measured record")
    pg.add_argument("gauges", help="gauges.csv of a run")
    pg.add_argument("--measured", help="measured record, NTHMP column format (e.g. ts2b.txt)")
    pg.add_argument("--shift", type=float, default=0.0,
                    help="model time = measured time - SHIFT [s] (conical island: 25.97)")
    pg.add_argument("--quantity", default="eta", choices=["eta", "depth", "vx", "vy"])
    pg.add_argument("--datum", type=float, default=None,
                    help="subtract this level from parsw's surface (default with --measured: "
                         "each gauge's first reading)")
    pg.add_argument("--out", help="PNG file (default: beside gauges.csv, gauges.png)")
    bench = sub.add_parser("bench", help="throughput benchmark on a 2D dam break")
    bench.add_argument("--particles", type=int, default=100_000, help="about this many particles")
    bench.add_argument("--steps", type=int, default=5, help="steps timed")
    bench.add_argument("--momentum", default="variational", choices=["variational", "vila"])
    bench.add_argument("--integrator", default="leapfrog", choices=["rk4", "leapfrog"],
                       help="the solver's default (leapfrog), or rk4")
    bench.add_argument("--cfl", type=float, default=0.5)
    bench.add_argument("--balance", default="work", choices=["work", "count"],
                       help="[parallel] balance of the strips (default work)")
    bench.add_argument("--develop", type=float, default=10.0,
                       help="simulated seconds of dam break before the timed steps (checkpointed)")
    wp = sub.add_parser("workprecision", add_help=False,
                        help="run time against error at several spacings and configurations "
                             "(parsw workprecision --help)")
    wp.add_argument("rest", nargs=argparse.REMAINDER)
    return ap


def main(argv=None):
    """The command line. An error ends every rank promptly: a closed output pipe quietly (141,
    as a process ended by SIGPIPE), a file-system error (a full disk, a folder removed) with one
    line (2), anything else, a bug, with one line naming the file its traceback went to (1)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    comm = SelfComm()               # until MPI is set up: workprecision runs its own processes
    try:
        if argv[:1] == ["workprecision"]:
            # lazy, as every command's module: `parsw --help` loads none of them
            from parsw.studies.workprecision import main as workprecision
            return workprecision(argv[1:])
        args = _parser().parse_args(argv)
        from parsw.parallel.mpi import MPI      # lazy: mpi4py starts MPI; --help does not
        comm = MPI.COMM_WORLD
        if args.command == "run":
            code = run(args, comm)
        elif args.command == "keys":
            code = keys()
        elif args.command in ("plot", "plot-gauges"):
            code = plot(args, comm)
        else:
            from parsw.studies.bench import bench      # lazy: numba, MPI
            code = bench(args, comm)
        sys.stdout.flush()          # here, not at exit: a closed pipe is then caught below
        return code
    except BrokenPipeError:     # the reader of stdout went away (`parsw keys | head`): quiet
        return closed_pipe(comm)
    except OSError as e:        # the file system, not parsw: one line
        return io_error(comm, e)
    except Exception as e:      # noqa: BLE001 - a bug: its traceback to a file, one line here
        return internal_error(comm, e)


def run(args, comm):
    """`parsw run`: the run of the case, or with --dry-run what it would be."""
    if args.dry_run:
        from parsw import dry_run         # lazy: `parsw --help` loads no numpy, numba nor MPI
        return dry_run.command(args, comm)
    return run_case(args.case, args.out, comm, args.restart, args.quiet, args.set)


def run_case(case_path, out=None, comm=None, restart_path=None, quiet=False, overrides=()):
    """`parsw run` on a communicator (default: the world): validate, run, write; the exit status
    (0; 2 bad input; 3 the run went wrong; 4 the wall limit, 128 + n signal n; 1 a bug):
    runner.run_case."""
    from parsw import runner              # lazy: `parsw --help` loads no numpy, numba nor MPI
    return runner.run_case(case_path, out, comm, restart_path, quiet, overrides)


def plot(args, comm):
    """`parsw plot` and `parsw plot-gauges` (rank 0 draws)."""
    from parsw.plot import PARTICLE_FIELDS, plot_flood, plot_gauges, plot_snapshot  # lazy: numpy
    if comm.Get_rank() != 0:
        return 0
    src = Path(args.snapshot if args.command == "plot" else args.gauges)
    if not src.is_file():
        return fail(comm, f"{src}: no such file")
    if args.command == "plot":
        png = Path(args.out) if args.out else src.with_suffix(".png")
        if src.suffix.lower() == ".xdmf":
            src = _last_h5_of(src)
            if src is None or not src.is_file():
                return fail(comm, f"{args.snapshot}: an XDMF index with no readable snapshot")
        import h5py                      # lazy: `parsw --help` loads no h5py
        try:
            with h5py.File(src, "r") as f:
                flood = "particles" not in f
        except OSError:
            return fail(comm, f"{src}: not an HDF5 file of a run")
        try:
            if flood:
                ok = plot_flood(png, src, args.field or "max_depth")
            elif (args.field or "depth") not in PARTICLE_FIELDS:
                return fail(comm, f"--field {args.field}: expected one of "
                             f"{', '.join(PARTICLE_FIELDS)} for particles")
            else:
                ok = plot_snapshot(png, src, args.field or "depth")
        except ValueError as e:
            return fail(comm, str(e))
    else:
        if args.measured and not Path(args.measured).is_file():
            return fail(comm, f"{args.measured}: no such measured file")
        png = Path(args.out) if args.out else src.with_name("gauges.png")
        try:
            ok = plot_gauges(png, src, args.measured, args.shift, args.quantity, args.datum)
        except ValueError as e:
            return fail(comm, str(e))
    if not ok:
        return fail(comm, "matplotlib is not installed: no picture", 1)
    print(f"picture: {png.resolve()}")
    return 0


def _last_h5_of(xdmf):
    """The last HDF5 file an XDMF index refers to (its path relative to the index), or None."""
    names = re.findall(r"([^\s<>\"]+\.h5):", Path(xdmf).read_text(errors="replace"))
    return (Path(xdmf).parent / names[-1]) if names else None


def keys():
    """Print the case-file schema: [section] key = default  # meaning."""
    from parsw.checks import REQUIRED
    from parsw.schema import FREE_SECTIONS, SCHEMA   # lazy: numba (the forms' kernels)
    print("# every case-file key: default, meaning, what it accepts. The equations behind them: "
          "docs/physics.md; from Python: docs/api.md")
    for section, table in SCHEMA.items():
        print(f"[{section}]")
        for key, (check, default, meaning) in table.items():
            d = "(required)" if default is REQUIRED else repr(default)
            print(f"  {key:16s} {d:14s} {meaning}; {getattr(check, 'expected', '')}")
    for section, (check, meaning) in FREE_SECTIONS.items():
        print(f"[{section}]")
        print(f"  {'<name>':16s} {'':14s} {meaning}; {getattr(check, 'expected', '')}")
    return 0
