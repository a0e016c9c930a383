"""The per-step cost model of the strip decomposition (docs/scaling.md), fitted to runs here, and
its prediction for cluster sizes.

    python -m parsw.studies.cost_model [CASE] [--steps 10] [--set section.key=value ...]
        [--latency 2e-6] [--bandwidth 10e9] [--mpirun mpirun]

Runs CASE (default cases/dambreak_2d.toml at spacing 0.5 m, 200,000 particles) at 1 and 2 ranks (`mpirun -n P python
-m parsw.studies.cost_model --measure ...`), each counting, per step, the neighbour exchanges
(rounds, messages, bytes) and the global reductions through a counting communicator, the ghosts
per owned particle and the peak memory; at 2 ranks it also times a ping-pong (latency, bandwidth)
and an Allreduce here. The model, per step and rank:

    T(P) = t_p (N/P) (1 + gamma g(P))  +  X (alpha + b(P) / beta)  +  R alpha_r ceil(log2 P)
    M(P) = M_0 + m_p (N/P) (1 + g(P))

t_p: wall time per particle-step at 1 rank; g(P): ghosts per owned particle; gamma: what a ghost
costs relative to an owned particle (1: an upper bound; the 2-rank fit is printed); X exchange
rounds per step; b(P) the bytes a rank sends to one neighbour per round; alpha, beta the network's
latency and bandwidth; R reductions per step at alpha_r = alpha per tree level; M_0 the memory of
a rank without particles (interpreter, libraries, compiled kernels), m_p the bytes per particle
(both from the peaks at 1 and 2 ranks). For a square domain of N particles cut into P strips along
x, each strip is sqrt(N)/P columns wide and its ghost layer k columns deep on each side (k from the
2-rank run), so g(P) = 2 k P / sqrt(N) and strips stop working at P_max = sqrt(N) / k. The
prediction uses --latency and --bandwidth (a cluster's network, default 2 us and 10 GB/s); the fit
at 2 ranks uses the ping-pong measured here."""
import argparse
import json
import math
import os
import shlex
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

from parsw import config
from parsw.lattice import axes

DEFAULT_SETS = ["particles.spacing=0.5", "output.snapshot_every=0", "output.checkpoint_every=0",
                "redistribution.every=0"]
P2P = ("Isend", "Irecv", "Send", "Recv")
COLLECTIVE = ("allreduce", "Allreduce", "allgather", "Allgather", "bcast", "Bcast", "alltoall",
              "exscan", "Barrier", "gather")


class CountingComm:
    """A communicator that counts what parsw asks of it (sends, their bytes, collectives) and
    passes every call on."""

    def __init__(self, comm, counts=None):
        self._comm = comm
        self.counts = Counter() if counts is None else counts

    def Dup(self):
        return CountingComm(self._comm.Dup(), self.counts)

    def __getattr__(self, name):
        attr = getattr(self._comm, name)
        if name not in P2P and name not in COLLECTIVE:
            return attr
        counts = self.counts

        def counted(*args, **kwargs):
            counts[name] += 1
            if name == "Isend" and args:
                counts["bytes_sent"] += int(getattr(args[0], "nbytes", 0))
            return attr(*args, **kwargs)
        return counted


def _network(comm, repeats=200):
    """(latency [s] of an 8-byte message one way, bandwidth [B/s] of 4 MB messages, Allreduce of
    one double [s]) between ranks 0 and 1."""
    rank = comm.Get_rank()
    out = {}
    for size, key in ((1, "latency_s"), (1 << 19, "bandwidth")):
        buf = np.zeros(size)
        n = repeats if size == 1 else 20
        comm.Barrier()
        t0 = time.perf_counter()
        for _ in range(n):
            if rank == 0:
                comm.Send(buf, dest=1)
                comm.Recv(buf, source=1)
            elif rank == 1:
                comm.Recv(buf, source=0)
                comm.Send(buf, dest=0)
        one_way = (time.perf_counter() - t0) / (2 * n)
        out[key] = one_way if size == 1 else buf.nbytes / max(one_way - out["latency_s"], 1e-12)
    x, y = np.ones(1), np.empty(1)
    from parsw.parallel.mpi import MPI      # lazy: the driver (main) launches mpirun, starts no MPI
    comm.Barrier()
    t0 = time.perf_counter()
    for _ in range(repeats):
        comm.Allreduce(x, y, op=MPI.SUM)
    out["allreduce_s"] = (time.perf_counter() - t0) / repeats
    return out


