"""Progress reports on rank 0: simulated time, step, dt, particles, wall time and ETA (from the
simulated time per wall time after the first step, so that set-up and JIT compilation do not
count as progress).

In a terminal a live bar is redrawn in place; in a log or CI, plain lines. Either way at most one
report every `every` seconds of wall time (plus one at the end), never once per step. The
particle count is a collective sum, taken only when a report is due (every rank agrees on when,
by rank 0's clock)."""
import os
import sys
import time


def _live(stream):
    """A live bar only in a terminal. Under mpirun the ranks get a pty even when mpirun's own
    output goes to a file, so PARSW_PROGRESS (live/plain, set by launch/run from its own stdout)
    decides first; CI always gets plain lines."""
    forced = os.environ.get("PARSW_PROGRESS", "").lower()
    if forced in ("live", "plain"):
        return forced == "live"
    if os.environ.get("CI"):
        return False
    return stream.isatty()


class Progress:
    def __init__(self, t_end, every=5.0, stream=None, live=None):
        self.t_end = t_end
        self.every = every
        self.stream = sys.stdout if stream is None else stream
        self.live = _live(self.stream) if live is None else live
        self.start = time.perf_counter()
        self.last = self.start
        self.t0 = None
        self.first = None          # (wall, simulated time) at the end of the first step: the
                                   # ETA comes from the rate after it (set-up and JIT apart)

    def __call__(self, sim, dt):
        self.dt = dt
        if self.t0 is None:
            self.t0 = sim.t - dt
        now = time.perf_counter()
        if self.first is None:
            self.first = (now, sim.t)
        due = now - self.last >= self.every
        due = sim.domain.comm.bcast(due, root=0) if sim.domain.size > 1 else due
        if due:
            self.last = now
            self.report(sim, dt, now)

    def report(self, sim, dt, now=None, final=False):
        n = sim.count()
        # the last line carries the volume ledger where water went in or out (collective)
        sides = getattr(getattr(sim.domain, "boundaries", None), "buffers", None)
        led = sim.volume_ledger() if final and sides else None
        if sim.domain.rank != 0:
            return
        now = time.perf_counter() if now is None else now
        wall = now - self.start
        left = self.t_end - sim.t
        if self.first is not None and sim.t > self.first[1]:
            eta = (now - self.first[0]) * left / (sim.t - self.first[1])
        else:
            eta = float("nan")             # not known before a step after the first
        text = (f"t = {sim.t:9.3f} / {self.t_end:g} s  step {sim.step:7d}  dt = {dt:.3e} s  "
                f"{n} particles  wall {wall:7.1f} s  ETA " + (f"{eta:7.1f} s" if eta == eta else "    ..."))
        if led is not None:
            text += (f"  volume in {led['inflow']:.4g} out {led['outflow']:.4g} stored "
                     f"{led['stored']:.4g} (balance {led['balance']:.1e})")
        if self.live:
            frac = min(max(sim.t / self.t_end, 0.0), 1.0)
            bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
            self.stream.write(f"\r[{bar}] {100 * frac:5.1f}%  {text}" + ("\n" if final else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self, sim):
        """The last report (ends the live bar's line)."""
        self.report(sim, getattr(self, "dt", 0.0), final=True)
