"""`parsw workprecision`: run time against error for a case at several resolutions and
configurations (also under mpirun), with a peer's points beside them.

    parsw workprecision CASE.toml --spacing 10 5 2.5 [--config NAME=KEY=VALUE,KEY=VALUE ...]
                        [--peer FILE.csv] [--target ERR ...] [--out DIR]

Every configuration is the case with its overrides (`shipped` is the case as it is, always run
unless --no-shipped); each runs at every spacing, after a short warm-up run that compiles its
kernels (JIT time is not run time). Run time is the time loop's wall time (set-up, JIT and the
error measurement apart; the gauge sampling a run needs is in it). The error is the case's own
measure (`error_of`):

- dam break on a flat bed: L1 of depth over the channel / h0 against Ritter/Stoker (ANUGA's measure);
- column: mean |h - h_ref| / depth over 16 rays out to the reference front, against a fine 1D
  radial finite-volume solution (parsw/radial_reference.py);
- a case with gauges and a `measured` table (conical island): mean over G6, G9, G16, G22 of the RMS
  of eta - level against the record, over [arrival - 2 s, arrival + 8 s] of the measured wave
  (arrival: first rise above 25 % of its peak; the window of ../shared/tools/gauge_metrics.py), and
  the mean |peak / measured peak - 1|;
- solitary wave on a flat bed (1D): the amplitude loss 1 - crest / H at t_end and the celerity
  error of the excess volume's centroid against sqrt(g (h0 + H)).

Writes DIR/workprecision.csv (one row per run: config, spacing, particles, steps, evaluations,
run_s, error and the other measures) and DIR/workprecision.png (log-log run time against error,
peer points as open symbols), and prints for each configuration (and the peer) the time it needs
to reach each --target error, interpolated log-log between its two nearest points.
"""
import argparse
import csv
import math
import time
from pathlib import Path

import numpy as np

from parsw import config
from parsw.checks import beside_case
from parsw.gauges import Gauges
from parsw.io.atomic import atomic_path
from parsw.io.measured import read_gauge_table
from parsw.io.raster import plain
from parsw.parallel.mpi import MPI
from parsw.plot import pyplot, save_png
from parsw.radial_reference import radial_dam_break
from parsw.sampling import interpolate, interpolate_global
from parsw.scenes import scene_of
from parsw.scenes.dam_break import l1 as dam_break_l1
from parsw.simulation import Simulation

GAUGES = ("G6", "G9", "G16", "G22")


def parse_config(text):
    """'NAME=section.key=value,section.key=value' -> (NAME, [overrides])."""
    name, sep, rest = text.partition("=")
    if not sep or not name:
        raise SystemExit(f"--config {text!r}: expected NAME=section.key=value[,section.key=value]")
    sets = [s for s in _split_sets(rest) if s]
    return name, sets


def _split_sets(text):
    """Split on commas outside brackets ('a=[1, 2],b=3' -> ['a=[1, 2]', 'b=3'])."""
    out, depth, cur = [], 0, ""
    for ch in text:
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        if ch == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    out.append(cur.strip())
    return out


def error_kind(case):
    """Which error measure fits the case (see the module docstring), or None: the scene's own
    (scenes/<scene>.error_measure), else the gauges against a measured record."""
    kind = scene_of(case).error_measure(case)
    if kind is None and case.measured.gauges and all(g in case.gauges for g in GAUGES):
        kind = "gauges"
    return kind


ERROR_LABEL = {
    "ritter_l1": "L1 of depth / h0 against Ritter",
    "radial": "mean |h - h_ref| / h0 against the radial reference",
    "gauges": "mean RMS of eta at G6, G9, G16, G22 against the record [m]",
    "solitary": "amplitude loss 1 - crest / H",
}


