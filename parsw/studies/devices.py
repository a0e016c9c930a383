"""What the paper's two devices buy (the anisotropic kernel and redistribution): a case run
with the circular and the elliptic kernel, each with and without periodic redistribution, with
its error and its cost per step (also under mpirun).

    python -m parsw.studies.devices CASE.toml [--every N] [--out DIR] [--set section.key=value ...]

Error: for a dam break, the L1 of depth over the channel / h0 against Ritter; for a case with
gauges and --measured TABLE (--shift S: model time = lab time - S), per gauge the arrival time
(10 % of the measured peak), the peak surface elevation and the RMS error of the series against
the measurement over the run, averaged over the --gauges listed. Cost: wall time per step of the
time loop (setup and JIT apart: a short warm-up run of each variant compiles first) and
particle-steps per second. Writes devices.csv and devices.png (error against cost per step)."""
import argparse
import csv
import time
from pathlib import Path

import numpy as np

from parsw import config
from parsw.gauges import Gauges
from parsw.io.measured import read_gauge_table
from parsw.parallel.mpi import MPI
from parsw.plot import pyplot, save_png
from parsw.scenes import scene_of
from parsw.simulation import Simulation

VARIANTS = (("circular", 0), ("circular", 1), ("elliptic", 0), ("elliptic", 1))


def gauge_errors(names, t, vals, measured, shift, which, level):
    """Mean over the gauges `which` of |arrival error| [s], |peak ratio - 1| and the RMS error
    [m] of the surface elevation against the measured table (model time = lab - shift)."""
    mn, mt, mv = read_gauge_table(measured)
    tm = mt - shift
    arr, peak, rms = [], [], []
    for g in which:
        e = vals[:, names.index(g), 0] - level
        m = mv[:, mn.index(g)]
        sel = (tm >= t[0]) & (tm <= t[-1])
        mp = float(m[sel].max())
        ta_m = float(tm[sel][np.argmax(m[sel] > 0.1 * mp)])
        ta = float(t[np.argmax(e > 0.1 * mp)]) if np.any(e > 0.1 * mp) else np.inf
        arr.append(abs(ta - ta_m))
        peak.append(abs(float(e.max()) / mp - 1.0))
        rms.append(float(np.sqrt(np.mean((np.interp(tm[sel], t, e) - m[sel]) ** 2))))
    return float(np.mean(arr)), float(np.mean(peak)), float(np.mean(rms))


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m parsw.studies.devices")
    ap.add_argument("case")
    ap.add_argument("--every", type=int, default=20, help="steps between redistributions")
    ap.add_argument("--measured", help="measured gauge table (NTHMP columns)")
    ap.add_argument("--shift", type=float, default=0.0)
    ap.add_argument("--gauges", default="G6,G9,G16,G22")
    ap.add_argument("--out", default="out/devices")
    ap.add_argument("--set", action="append", default=[], help="section.key=value overrides")
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    base = config.with_overrides(config.load(args.case), args.set + ["output.snapshot_every=0"])
    rows = []
    say = print if comm.rank == 0 else (lambda *a, **k: None)
    say(f"{base.case.name}: {base.numerics.momentum} momentum, dx = {base.particles.spacing} m, "
        f"t = {base.run.t_end} s, {comm.size} rank(s); redistribution every {args.every} steps")
    for shape, redist in VARIANTS:
        case = config.with_overrides(base, [f"numerics.kernel_shape={shape}",
                                            f"redistribution.every={args.every if redist else 0}"])
        Simulation(case, comm=comm.Dup()).run(max_steps=2)        # compile (cached after)
        sim = Simulation(case, comm=comm.Dup())
        gauges = Gauges(case, sim.physics.bed_at if sim.physics.has_bed else None)
        hooks = [lambda s, dt: gauges.sample(s)] if gauges else []
        if gauges:
            gauges.sample(sim, force=True)
        n0 = sim.count()
        comm.Barrier()
        t0 = time.perf_counter()
        sim.run(hooks=hooks)
        wall = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
        parts = sim.gather()
        row = dict(kernel=shape, redistribution=args.every if redist else 0,
                   particles_start=n0, particles_end=sim.count(), steps=sim.step,
                   redistributions=sim.redistribution.count, wall_s=wall,
                   wall_per_step_s=wall / max(sim.step, 1),
                   particle_steps_per_s=sim.particle_steps / max(wall, 1e-300))
        if comm.rank == 0:
            exact, _ = scene_of(case).errors(case, parts, sim.t, sim.physics.bed_at)
            if "l1_depth_over_h0" in exact:
                row["l1_depth_over_h0"] = exact["l1_depth_over_h0"]
            if gauges and args.measured:
                t, vals = gauges.arrays()
                level = case.solitary.depth if case.solitary is not None else 0.0
                a, pk, rms = gauge_errors(gauges.names, t, vals, args.measured, args.shift,
                                          args.gauges.split(","), level)
                row.update(arrival_error_s=a, peak_error=pk, rms_eta_m=rms)
            rows.append(row)
            err = ", ".join(f"{k} {row[k]:.4g}" for k in ("l1_depth_over_h0", "arrival_error_s",
                                                         "peak_error", "rms_eta_m") if k in row)
            say(f"  {shape:8s} redistribution {'every ' + str(args.every) if redist else 'off':9s} "
                f"{n0:7d} -> {row['particles_end']:7d} particles, {sim.step:5d} steps, "
                f"{row['wall_per_step_s']:.4f} s/step, {row['particle_steps_per_s']:.3g} p-steps/s; "
                f"{err}", flush=True)
    if comm.rank == 0:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        with open(out / "devices.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        say(f"table:   {(out / 'devices.csv').resolve()}")
        if _plot(out / "devices.png", rows, base.case.name):
            say(f"picture: {(out / 'devices.png').resolve()}")
    return 0


def _plot(png, rows, title):
    plt = pyplot()
    if plt is None:
        return False
    key = "l1_depth_over_h0" if "l1_depth_over_h0" in rows[0] else "rms_eta_m"
    if key not in rows[0]:
        return False
    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    for r in rows:
        label = f"{r['kernel']}, {'redistributed' if r['redistribution'] else 'no redistribution'}"
        ax.plot(r["wall_per_step_s"], r[key], "o" if r["kernel"] == "circular" else "s",
                mfc="none" if not r["redistribution"] else None, ms=9, label=label)
    ax.set_xlabel("wall time per step [s]")
    ax.set_ylabel("L1 depth / h0 (Ritter)" if key == "l1_depth_over_h0"
                  else "RMS surface error at the gauges [m]")
    ax.set_title(title)
    ax.legend()
    save_png(plt, fig, png)
    return True


if __name__ == "__main__":
    raise SystemExit(main())
