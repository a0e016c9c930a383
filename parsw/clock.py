"""Per-phase wall time of a run, on each rank: where a step's time goes.

A PhaseClock books the wall time between its events to the innermost phase open at the time
(exclusive time: a collective inside the depth solve is booked to "collectives", not twice), so
the phases of a step add up to the step's wall time; the time inside a step that no phase holds
is the Python between them ("other", Simulation.run books it). No MPI here: the Domain opens the
"collectives" and "exchange" phases around its own calls.

Phases (the names the solver uses):
  depth        the Newton-Raphson depth kernel       forces       the momentum and renormalisation sweeps
  ghosts       ghost plans: widths, images, gathers  exchange     point-to-point messages (halo, migration)
  collectives  reductions and allgathers (waiting)   integrator   the integrator's own arithmetic
  boundaries   sides, sources and rain after a step  migration    particles to the strips that own them
  redistribution, rebalance, time_step, health, output (the hooks after a step), other
"""
import time
from contextlib import contextmanager


class PhaseClock:
    """Exclusive wall time per named phase (seconds), and how often each was entered."""

    def __init__(self):
        self.totals = {}
        self.calls = {}
        self._stack = []
        self._since = time.perf_counter()

    def _book(self, now):
        if self._stack:
            top = self._stack[-1]
            self.totals[top] = self.totals.get(top, 0.0) + (now - self._since)
        self._since = now

    @contextmanager
    def __call__(self, name):
        """`with clock("depth"): ...`: the time inside, less that of the phases opened inside,
        goes to `name`."""
        self._book(time.perf_counter())
        self._stack.append(name)
        self.calls[name] = self.calls.get(name, 0) + 1
        try:
            yield
        finally:
            self._book(time.perf_counter())
            self._stack.pop()

    def add(self, name, seconds):
        """Book time measured elsewhere (e.g. "other": a step's wall less its phases)."""
        self.totals[name] = self.totals.get(name, 0.0) + float(seconds)

    def total(self):
        return float(sum(self.totals.values()))

    def snapshot(self):
        """A copy of the totals (to difference over a span of steps)."""
        return dict(self.totals)

    def since(self, before):
        """The totals booked since `before` (a snapshot)."""
        return {k: v - before.get(k, 0.0) for k, v in self.totals.items()
                if v - before.get(k, 0.0) > 0.0}