def gauge_scores(t, eta, tm, em):
    """(RMS, |peak ratio - 1|, arrival error) of one model series against the measured one (same
    clock): arrival where the measured wave first exceeds 25 % of its peak, RMS over
    [arrival - 2 s, arrival + 8 s] of the measured record."""
    peak = float(em.max())
    thr = 0.25 * peak
    k = int(np.argmax(em > thr))
    ta_m = float(tm[k])
    win = (tm >= ta_m - 2.0) & (tm <= ta_m + 8.0) & (tm >= t[0]) & (tm <= t[-1])
    rms = float(np.sqrt(np.mean((np.interp(tm[win], t, eta) - em[win]) ** 2)))
    km = np.flatnonzero(eta > thr)
    ta = float(t[km[0]]) if km.size else math.inf
    return rms, abs(float(eta.max()) / peak - 1.0), abs(ta - ta_m)


class Tracker:
    """What a run needs recorded while it goes, for its error measure (hooks for Simulation.run)."""

    def __init__(self, case, sim, kind):
        self.case, self.kind = case, kind
        self.gauges = None
        self.samples = []
        if kind == "gauges":
            self.gauges = Gauges(case, sim.physics.bed_at if sim.physics.has_bed else None)
            self.gauges.sample(sim, force=True)
        self.next_t = 0.0
        if kind == "solitary":
            self.every = case.run.t_end / 10.0
            self.sample(sim)

    def hooks(self):
        if self.gauges is not None:
            return [lambda s, dt: self.gauges.sample(s)]
        if self.kind == "solitary":
            return [self]
        return []

    def next_stop(self):
        return self.next_t if self.kind == "solitary" else None

    def __call__(self, sim, dt):
        if sim.t >= self.next_t * (1 - 1e-12):
            self.sample(sim)

    def sample(self, sim):
        case = self.case
        xs = np.linspace(*case.domain.x, 8001)
        h, _, _ = interpolate_global(case, sim.domain.comm, sim.state, xs, 0 * xs)
        e = np.maximum(h - case.solitary.depth, 0.0)
        i = int(np.clip(np.argmax(h), 1, xs.size - 2))
        a, b, c = h[i - 1], h[i], h[i + 1]
        den = a - 2 * b + c
        crest = b - 0.125 * (a - c) ** 2 / den if den < 0 else b
        self.samples.append((sim.t, float(np.sum(xs * e) / max(np.sum(e), 1e-300)),
                             float(crest - case.solitary.depth)))
        while self.next_t <= sim.t * (1 + 1e-12):
            self.next_t += self.every

    def errors(self, sim):
        """Collective: dict with 'error' (the plotted measure) and the others, on rank 0."""
        case = self.case
        if self.kind == "gauges":
            return self._gauge_errors()
        if self.kind == "solitary":
            s = np.array(self.samples)
            sol = case.solitary
            c = math.sqrt(case.numerics.gravity * (sol.depth + sol.height))
            cel = float(np.polyfit(s[:, 0], s[:, 1], 1)[0]) if len(s) > 1 else float("nan")
            loss = 1.0 - s[-1, 2] / sol.height
            return dict(error=abs(loss), amplitude_loss=loss, celerity_error=cel / c - 1.0)
        parts = sim.gather()
        if sim.domain.rank != 0:
            return None
        if self.kind == "ritter_l1":
            l1h, l1u, _ = dam_break_l1(case, parts, sim.t)
            return dict(error=l1h, l1_velocity_over_c0=l1u)
        if self.kind == "radial":
            return dict(error=radial_error(case, parts, sim.t))
        return dict(error=float("nan"))

    def _gauge_errors(self):
        g = self.gauges
        m = self.case.measured
        if m.gauges is None:
            return dict(error=float("nan"))
        t, vals = g.arrays()
        path = beside_case(self.case.path, m.gauges)
        names, tm, mv = read_gauge_table(path)
        tm = tm - m.shift
        level = self.case.solitary.depth if self.case.solitary is not None else 0.0
        rms, peak, arr = [], [], []
        for name in GAUGES:
            r, p, a = gauge_scores(t, vals[:, g.names.index(name), 0] - level, tm,
                                   mv[:, names.index(name)])
            rms.append(r)
            peak.append(p)
            arr.append(a)
        return dict(error=float(np.mean(rms)), peak_error=float(np.mean(peak)),
                    arrival_error_s=float(np.mean(arr)))


