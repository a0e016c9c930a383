"""Stopping a run early and cleanly: SIGTERM (what SLURM sends before a job's time limit) and
SIGINT (Ctrl-C), or the run's own wall-time limit (`run.wall_limit`). The first signal only asks:
the run finishes its step, every rank agrees at the step's end (one reduction), and `parsw run`
writes a checkpoint (`output.checkpoint_on_signal`) and exits (128 + the signal's number; 4 for
the wall limit). A second signal stops at once, removing the temporary files being written."""
import os
import signal
import sys
import time

from parsw.io.atomic import remove_temporaries
from parsw.parallel.mpi import MPI


class StopRun(Exception):
    """Every rank stops after this step; `code` is the exit status, `reason` says why."""

    def __init__(self, reason, code):
        super().__init__(reason)
        self.reason, self.code = reason, code


class StopRequests:
    """Signal handlers and the wall limit of one run; used as a Simulation hook, it raises StopRun
    on every rank at the end of the step in which any rank was asked to stop."""

    SIGNALS = (signal.SIGTERM, signal.SIGINT)

    def __init__(self, comm, wall_limit=None, start=None):
        self.comm = comm
        self.wall_limit = wall_limit
        self.start = time.perf_counter() if start is None else start
        self.signum = 0
        self.previous = {}

    def __enter__(self):
        for s in self.SIGNALS:
            try:
                self.previous[s] = signal.signal(s, self._handle)
            except ValueError:           # not the main thread: no handlers
                pass
        return self

    def __exit__(self, *exc):
        for s, h in self.previous.items():
            signal.signal(s, h)
        return False

    def _handle(self, signum, frame):
        if self.signum:                  # the second signal: stop now
            remove_temporaries()
            print(f"parsw: {signal.Signals(signum).name} again: stopped at once", file=sys.stderr,
                  flush=True)
            os._exit(128 + signum)
        self.signum = signum

    def __call__(self, sim, dt):
        """Collective: raise StopRun on every rank if any rank got a signal or the wall limit
        is reached."""
        over = self.wall_limit is not None and time.perf_counter() - self.start > self.wall_limit
        code = 128 + self.signum if self.signum else (4 if over else 0)
        code = self.comm.allreduce(code, op=MPI.MAX)
        if code:
            reason = (f"{signal.Signals(code - 128).name} received" if code > 128
                      else f"the wall limit of {self.wall_limit:g} s was reached")
            raise StopRun(reason, code)