def measure(case_path, sets, steps, out):
    """One rank count (under mpirun): the counts per step and the times, as JSON in `out`."""
    # lazy: the driver (main) launches mpirun and starts no MPI itself; only --measure does
    from parsw.parallel.mpi import MPI
    from parsw.simulation import Simulation, peak_rss_mb
    world = MPI.COMM_WORLD
    rss0 = peak_rss_mb()
    case = config.with_overrides(config.load(case_path), sets)
    counting = CountingComm(world.Dup())
    sim = Simulation(case, comm=counting)
    sim.run(max_steps=sim.step + 1)                   # compiled and warm
    counting.counts.clear()
    t0 = time.perf_counter()
    sim.run(max_steps=sim.step + steps)
    wall = world.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    counts = world.gather(dict(counting.counts), root=0)
    mem = sim.memory(rss0)
    halo = world.gather(int(sim.physics.stats["halo"]), root=0)
    net = _network(world) if world.Get_size() >= 2 else {}
    n = sim.count()
    if world.Get_rank() == 0:
        per = {k: sum(c.get(k, 0) for c in counts) / len(counts) / steps
               for k in set().union(*counts)}
        rec = dict(ranks=world.Get_size(), particles=n, steps=steps,
                   wall_per_step_s=wall / steps, rows=int(axes(case)[1].size),
                   halo_mean=sum(halo) / len(halo), per_step_per_rank=per, network=net,
                   peak_rss_mb=peak_rss_mb(), **mem, rss_start_mb=rss0)
        Path(out).write_text(json.dumps(rec))


def _run(mpirun, ranks, case, sets, steps):
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "m.json"
        cmd = shlex.split(mpirun) + ["-n", str(ranks), sys.executable, "-m",
                                     "parsw.studies.cost_model", "--measure", str(out),
                                     "--steps", str(steps), str(case)]
        for s in sets:
            cmd += ["--set", s]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise SystemExit(f"cost_model: {' '.join(cmd)} failed ({r.returncode}):\n{r.stderr[-2000:]}")
        return json.loads(out.read_text())


def fit(m1, m2):
    """The model's constants from the 1- and 2-rank measurements."""
    n = m1["particles"]
    t_p = m1["wall_per_step_s"] / n
    c2 = m2["per_step_per_rank"]
    rounds = c2.get("Isend", 0.0)                     # one neighbour at 2 ranks: a send a round
    bytes_round = c2.get("bytes_sent", 0.0) / max(rounds, 1e-300)
    reductions = sum(c2.get(k, 0.0) for k in ("allreduce", "Allreduce", "allgather", "bcast",
                                              "Bcast", "exscan", "Barrier", "gather", "alltoall"))
    k = m2["halo_mean"] / max(m2["rows"], 1)          # ghost columns per strip edge
    g2 = m2["ghosts_per_owned"]
    net = m2["network"]
    comm2 = rounds * (net["latency_s"] + bytes_round / net["bandwidth"]) + \
        reductions * net["allreduce_s"]
    work2 = m2["wall_per_step_s"] - comm2
    gamma_fit = ((work2 / (t_p * n / 2)) - 1.0) / g2 if g2 > 0 else float("nan")
    d1 = m1["peak_rss_mb_max"] - m1["start_rss_mb_max"]
    d2 = m2["peak_rss_mb_max"] - m2["start_rss_mb_max"]
    m_p = (d1 - d2) * 1e6 / (n - m2["owned_max"])     # bytes per particle
    m0 = m1["start_rss_mb_max"] + d1 - m_p * n / 1e6    # MB without particles
    bytes_ghost = bytes_round * rounds / max(m2["halo_mean"], 1e-300)   # per ghost per step
    return dict(t_p=t_p, rounds=rounds, bytes_round=bytes_round, bytes_ghost_step=bytes_ghost,
                reductions=reductions, k=k, gamma_fit=gamma_fit, m_p=m_p, m0_mb=m0,
                predicted_2=t_p * n / 2 * (1 + g2) + comm2, measured_2=m2["wall_per_step_s"],
                comm_2=comm2, network_here=net)