def radial_error(case, parts, t):
    """Mean over radii (out to the reference front) of |mean over 16 rays of h - h_ref| / depth."""
    col = case.column
    cx, cy = col.center
    r_max = min(case.domain.x[1] - cx, cx - case.domain.x[0], case.domain.y[1] - cy,
                cy - case.domain.y[0])
    rr, hr, _ = radial_dam_break(col.radius, col.depth, r_max, t, n=4000,
                                 g=case.numerics.gravity)
    front = rr[np.flatnonzero(hr > 1e-3 * col.depth).max()]
    rs = np.linspace(0.0, front, 129)
    rays = []
    for k in range(16):
        a = -np.pi + (k + 0.5) * 2 * np.pi / 16
        rays.append(interpolate(case, parts, cx + rs * np.cos(a), cy + rs * np.sin(a))[0])
    return float(np.mean(np.abs(np.mean(rays, axis=0) - np.interp(rs, rr, hr))) / col.depth)


def time_to_error(points, target):
    """Run time at `target` error, log-log between the two points whose errors are nearest it
    (extrapolated beyond them); nan with fewer than two points. points: [(error, time)]."""
    pts = sorted((e, w) for e, w in points if e > 0 and w > 0 and math.isfinite(e))
    if len(pts) < 2:
        return float("nan")
    le = np.log([p[0] for p in pts])
    lw = np.log([p[1] for p in pts])
    k = np.argsort(np.abs(le - math.log(target)), kind="stable")[:2]
    if le[k[1]] == le[k[0]]:
        return float(math.exp(lw[k[0]]))
    slope = (lw[k[1]] - lw[k[0]]) / (le[k[1]] - le[k[0]])
    return float(math.exp(lw[k[0]] + slope * (math.log(target) - le[k[0]])))


def read_peer(path):
    """Peer points: CSV with columns name, spacing, elements, run_s, error (lines starting with
    '#' are provenance). Returns (name, rows)."""
    rows = []
    with open(path) as f:
        lines = [ln for ln in f if ln.strip() and not ln.lstrip().startswith("#")]
    for r in csv.DictReader(lines):
        rows.append(dict(config=r["name"], spacing=float(r["spacing"]),
                         particles=int(float(r["elements"])), run_s=float(r["run_s"]),
                         error=float(r["error"])))
    return rows


