"""A run of a case (`parsw run CASE`, parsw.run_case): validate, lock the output folder, set up,
check the outputs' budget, run the time loop with its outputs, write the final state and the
summary; what ends the run otherwise (a fault, a signal, the wall limit, a full disk, a bug) ends
it with its exit status and one line (parsw/exits.py)."""
import hashlib
import importlib.util
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import parsw.kernels as kernels
from parsw import config, output_budget
from parsw.exits import fail, internal_error, io_error
from parsw.health import RunFault, newton_fault
from parsw.io import state as state_io
from parsw.io.atomic import check_writable
from parsw.io.checkpoint import CheckpointError, check_checkpoint, read_checkpoint
from parsw.io.lock import LockError, OutputLock
from parsw.io.parallel_h5 import write_blocks
from parsw.io.raster import use_cache_folder
from parsw.io.snapshots import particle_blocks
from parsw.needs import describe
from parsw.output import Output
from parsw.parallel.mpi import MPI
from parsw.physics import DepthSolveError
from parsw.plot import particle_sample, plot_dam_break, plot_flood, plot_sample
from parsw.progress import Progress
from parsw.scenes import EmptyScene, scene_of
from parsw.simulation import Simulation, peak_rss_mb
from parsw.stop import StopRequests, StopRun


def run_case(case_path, out=None, comm=None, restart_path=None, quiet=False, overrides=()):
    """`parsw run` on a communicator (default: the world): validate, run, write. Returns the exit
    status: 0; 2 bad input (or an output folder in use, or a file system that fails a write: a
    full disk); 3 the run went wrong (health.py); 4 the wall limit, 128 + n signal n (stop.py),
    each after a checkpoint; 1 an internal error (its traceback in <out>/error-rank<r>.txt).
    A large ESRI ASCII DEM is parsed once into <out>/cache (io/raster.py), read by windows after."""
    before = use_cache_folder(Path(out) / "cache" if out else None)
    try:
        return _run_case(case_path, out, comm, restart_path, quiet, overrides)
    finally:
        use_cache_folder(before)


def _run_case(case_path, out, comm, restart_path, quiet, overrides):
    """run_case, its grid cache folder set."""
    if comm is None:
        comm = MPI.COMM_WORLD
    try:
        case = config.with_overrides(config.load(case_path), overrides)
    except config.CaseError as e:
        return fail(comm, str(e))
    out = Path(out) if out else Path("out") / case.case.name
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
        return fail(comm, problem)
    if not quiet:
        _compile_notice(comm)
    try:
        return _run(case, out, comm, restart_path, quiet)
    except BrokenPipeError:            # stdout closed: main ends quietly
        raise
    except OSError as e:               # a full disk, a folder removed: one line, exit 2
        return io_error(comm, e, lock)
    except Exception as e:             # noqa: BLE001 - a bug: traceback to <out>/error-rank<r>.txt
        return internal_error(comm, e, out, lock)
    finally:
        lock.release()


def _run(case, out, comm, restart_path, quiet):
    """The run of a validated case into a locked output folder."""
    rss_start = peak_rss_mb()              # the interpreter and the libraries, before set-up
    case_text = config.to_toml(case)       # the effective case: file, defaults and --set
    t0 = time.perf_counter()
    progress = None if quiet else Progress(case.run.t_end, case.output.progress_every)
    restart = read_checkpoint(restart_path, comm) if restart_path else None
    try:
        sim = Simulation(case, comm=comm.Dup(), progress=progress, restart=restart)
    except DepthSolveError as e:
        return fail(comm, str(newton_fault(str(e), 0, 0.0)), 3)
    except EmptyScene as e:            # every rank builds the same lattice: all raise
        return fail(comm, str(e))
    problem = _output_problem(case, sim, out, comm)
    if problem is not None:
        return fail(comm, problem)
    bed = sim.physics.bed_at if sim.physics.has_bed else None
    wb = sim.well_balancing
    if comm.Get_rank() == 0 and case.chosen and restart is None:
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
            return fail(comm, f"{e}\ndiagnostic snapshot: {path.resolve()}", 3)
        # ... or on this rank alone (an error inside its step, health.error_fault): the others
        # wait in a collective, so this rank writes its own particles and ends every rank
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
        return fail(comm, msg, e.code)
    t2 = time.perf_counter()
    if progress is not None:
        progress.close(sim)
    written = output.finish(sim)
    volume1 = sim.total("volume")
    ledger = sim.volume_ledger()
    n = sim.count()
    memory = sim.memory(rss_start)
    phases = sim.phases()
    try:           # every rank writes its own rows: nothing is gathered to one rank
        state_io.write_state(out / "final.h5", sim.domain.comm, sim.state, sim.t, sim.step,
                             case_text, bed)
    except OSError as e:               # disk full, folder removed: one line, no partial file
        return fail(comm, _unwritten(e, out), 2)
    errors, prof, sample = _end_of_run(case, sim, bed)     # every rank its own particles
    if comm.Get_rank() != 0:
        return 0
    end = RunEnd(particles=n, steps=sim.step - (restart["step"] if restart else 0),
                 setup_s=t1 - t0, run_s=t2 - t1, volume0=volume0, volume1=volume1,
                 ledger=ledger, memory=memory, written=written, errors=errors, profile=prof,
                 sample=sample, phases=phases)
    try:
        return _finish(case, out, comm, sim, output, end)
    except OSError as e:
        return fail(comm, _unwritten(e, out), 2)


