"""Scaling study: a case at several rank counts, fixed size (strong) and fixed size per rank (weak).

    python -m parsw.studies.scaling CASE [--ranks 1,2,4] [--steps 20] [--mode strong|weak|both]
                                 [--out DIR] [--mpirun "mpirun"] [--set section.key=value ...]

Each point is one `mpirun -n P python -m parsw run CASE --quiet` with the step limit set, so the
runs are real runs of the case (output files included unless switched off with --set). Weak runs
shrink the particle spacing by P^(-1/dim), so particles per rank stay about the same. The run's
own run.json gives the wall time of the time loop (setup and JIT compilation apart; a warm-up run
fills Numba's cache first). Writes DIR/scaling.csv and DIR/scaling.png (speed-up and efficiency).
Memory columns, from run.json: peak_rss_mb_max (the largest rank's peak resident memory over
the whole run, set-up and output included), start_rss_mb_max (its peak before the set-up: the
interpreter and libraries), data_mb_max (the difference: what the case costs that rank),
owned_max (the largest rank's particles) and ghosts_per_owned (halo copies per owned particle)."""
import argparse
import csv
import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

from parsw import config
from parsw.io.raster import plain
from parsw.plot import pyplot


def _run(mpirun, ranks, case, out, sets, steps):
    cmd = shlex.split(mpirun) + ["-n", str(ranks), sys.executable, "-m", "parsw", "run", str(case),
                                 "--out", str(out), "--quiet", "--set", f"run.max_steps={steps}"]
    for s in sets:
        cmd += ["--set", s]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"scaling: {' '.join(cmd)} failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return json.loads((Path(out) / "run.json").read_text())


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m parsw.studies.scaling", description=__doc__.split("\n")[0])
    ap.add_argument("case")
    ap.add_argument("--ranks", default=None, help="comma-separated rank counts (default 1..cores, powers of 2)")
    ap.add_argument("--steps", type=int, default=20, help="RK4 steps per run")
    ap.add_argument("--mode", choices=["strong", "weak", "both"], default="both")
    ap.add_argument("--out", default=None, help="output folder (default out/scaling_<case>)")
    ap.add_argument("--mpirun", default=os.environ.get("PARSW_MPIRUN", "mpirun"),
                    help="launcher command (e.g. 'srun' on a SLURM cluster)")
    ap.add_argument("--set", action="append", default=[], help="section.key=value overrides")
    args = ap.parse_args(argv)
    case = config.with_overrides(config.load(args.case), args.set)   # bad input stops here
    if args.ranks:
        ranks = [int(r) for r in args.ranks.split(",")]
    else:
        cores = os.cpu_count() or 1
        ranks = [r for r in (1, 2, 4, 8, 16, 32, 64, 128) if r <= cores] or [1]
    out = Path(args.out or f"out/scaling_{case.case.name}")
    out.mkdir(parents=True, exist_ok=True)
    sets = list(args.set)
    _run(args.mpirun, 1, args.case, out / "warmup", sets + ["run.max_steps=1"], 1)    # JIT cache
    rows = []
    modes = ["strong", "weak"] if args.mode == "both" else [args.mode]
    for mode in modes:
        base = None
        for p in ranks:
            extra = list(sets)
            if mode == "weak":
                extra.append("particles.spacing="      # plain: also for a numpy scalar
                             + plain(case.particles.spacing * p ** (-1.0 / case.case.dim)))
            s = _run(args.mpirun, p, args.case, out / f"{mode}_{p}", extra, args.steps)
            t = s["wall_per_step_s"]
            if base is None:
                base = (p, t, s["particles"])
            p0, t0, n0 = base
            if mode == "strong":
                speedup = t0 / t * 1.0
                eff = speedup * p0 / p
            else:          # work grows with p: speed-up in throughput, efficiency t0 / t
                speedup = (s["particles"] / t) / (n0 / t0)
                eff = t0 / t * (s["particles"] / p) / (n0 / p0)
            mem = {k: s.get(k, float("nan")) for k in
                   ("peak_rss_mb_max", "start_rss_mb_max", "owned_max", "ghosts_per_owned")}
            mem["data_mb_max"] = mem["peak_rss_mb_max"] - mem["start_rss_mb_max"]
            rows.append(dict(mode=mode, ranks=p, particles=s["particles"], steps=s["steps"],
                             wall_per_step_s=t, particle_steps_per_s=s["particle_steps_per_s"],
                             speedup=speedup, efficiency=eff, **mem))
            print(f"{mode:6s} {p:4d} ranks {s['particles']:9d} particles  {t:9.4f} s/step  "
                  f"{s['particle_steps_per_s']:10.3g} particle-steps/s  speed-up {speedup:6.2f}  "
                  f"efficiency {eff:6.1%}  peak RSS {mem['peak_rss_mb_max']:7.1f} MB "
                  f"(data {mem['data_mb_max']:7.1f} MB, {mem['owned_max']} owned)  ghosts/owned "
                  f"{mem['ghosts_per_owned']:.3f}", flush=True)
    with open(out / "scaling.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    png = plot_scaling(out / "scaling.png", rows, case.case.name)
    print(f"table:   {(out / 'scaling.csv').resolve()}")
    print(f"picture: {png.resolve()}" if png else "picture: none (matplotlib is not installed)")
    return 0


def plot_scaling(png, rows, name):
    plt = pyplot()
    if plt is None:
        return None
    fig, ax = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for mode, style in (("strong", "o-"), ("weak", "s--")):
        r = [row for row in rows if row["mode"] == mode]
        if not r:
            continue
        p = [row["ranks"] for row in r]
        ax[0].plot(p, [row["speedup"] for row in r], style, label=f"{mode}")
        ax[1].plot(p, [100 * row["efficiency"] for row in r], style, label=f"{mode}")
    allp = sorted({row["ranks"] for row in rows})
    ax[0].plot(allp, [q / allp[0] for q in allp], "k:", lw=1, label="ideal")
    ax[0].set_xlabel("ranks")
    ax[0].set_ylabel("speed-up (throughput vs fewest ranks)")
    ax[1].set_xlabel("ranks")
    ax[1].set_ylabel("parallel efficiency [%]")
    ax[1].set_ylim(0, 110)
    for a in ax:
        a.legend()
        a.grid(alpha=0.3)
    fig.suptitle(f"parsw scaling: {name}")
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return Path(png)


if __name__ == "__main__":
    raise SystemExit(main())