def run_one(case, comm, kind):
    """Warm-up (compile), then the timed run. Returns the row (on rank 0; None elsewhere)."""
    Simulation(case, comm=comm.Dup()).run(max_steps=2)
    sim = Simulation(case, comm=comm.Dup())
    tr = Tracker(case, sim, kind)
    n0 = sim.count()
    comm.Barrier()
    t0 = time.perf_counter()
    sim.run(hooks=tr.hooks())
    wall = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    err = tr.errors(sim)
    evals = comm.allreduce(sim.physics.stats["evaluations"], op=MPI.MAX)
    if comm.rank != 0:
        return None
    row = dict(spacing=case.particles.spacing, particles=n0, steps=sim.step, evaluations=evals,
               run_s=wall, us_per_particle_evaluation=1e6 * wall * comm.size
               / max(sim.particle_steps * evals / max(sim.step, 1), 1))
    row.update(err)
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(prog="parsw workprecision", description=__doc__.split("\n\n")[0])
    ap.add_argument("case")
    ap.add_argument("--spacing", type=float, nargs="+", required=True)
    ap.add_argument("--config", action="append", default=[],
                    help="NAME=section.key=value[,section.key=value]: a configuration (repeat)")
    ap.add_argument("--no-shipped", action="store_true", help="do not run the case as it is")
    ap.add_argument("--peer", help="peer points (CSV: name, spacing, elements, run_s, error)")
    ap.add_argument("--target", type=float, nargs="*", default=[],
                    help="errors at which to report the time each configuration needs")
    ap.add_argument("--set", action="append", default=[], help="overrides for every configuration")
    ap.add_argument("--out", default=None, help="output folder (default out/workprecision_NAME)")
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    say = print if comm.rank == 0 else (lambda *a, **k: None)
    try:
        base = config.with_overrides(config.load(args.case), args.set
                                     + ["output.snapshot_every=0", "output.checkpoint_every=0"])
    except config.CaseError as e:
        say(f"parsw workprecision: {e}")
        return 2
    kind = error_kind(base)
    if kind is None:
        say(f"parsw workprecision: {args.case}: no error measure for this case (expected a dam "
            "break or column on a flat bed, a case with G6/G9/G16/G22 and [measured], or a 1D "
            "solitary wave)")
        return 2
    configs = ([] if args.no_shipped else [("shipped", [])]) + [parse_config(c) for c in args.config]
    cases = {}
    for name, sets in configs:
        try:
            cases[name] = config.with_overrides(base, sets)
        except config.CaseError as e:
            say(f"parsw workprecision: --config {name}: {e}")
            return 2
    out = Path(args.out or f"out/workprecision_{base.case.name}")
    say(f"{base.case.name}: {ERROR_LABEL[kind]}; {comm.size} rank(s); spacings "
        f"{' '.join(f'{s:g}' for s in args.spacing)}")
    rows = []
    for name, sets in configs:
        for dx in args.spacing:
            # plain: a plain number, also for a numpy scalar
            c = config.with_overrides(cases[name], [f"particles.spacing={plain(dx)}"])
            row = run_one(c, comm, kind)
            if row is not None:
                row = dict(config=name, **row)
                rows.append(row)
                extra = ", ".join(f"{k} {row[k]:.4g}" for k in row
                                  if k not in ("config", "spacing", "particles", "steps",
                                               "evaluations", "run_s", "error",
                                               "us_per_particle_evaluation"))
                say(f"  {name:12s} dx {dx:<8g} {row['particles']:8d} particles {row['steps']:6d} "
                    f"steps {row['run_s']:9.3f} s  error {row['error']:.4g}"
                    f"  ({row['us_per_particle_evaluation']:.2f} us/particle/evaluation"
                    f"{'; ' + extra if extra else ''})", flush=True)
    if comm.rank != 0:
        return 0
    peer = read_peer(args.peer) if args.peer else []
    out.mkdir(parents=True, exist_ok=True)
    keys = []
    for r in rows + peer:
        keys += [k for k in r if k not in keys]
    with atomic_path(out / "workprecision.csv") as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow(r)
        for r in peer:
            w.writerow(dict(r, config=f"peer:{r['config']}"))
    say(f"table:   {(out / 'workprecision.csv').resolve()}")
    names = [n for n, _ in configs] + sorted({r["config"] for r in peer})
    everything = rows + peer
    for target in args.target:
        times = {n: time_to_error([(r["error"], r["run_s"]) for r in everything
                                   if r["config"] == n], target) for n in names}
        ref = min((times[n] for n in names if n in {r['config'] for r in peer}),
                  default=float("nan"))
        txt = ", ".join(f"{n} {times[n]:.3g} s" + (f" ({times[n] / ref:.2f}x peer)"
                                                   if math.isfinite(ref) and n not in
                                                   {r['config'] for r in peer} else "")
                        for n in names)
        say(f"time to error {target:g}: {txt}")
    if _plot(out / "workprecision.png", rows, peer, base.case.name, ERROR_LABEL[kind]):
        say(f"picture: {(out / 'workprecision.png').resolve()}")
    return 0


def _plot(png, rows, peer, title, ylabel):
    plt = pyplot()
    if plt is None:
        return False
    fig, ax = plt.subplots(figsize=(6.5, 4.8), constrained_layout=True)
    for group, style in ((rows, dict(marker="o")), (peer, dict(marker="s", mfc="none", ls="--"))):
        for name in dict.fromkeys(r["config"] for r in group):
            pts = sorted((r["run_s"], r["error"]) for r in group if r["config"] == name)
            ax.loglog([p[0] for p in pts], [p[1] for p in pts], label=name, **style)
    ax.set_xlabel("run time [s] (time loop, JIT and set-up apart)")
    ax.set_ylabel(ylabel)
    ax.set_title(f"{title}: work-precision")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    save_png(plt, fig, png)
    return True


if __name__ == "__main__":
    raise SystemExit(main())