def _output_problem(case, sim, out, comm):
    """Collective, after set-up and before any output: an output interval shorter than the
    first step, or files that will not fit in the output folder (output_budget.py); the same
    message (or None) on every rank."""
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


@dataclass(frozen=True)
class RunEnd:
    """What a finished run hands to rank 0's summary (_finish)."""
    particles: int              # at the end
    steps: int                  # taken by this run (after a restart: since it)
    setup_s: float              # wall seconds of the set-up (restart and outputs' start)
    run_s: float                # wall seconds of the time loop
    volume0: float              # the water at the start of the time loop and at its end
    volume1: float
    ledger: dict                # Simulation.volume_ledger
    memory: dict                # Simulation.memory
    written: list               # the output files (Output.finish)
    errors: dict                # the scene's errors (_end_of_run)
    profile: dict               # the scene's profile, or None
    sample: dict                # the particles drawn in the picture, or None
    phases: dict = None         # the time loop's wall seconds by phase (Simulation.phases)


def _finish(case, out, comm, sim, output, end):
    """Rank 0, after final.h5 is written and _end_of_run: the profile, the picture (of the
    sample), run.json and the summary lines."""
    n, ledger, written, errors, prof, sample = (end.particles, end.ledger, end.written,
                                                end.errors, end.profile, end.sample)
    run_s = end.run_s
    state = out / "final.h5"
    png = out / "depth.png"
    if prof is not None:
        state_io.write_profile_csv(out / "profile.csv", prof)
    if sample is None:
        pictured = False
    elif prof is not None:
        pictured = plot_dam_break(png, case, sample, prof, sim.t, n=sample["n"])
    else:
        pictured = plot_sample(png, sample, sim.t, output.case_text, state.name)
    # relative to the water at the start; a run that started dry has none to be relative to
    # (null: its volume_ledger's balance says how well the water let in was kept)
    change = end.volume1 / end.volume0 - 1 if end.volume0 > 0.0 else None
    summary = dict(case=case.case.name, ranks=comm.Get_size(), particles=n, steps=end.steps,
                   step=sim.step, time=sim.t, setup_s=end.setup_s, run_s=run_s,
                   wall_per_step_s=run_s / max(end.steps, 1),
                   particle_steps_per_s=sim.particle_steps / max(run_s, 1e-300),
                   redistributions=sim.redistribution.count, rebalances=sim.rebalances,
                   snapshots=output.snapshot_count, snapshot_s=output.snapshot_s,
                   checkpoints=output.checkpoint_count, checkpoint_s=output.checkpoint_s,
                   volume_change=change, well_balancing=sim.well_balancing,
                   volume_ledger=ledger, **output.sections.summary(), **end.memory,
                   **errors)
    summary["phases"] = end.phases
    if output.gauges:
        summary["points"] = output.gauges.points()
    state_io.write_json(out / "run.json", summary)
    print(f"{case.case.name}: {n} particles, {sim.step} steps to t = {sim.t:.3f} s on "
          f"{comm.Get_size()} rank(s): setup {end.setup_s:.2f} s, run {run_s:.2f} s "
          f"({sim.particle_steps / max(run_s, 1e-300):.3g} particle-steps/s"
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


def write_fault(path, sim, case_text, message):
    """Collective: the particles as they were when the run stopped (snapshot layout, plus the
    fault's message as an attribute). Returns the path."""
    p = sim.state
    bed = sim.physics.bed_at(p.x, p.y) if sim.physics.has_bed else None
    write_blocks(path, sim.domain.comm, particle_blocks(p, sim.domain.rank, bed),
                 attrs=dict(time=sim.t, step=sim.step, case=case_text, fault=message))
    return Path(path)


def _kernels_uncompiled():
    """Whether Numba's cache holds no compiled kernel of parsw/kernels (no index file *.nbi of
    theirs where Numba keeps them: NUMBA_CACHE_DIR, which parsw/kernels sets for a read-only
    install, else __pycache__ beside the sources), as on the first run after an install: the run
    compiles them before its first step."""
    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        return False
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
    Numba's cache (otherwise the run is silent while they compile)."""
    global _compile_noticed
    if _compile_noticed or comm.Get_rank() != 0:
        return
    _compile_noticed = True
    if _kernels_uncompiled():
        print("parsw: compiling the kernels (first run after install, about 30 s)...", flush=True)
