"""Command line: `parsw run CASE.toml [--out DIR]`, `parsw bench [...]` (also under mpirun)."""
import argparse
import sys
import time
from pathlib import Path


def _parser():
    from parsw import __version__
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


def _fail(comm, msg, code=2):
    if comm.Get_rank() == 0:
        print(f"parsw: error: {msg}", file=sys.stderr, flush=True)
    return code


def main(argv=None):
    """The command line. An error ends every rank promptly: a closed output pipe quietly (141,
    as a process ended by SIGPIPE), a file-system error (a full disk, a folder removed) with one
    line (2), anything else, a bug, with one line naming the file its traceback went to (1)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    comm = _Self()                  # until MPI is set up: workprecision runs its own processes
    try:
        if argv[:1] == ["workprecision"]:
            from parsw.studies.workprecision import main as workprecision
            return workprecision(argv[1:])
        args = _parser().parse_args(argv)
        from parsw.parallel.mpi import MPI
        comm = MPI.COMM_WORLD
        if args.command == "run":
            code = run(args, comm)
        elif args.command == "keys":
            code = keys()
        elif args.command in ("plot", "plot-gauges"):
            code = plot(args, comm)
        else:
            from parsw.studies.bench import bench
            code = bench(args, comm)
        sys.stdout.flush()          # here, not at exit: a closed pipe is then caught below
        return code
    except BrokenPipeError:     # the reader of stdout went away (`parsw keys | head`): quiet
        return _closed_pipe(comm)
    except OSError as e:        # the file system, not parsw: one line
        return _io_error(comm, e)
    except Exception as e:      # noqa: BLE001 - a bug: its traceback to a file, one line here
        return _internal_error(comm, e)


class _Self:
    """The communicator of one process before MPI is set up (rank 0 of 1)."""

    def Get_rank(self):
        return 0

    def Get_size(self):
        return 1


CLOSED_PIPE = 141               # 128 + SIGPIPE: what a process ended by a closed pipe returns


def _closed_pipe(comm):
    """Quiet end on a closed stdout: later writes (the interpreter's flush at exit included) go
    to /dev/null instead of raising again; the other ranks are ended with this one."""
    import os
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass
    if comm.Get_size() > 1:
        comm.Abort(CLOSED_PIPE)
    return CLOSED_PIPE


def _io_message(e):
    """One line for an OSError: its own text where it has no errno (parsw's write errors name
    the file and the cause), else the file and the system's reason."""
    if e.strerror is None:
        return str(e)
    return f"{e.filename}: {e.strerror}" if e.filename else e.strerror


def _io_error(comm, e, lock=None):
    """Exit 2 on an OSError, one line: from rank 0 where every rank raised it together
    (io/atomic.CollectiveOSError), else from the rank that raised it, which ends the others."""
    from parsw.io.atomic import CollectiveOSError
    msg = (f"{_io_message(e)} (the run stopped; the files already written are whole)")
    if isinstance(e, CollectiveOSError):
        return _fail(comm, msg, 2)
    _print_err(f"parsw: error: {msg}" if comm.Get_size() == 1 else
               f"parsw: rank {comm.Get_rank()}: error: {msg}")
    if comm.Get_size() > 1:
        if lock is not None:
            lock.release()
        comm.Abort(2)
    return 2


def _print_err(line):
    try:
        print(line, file=sys.stderr, flush=True)
    except OSError:
        pass


def _internal_error(comm, e, out=None, lock=None):
    """Exit 1 on an unexpected exception (a bug): its traceback written to
    <out>/error-rank<r>.txt (the system's temporary folder where there is no output folder or it
    cannot be written) and one line naming that file; the other ranks are ended with this one."""
    import os
    import tempfile
    import traceback
    rank = comm.Get_rank()
    text = "".join(traceback.format_exception(type(e), e, e.__traceback__))
    where = None
    if out is not None:
        try:
            from parsw.io.atomic import atomic_path
            where = Path(out) / f"error-rank{rank}.txt"
            with atomic_path(where) as tmp:
                Path(tmp).write_text(text)
        except OSError:
            where = None
    if where is None:
        try:
            fd, name = tempfile.mkstemp(prefix=f"parsw-error-rank{rank}-", suffix=".txt")
            with os.fdopen(fd, "w") as f:
                f.write(text)
            where = Path(name)
        except OSError:
            where = None
    line = f"parsw: rank {rank}: internal error: {type(e).__name__}: {e}"
    _print_err(f"{line} (a bug in parsw; traceback in {where.resolve()}: please report it with "
               "that file)" if where is not None else f"{line}\n{text}")
    if comm.Get_size() > 1:
        if lock is not None:
            lock.release()
        comm.Abort(1)
    return 1


def _kernels_uncompiled():
    """Whether Numba's cache holds no compiled kernel of parsw/kernels (no index file *.nbi of
    theirs where Numba keeps them: NUMBA_CACHE_DIR, which parsw/kernels sets for a read-only
    install, else __pycache__ beside the sources), as on the first run after an install: the run
    compiles them before its first step."""
    import hashlib
    import os
    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        return False
    import parsw.kernels as kernels          # chooses the cache folder on import
    here = os.path.dirname(os.path.abspath(kernels.__file__))
    cache = os.environ.get("NUMBA_CACHE_DIR")
    folder = (Path(cache) / f"{os.path.basename(here)}_{hashlib.sha1(here.encode()).hexdigest()}"
              if cache else Path(here) / "__pycache__")
    modules = {p.stem for p in Path(here).glob("*.py")} - {"__init__"}
    try:
        return not any(p.name.split(".")[0] in modules for p in folder.glob("*.nbi"))
    except OSError:
        return True


_compile_noticed = False


def _compile_notice(comm):
    """Rank 0 says, once per process, that the kernels are being compiled when they are not in
    Numba's cache (otherwise the run is silent for the compilation's half minute)."""
    global _compile_noticed
    if _compile_noticed or comm.Get_rank() != 0:
        return
    _compile_noticed = True
    if _kernels_uncompiled():
        print("parsw: compiling the kernels (first run after install, about 30 s)...", flush=True)


def plot(args, comm):
    """`parsw plot` and `parsw plot-gauges` (rank 0 draws)."""
    from parsw.plot import PARTICLE_FIELDS, plot_flood, plot_gauges, plot_snapshot
    if comm.Get_rank() != 0:
        return 0
    src = Path(args.snapshot if args.command == "plot" else args.gauges)
    if not src.is_file():
        return _fail(comm, f"{src}: no such file")
    if args.command == "plot":
        png = Path(args.out) if args.out else src.with_suffix(".png")
        if src.suffix.lower() == ".xdmf":
            src = _last_h5_of(src)
            if src is None or not src.is_file():
                return _fail(comm, f"{args.snapshot}: an XDMF index with no readable snapshot")
        import h5py
        try:
            with h5py.File(src, "r") as f:
                flood = "particles" not in f
        except OSError:
            return _fail(comm, f"{src}: not an HDF5 file of a run")
        try:
            if flood:
                ok = plot_flood(png, src, args.field or "max_depth")
            elif (args.field or "depth") not in PARTICLE_FIELDS:
                return _fail(comm, f"--field {args.field}: expected one of "
                             f"{', '.join(PARTICLE_FIELDS)} for particles")
            else:
                ok = plot_snapshot(png, src, args.field or "depth")
        except ValueError as e:
            return _fail(comm, str(e))
    else:
        if args.measured and not Path(args.measured).is_file():
            return _fail(comm, f"{args.measured}: no such measured file")
        png = Path(args.out) if args.out else src.with_name("gauges.png")
        try:
            ok = plot_gauges(png, src, args.measured, args.shift, args.quantity, args.datum)
        except ValueError as e:
            return _fail(comm, str(e))
    if not ok:
        return _fail(comm, "matplotlib is not installed: no picture", 1)
    print(f"picture: {png.resolve()}")
    return 0


def _last_h5_of(xdmf):
    """The last HDF5 file an XDMF index refers to (its path relative to the index), or None."""
    import re
    names = re.findall(r"([^\s<>\"]+\.h5):", Path(xdmf).read_text(errors="replace"))
    return (Path(xdmf).parent / names[-1]) if names else None


def dry_run(case, comm):
    """What a run of `case` would be: particles, memory, physics (rank 0 prints)."""
    from parsw.config import (BYTES_PER_NODE, BYTES_PER_PARTICLE, flood_bytes_per_cell,
                              flood_cells, lattice_nodes)
    from parsw.parallel.initial import line_counts, strip_axis
    from parsw.needs import describe
    from parsw.scenes import EmptyScene, check_not_empty, rest_level
    try:               # counted column by column over the ranks: no rank makes them all
        columns, rows = line_counts(case, comm)
        n = int(columns[0].sum())
        check_not_empty(case, n)
        axis = strip_axis(case, columns, rows)
    except EmptyScene as e:
        return _fail(comm, str(e))
    if comm.Get_rank() != 0:
        return 0
    nodes = lattice_nodes(case)
    cells = flood_cells(case)
    flood = cells * flood_bytes_per_cell()
    nm, v, fr, rd, b = case.numerics, case.viscosity, case.friction, case.redistribution, case.bed
    bed = ("flat (no bed term)" if not (b.shapes or b.dem) else
           ", ".join(filter(None, [f"{len(b.shapes)} shape(s)" if b.shapes else "",
                                   f"DEM {b.dem}" if b.dem else ""])))
    if b.dem:                                   # its NODATA cells and what is done with them
        from parsw.bathymetry import dem_nodata
        from parsw.checks import beside_case
        from parsw.io.raster import scan
        dem = beside_case(case.path, b.dem)
        if scan(dem, "DEM")["nodata"]:
            walls = sum(1 for k in case.derived if k.startswith("nodata:"))
            bed += (f" ({dem_nodata(dem).count} NODATA cells: " + (
                f"walls ({walls} obstacles)" if b.nodata == "wall" else
                "filled along their rows, then columns") + ")")
    fp = case.footprints
    if fp:
        bed += (f"; {len(fp)} building(s) from footprint files, " + (
            "solid (obstacles)" if case.buildings.mode == "solid" else
            f"raised {case.buildings.height:g} m"))
    level = rest_level(case)
    wb = ("not needed" if not (b.shapes or b.dem) else "off ([bed] well_balanced = false)"
          if not b.well_balanced else f"on (still water at {level:g} m)" if level is not None
          else f"off (the {case.case.scene} scene has no still-water state)")
    sides = f"x {case.domain.x_lo} / {case.domain.x_hi}" + (
        f", y {case.domain.y_lo} / {case.domain.y_hi}" if case.case.dim == 2 else "")
    lines = [
        f"{case.path}: valid. {case.case.dim}D {case.case.scene}, {n} particles at t = 0 "
        f"(lattice of {nodes} nodes, spacing {case.particles.spacing:g} m)",
        f"memory: about {(n * BYTES_PER_PARTICLE + nodes * BYTES_PER_NODE + flood) / 1e6:.3g} MB "
        f"in all (set-up peak; {(n * BYTES_PER_PARTICLE + flood) / 1e6:.3g} MB while running"
        + (f", of which the flood map's {cells} cells {flood / 1e6:.3g} MB" if cells else "") + ")",
        f"momentum: {nm.momentum}; kernel {nm.kernel}, {nm.kernel_shape}; {nm.integrator} at CFL "
        f"{nm.cfl:g}",
        f"viscosity: alpha {v.alpha:g}, beta {v.beta:g}, switch {v.switch}",
        *([describe(case.chosen)] if case.chosen else []),
        f"bed: {bed}; well-balancing {wb}; terrain-following {b.terrain_following}",
        f"friction: " + (", ".join(filter(None, [
            f"Manning n = {fr.manning:g}" + (" elsewhere" if fr.manning_map or case.friction_zones
                                            else ""),
            f"map {fr.manning_map} ({fr.manning_map_sampling})" if fr.manning_map else "",
            f"{len(case.friction_zones)} zone(s)" if case.friction_zones else ""]))
            if fr.manning > 0 or fr.manning_map or case.friction_zones else "off"),
        f"redistribution: " + (f"every {rd.every} steps" if rd.every else "off")
        + (f", at disorder {rd.disorder:g}" if rd.disorder else ""),
        f"boundaries: {sides}; {len(case.obstacles)} obstacle(s); {len(case.gauges)} gauge(s)",
        f"parallel: strips along {'xy'[axis]} ([parallel] axis = {case.parallel.axis}), balanced "
        f"by {case.parallel.balance}",
        f"run: to t = {case.run.t_end:g} s" + (f", wall limit {case.run.wall_limit:g} s"
                                              if case.run.wall_limit else ""),
    ]
    print("\n".join(lines))
    return 0


def keys():
    """Print the case-file schema: [section] key = default  # meaning."""
    from parsw.config import FREE_SECTIONS, REQUIRED, SCHEMA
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


def write_fault(path, sim, case_text, message):
    """Collective: the particles as they were when the run stopped (snapshot layout, plus the
    fault's message as an attribute). Returns the path."""
    from parsw.io.parallel_h5 import write_blocks
    from parsw.io.snapshots import particle_blocks
    p = sim.state
    bed = sim.physics.bed_at(p.x, p.y) if sim.physics.has_bed else None
    write_blocks(path, sim.domain.comm, particle_blocks(p, sim.domain.rank, bed),
                 attrs=dict(time=sim.t, step=sim.step, case=case_text, fault=message))
    return Path(path)


def run(args, comm):
    if args.dry_run:
        from parsw import config
        try:
            case = config.with_overrides(config.load(args.case), args.set)
        except config.CaseError as e:
            return _fail(comm, str(e))
        return dry_run(case, comm)
    return run_case(args.case, args.out, comm, args.restart, args.quiet, args.set)


def run_case(case_path, out=None, comm=None, restart_path=None, quiet=False, overrides=()):
    """`parsw run` on a communicator (default: the world): validate, run, write. Returns the exit
    status: 0; 2 bad input (or an output folder in use, or a file system that fails a write: a
    full disk); 3 the run went wrong (health.py); 4 the wall limit, 128 + n signal n (stop.py),
    each after a checkpoint; 1 an internal error (its traceback in <out>/error-rank<r>.txt).
    A large ESRI ASCII DEM is parsed once into <out>/cache (io/raster.py), read by windows after."""
    from parsw.io.raster import use_cache_folder
    before = use_cache_folder(Path(out) / "cache" if out else None)
    try:
        return _run_case(case_path, out, comm, restart_path, quiet, overrides)
    finally:
        use_cache_folder(before)


def _run_case(case_path, out, comm, restart_path, quiet, overrides):
    """run_case, its grid cache folder set."""
    if comm is None:
        from parsw.parallel.mpi import MPI
        comm = MPI.COMM_WORLD
    from parsw import config
    from parsw.io.atomic import check_writable
    from parsw.io.checkpoint import CheckpointError, check_checkpoint
    from parsw.io.lock import LockError, OutputLock
    try:
        case = config.with_overrides(config.load(case_path), overrides)
    except config.CaseError as e:
        return _fail(comm, str(e))
    out = Path(out) if out else Path("out") / case.case.name
    from parsw.io.raster import use_cache_folder
    use_cache_folder(out / "cache")      # (the folder known only now without --out)
    problem = None
    lock = OutputLock(out)
    if comm.Get_rank() == 0:
        try:
            check_writable(out)
        except OSError as e:
            problem = f"{out}: output folder cannot be written ({e.strerror or e})"
    problem = comm.bcast(problem, root=0)
    if problem is None and restart_path:
        try:                       # every rank checks a share of it
            check_checkpoint(restart_path, case, comm)
        except CheckpointError as e:
            problem = str(e)
    if comm.Get_rank() == 0:
        if problem is None:
            try:
                lock.acquire()
            except LockError as e:
                problem = str(e)
    problem = comm.bcast(problem, root=0)
    if problem is not None:
        return _fail(comm, problem)
    if not quiet:
        _compile_notice(comm)
    try:
        return _run(case, out, comm, restart_path, quiet)
    except BrokenPipeError:            # stdout closed: main ends quietly
        raise
    except OSError as e:               # a full disk, a folder removed: one line, exit 2
        return _io_error(comm, e, lock)
    except Exception as e:             # noqa: BLE001 - a bug: traceback to <out>/error-rank<r>.txt
        return _internal_error(comm, e, out, lock)
    finally:
        lock.release()


def _run(case, out, comm, restart_path, quiet):
    """The run of a validated case into a locked output folder."""
    from parsw import config
    from parsw.health import RunFault, newton_fault
    from parsw.io.checkpoint import read_checkpoint
    from parsw.physics import DepthSolveError
    from parsw.output import Output
    from parsw.progress import Progress
    from parsw.scenes import EmptyScene
    from parsw.simulation import Simulation
    from parsw.stop import StopRequests, StopRun

    from parsw.simulation import peak_rss_mb
    rss_start = peak_rss_mb()              # the interpreter and the libraries, before set-up
    case_text = config.to_toml(case)       # the effective case: file, defaults and --set
    t0 = time.perf_counter()
    progress = None if quiet else Progress(case.run.t_end, case.output.progress_every)
    restart = read_checkpoint(restart_path, comm) if restart_path else None
    try:
        sim = Simulation(case, comm=comm.Dup(), progress=progress, restart=restart)
    except DepthSolveError as e:
        return _fail(comm, str(newton_fault(str(e), 0, 0.0)), 3)
    except EmptyScene as e:            # every rank builds the same lattice: all raise
        return _fail(comm, str(e))
    problem = _output_problem(case, sim, out, comm)
    if problem is not None:
        return _fail(comm, problem)
    bed = sim.physics.bed_at if sim.physics.has_bed else None
    wb = sim.well_balancing
    if comm.Get_rank() == 0 and case.chosen and restart is None:
        from parsw.needs import describe
        print(describe(case.chosen), flush=True)
    if comm.Get_rank() == 0 and wb["state"] != "not needed":
        extra = (f", {wb['how']}: largest bed correction {wb['largest_bed_correction_m']:.3g} m"
                 if wb["state"] == "on" else f": {wb['reason']}")
        print(f"well-balancing {wb['state']} ({wb['form']} momentum){extra}", flush=True)
    output = Output(case, out, sim.domain.comm, case_text, bed=bed,
                    bed_points=sim.bed_points if bed is not None else None,
                    edges=sim.domain.edges, axis=sim.domain.axis)
    if restart is None:
        output.begin(sim)
    else:
        output.restore(restart)
        if comm.Get_rank() == 0:
            print(f"restarted from {restart_path} at t = {sim.t:g} s, step {sim.step}", flush=True)
    volume0 = sim.total("volume")
    t1 = time.perf_counter()
    try:
        with StopRequests(sim.domain.comm, case.run.wall_limit, t0) as stop:
            sim.run(hooks=[output, stop])
    except RunFault as e:               # raised on every rank in the same step ...
        if e.collective or comm.Get_size() == 1:
            path = write_fault(out / "fault.h5", sim, case_text, str(e))
            return _fail(comm, f"{e}\ndiagnostic snapshot: {path.resolve()}", 3)
        # ... or on this rank alone (an error inside its step, health.error_fault): the others
        # wait in a collective, so this rank writes its own particles and ends every rank
        from mpi4py import MPI
        from parsw.io.parallel_h5 import write_blocks
        from parsw.io.snapshots import particle_blocks
        rank = comm.Get_rank()
        path = out / f"fault_rank{rank}.h5"
        try:
            write_blocks(path, MPI.COMM_SELF, particle_blocks(sim.state, 0, None),
                         attrs=dict(time=sim.t, step=sim.step, case=case_text, fault=str(e)))
            where = f"diagnostic snapshot (rank {rank}'s particles): {path.resolve()}"
        except Exception as w:          # noqa: BLE001 - the fault is the message that matters
            where = f"no diagnostic snapshot ({type(w).__name__}: {w})"
        print(f"parsw: rank {rank}: error: {e}\n{where}", file=sys.stderr, flush=True)
        comm.Abort(3)
        return 3
    except StopRun as e:                # every rank, at the end of the same step
        if progress is not None:
            progress.close(sim)
        msg = f"stopped at t = {sim.t:.6g} s, step {sim.step}: {e.reason}"
        if case.output.checkpoint_on_signal:
            path = output.checkpoint(sim)
            msg += (f"; checkpoint {Path(path).resolve()} (continue with: parsw run {case.path} "
                    f"--out {out} --restart {Path(path).resolve()})")
        return _fail(comm, msg, e.code)
    t2 = time.perf_counter()
    if progress is not None:
        progress.close(sim)
    written = output.finish(sim)
    volume1 = sim.total("volume")
    ledger = sim.volume_ledger()
    n = sim.count()
    memory = sim.memory(rss_start)
    from parsw.io import state as state_io
    try:           # every rank writes its own rows: nothing is gathered to one rank
        state_io.write_state(out / "final.h5", sim.domain.comm, sim.state, sim.t, sim.step,
                             case_text, bed)
    except OSError as e:               # disk full, folder removed: one line, no partial file
        return _fail(comm, _unwritten(e, out), 2)
    errors, prof, sample = _end_of_run(case, sim, bed)     # every rank its own particles
    if comm.Get_rank() != 0:
        return 0
    try:
        return _finish(case, out, comm, sim, output, n, ledger, volume0, volume1, written,
                       restart, memory, t0, t1, t2, errors, prof, sample)
    except OSError as e:
        return _fail(comm, _unwritten(e, out), 2)


def _output_problem(case, sim, out, comm):
    """Collective, after set-up and before any output: an output interval shorter than the
    first step, or files that will not fit in the output folder (output_budget.py); the same
    message (or None) on every rank."""
    from parsw import output_budget
    dt0 = sim.time_step()
    n = sim.count()
    problem = None
    if comm.Get_rank() == 0:
        problem = (output_budget.interval_problem(case, dt0)
                   or output_budget.disk_problem(case, n, out))
    return comm.bcast(problem, root=0)


def _end_of_run(case, sim, bed):
    """Collective, after final.h5 is written: the scene's errors against what it is known to do
    and its profile, each rank adding its own particles (sums and maxima reduced over the ranks:
    the same figures at any rank count), and for the picture a bounded sample of the particles
    gathered on rank 0 (plot.particle_sample; None where matplotlib is missing). Returns
    (errors, profile or None, sample or None); no rank reads final.h5 or holds every particle."""
    import importlib.util
    from parsw.plot import particle_sample
    from parsw.scenes import scene_of
    comm = sim.domain.comm
    scene = scene_of(case)
    errors, prof = {}, None
    if scene.has_errors:
        errors, prof = scene.errors(case, sim.state.as_dict(), sim.t, bed, comm=comm)
    sample = None
    if case.output.picture and importlib.util.find_spec("matplotlib") is not None:
        sample = particle_sample(sim.state, comm, bed)          # (the same answer on every rank)
    return errors, prof, sample


def _unwritten(e, out):
    return (f"{e.filename or out}: the final output could not be written "
            f"({e.strerror or e}); the files already written are whole")


def _finish(case, out, comm, sim, output, n, ledger, volume0, volume1, written, restart,
            memory, t0, t1, t2, errors, prof, sample):
    """Rank 0, after final.h5 is written and _end_of_run: the profile, the picture (of the
    sample), run.json and the summary lines."""
    from parsw.io.state import write_json, write_profile_csv
    state = out / "final.h5"
    png = out / "depth.png"
    if prof is not None:
        write_profile_csv(out / "profile.csv", prof)
    if case.output.picture:        # (parsw.plot imports matplotlib only to draw)
        from parsw.plot import plot_dam_break, plot_flood, plot_sample
    if sample is None:
        pictured = False
    elif prof is not None:
        pictured = plot_dam_break(png, case, sample, prof, sim.t, n=sample["n"])
    else:
        pictured = plot_sample(png, sample, sim.t, output.case_text, state.name)
    steps = sim.step - (restart["step"] if restart else 0)
    # relative to the water at the start; a run that started dry has none to be relative to
    # (null: its volume_ledger's balance says how well the water let in was kept)
    change = volume1 / volume0 - 1 if volume0 > 0.0 else None
    summary = dict(case=case.case.name, ranks=comm.Get_size(), particles=n, steps=steps,
                   step=sim.step, time=sim.t, setup_s=t1 - t0, run_s=t2 - t1,
                   wall_per_step_s=(t2 - t1) / max(steps, 1),
                   particle_steps_per_s=sim.particle_steps / max(t2 - t1, 1e-300),
                   redistributions=sim.redistribution.count, rebalances=sim.rebalances,
                   snapshots=output.snapshot_count, snapshot_s=output.snapshot_s,
                   checkpoints=output.checkpoint_count, checkpoint_s=output.checkpoint_s,
                   volume_change=change, well_balancing=sim.well_balancing,
                   volume_ledger=ledger, **output.sections.summary(), **memory,
                   **errors)
    if output.gauges:
        summary["points"] = output.gauges.points()
    write_json(out / "run.json", summary)
    print(f"{case.case.name}: {n} particles, {sim.step} steps to t = {sim.t:.3f} s on "
          f"{comm.Get_size()} rank(s): setup {t1 - t0:.2f} s, run {t2 - t1:.2f} s "
          f"({sim.particle_steps / max(t2 - t1, 1e-300):.3g} particle-steps/s"
          + (f", {sim.redistribution.count} redistributions" if sim.redistribution.count else "")
          + ")")
    if "l1_depth_over_h0" in errors:
        print(f"L1 error of depth / h0 = {errors['l1_depth_over_h0']:.4%}, of velocity / c0 = "
              f"{errors['l1_velocity_over_c0']:.4%}")
    else:
        for k, v in errors.items():
            print(f"{k.replace('_', ' ')}: {v:.4g}")
    print((f"volume change {change:.1e}" if change is not None else
           "volume change: none (no water at the start)") + (
        f"; ledger: in {ledger['inflow']:.6g}, out {ledger['outflow']:.6g}, stored "
        f"{ledger['stored']:.6g} m^(d+1), balance {ledger['balance']:.1e}"
        if ledger["inflow"] or ledger["outflow"] else ""))
    flood_h5 = out / "flood.h5"
    flood_png = out / "flood_max_depth.png"
    flood_pictured = (case.output.picture and case.bed.dem is not None and case.case.dim == 2
                      and flood_h5 in written and plot_flood(flood_png, flood_h5, "max_depth"))
    print(f"state:   {state.resolve()}")
    if prof is not None:
        print(f"profile: {(out / 'profile.csv').resolve()}")
    print(f"summary: {(out / 'run.json').resolve()}")
    for p in written:
        print(f"output:  {Path(p).resolve()}")
    if pictured:
        print(f"picture: {png.resolve()}")
    elif case.output.picture:
        print("picture: none (matplotlib is not installed)")
    if output.gauges:
        _print_points(summary["points"])
    if flood_pictured:
        print(f"flood map: {flood_png.resolve()}")
    return 0


def _print_points(points):
    """The points' peaks (run.json "points"), one line each; '-' where never wet."""
    def cell(v, fmt):
        return f"{'-':>9s}" if v is None else format(v, fmt)
    print(f"{'point':12s} {'peak stage':>10s} {'at':>9s} {'peak depth':>10s} {'at':>9s} "
          f"{'peak speed':>10s} {'at':>9s}  [m, s, m, s, m/s, s]")
    for name, r in points.items():
        print(f"{name[:12]:12s} " + " ".join(
            f"{cell(r[f'peak_{q}'], '10.4f'):>10s} {cell(r[f't_peak_{q}'], '9.3f'):>9s}"
            for q in ("stage", "depth", "speed")))