def predict(f, n, p, latency, bandwidth, gamma=1.0):
    """(efficiency, seconds per step, memory per rank [MB], ghosts per owned) of N particles in a
    square cut into P strips; None when the strips are narrower than the ghost layer."""
    side = math.sqrt(n)
    if side / p < f["k"]:
        return None
    g = 0.0 if p == 1 else 2.0 * f["k"] * p / side
    work = f["t_p"] * n / p * (1 + gamma * g)
    per_round = f["bytes_ghost_step"] / max(f["rounds"], 1e-300) * f["k"] * side  # one edge
    comm = 0.0 if p == 1 else (f["rounds"] * 2 * (latency + per_round / bandwidth)
                               + f["reductions"] * latency * math.ceil(math.log2(p)))
    t = work + comm
    eff = f["t_p"] * n / (p * t)
    mem = f["m0_mb"] + f["m_p"] * n / p * (1 + g) / 1e6
    return eff, t, mem, g


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m parsw.studies.cost_model",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("case", nargs="?", default=str(Path(__file__).resolve().parents[2]
                                                   / "cases" / "dambreak_2d.toml"))
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--set", action="append", default=None,
                    help="section.key=value (default: " + " ".join(DEFAULT_SETS) + ")")
    ap.add_argument("--latency", type=float, default=2e-6, help="network latency for the "
                    "prediction [s]")
    ap.add_argument("--bandwidth", type=float, default=10e9, help="network bandwidth [B/s]")
    ap.add_argument("--mpirun", default=os.environ.get("PARSW_MPIRUN", "mpirun"))
    ap.add_argument("--measure", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    sets = DEFAULT_SETS if args.set is None else args.set
    if args.measure:
        measure(args.case, sets, args.steps, args.measure)
        return 0
    m1 = _run(args.mpirun, 1, args.case, sets, args.steps)
    m2 = _run(args.mpirun, 2, args.case, sets, args.steps)
    f = fit(m1, m2)
    net = f["network_here"]
    print(f"measured here: {m1['particles']} particles; 1 rank {m1['wall_per_step_s']:.4f} s/step "
          f"(t_p = {f['t_p'] * 1e6:.3f} us per particle-step), 2 ranks "
          f"{m2['wall_per_step_s']:.4f} s/step (model {f['predicted_2']:.4f}, of which "
          f"communication {f['comm_2'] * 1e3:.3f} ms)")
    print(f"per step and rank: {f['rounds']:.1f} exchange rounds of {f['bytes_round'] / 1e3:.1f} kB "
          f"({f['bytes_ghost_step']:.0f} B per ghost), {f['reductions']:.1f} reductions; ghost "
          f"layer k = {f['k']:.2f} columns; gamma fitted {f['gamma_fit']:.2f} (used: 1)")
    print(f"network here: latency {net['latency_s'] * 1e6:.2f} us, bandwidth "
          f"{net['bandwidth'] / 1e9:.2f} GB/s, Allreduce {net['allreduce_s'] * 1e6:.2f} us")
    print(f"memory: M_0 = {f['m0_mb']:.0f} MB per rank, m_p = {f['m_p']:.0f} B per particle")
    print(f"\nprediction (square domain, strips along x, latency {args.latency * 1e6:g} us, "
          f"bandwidth {args.bandwidth / 1e9:g} GB/s):")
    print("| particles | ranks | efficiency | s/step | memory/rank MB | ghosts/owned |")
    print("|---|---|---|---|---|---|")
    for n in (1e7, 1e8):
        for p in (64, 256, 1024):
            r = predict(f, n, p, args.latency, args.bandwidth)
            if r is None:
                print(f"| {n:.0e} | {p} | strips narrower than the ghost layer "
                      f"(P_max = {math.sqrt(n) / f['k']:.0f}) | | | |")
            else:
                eff, t, mem, g = r
                print(f"| {n:.0e} | {p} | {eff:.0%} | {t:.3g} | {mem:.0f} | {g:.1%} |")
    for n in (1e7, 1e8):
        print(f"largest rank count for {n:.0e} particles in a square: P_max = sqrt(N)/k = "
              f"{math.sqrt(n) / f['k']:.0f}")
    print(json.dumps({k: v for k, v in f.items() if k != "network_here"}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
