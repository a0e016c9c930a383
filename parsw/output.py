"""What a run writes while it runs: snapshots, checkpoints, gauges, cross sections and the flood
map, on the schedule of the case's [output] section. A run-loop hook (Simulation.run): called
after every step, and asking for steps that end exactly at snapshot and checkpoint times."""
import time
from pathlib import Path

import h5py
import numpy as np

from parsw.floodmap import FloodMap
from parsw.gauges import Gauges
from parsw.io.checkpoint import write_checkpoint
from parsw.io.snapshots import Snapshots
from parsw.sections import Sections

TOL = 1e-9


class Output:
    def __init__(self, case, out, comm, case_text, parallel=None, bed=None, bed_points=None,
                 edges=None, axis=0):
        """bed: callable b(x, y) at this rank's particles (None: flat, b = 0), for surface
        elevations; bed_points: the collective one at points given alike on every rank
        (Simulation.bed_points, for the gauges); edges, axis: the strips (the flood map follows
        them)."""
        self.bed = bed
        self.case = case
        self.out = Path(out)
        self.comm = comm
        self.case_text = case_text
        self.parallel = parallel
        o = case.output
        self.snap_every = o.snapshot_every
        self.ckpt_every = o.checkpoint_every
        self.keep = o.checkpoint_keep
        self.snapshots = Snapshots(out, comm, case_text, parallel) if self.snap_every > 0 else None
        self.gauges = Gauges(case, bed, bed_points)
        self.sections = Sections(case)
        self.flood = FloodMap(case, comm, edges, axis=axis) if o.flood_map else None
        self.next_snap = 0.0
        self.next_ckpt = self.ckpt_every
        self.checkpoints = []         # paths written, oldest first (rank 0)
        self.snapshot_count = self.checkpoint_count = 0
        self.snapshot_s = self.checkpoint_s = 0.0     # wall time spent writing them

    # -- the run-loop hook ------------------------------------------------------------------
    def begin(self, sim):
        """At t = 0 (not after a restart): first gauge reading, first snapshot."""
        self._observe(sim)

    def next_stop(self):
        stops = [t for t, on in ((self.next_snap, self.snapshots is not None),
                                 (self.next_ckpt, self.ckpt_every > 0)) if on]
        return min(stops) if stops else None

    def __call__(self, sim, dt):
        self._observe(sim, dt)
        if self.ckpt_every > 0 and sim.t >= self.next_ckpt - TOL * max(1.0, self.next_ckpt):
            while self.next_ckpt <= sim.t + TOL * max(1.0, sim.t):
                self.next_ckpt += self.ckpt_every
            self.checkpoint(sim)

    def _observe(self, sim, dt=0.0):
        if self.flood is not None:
            p = sim.state
            if not np.array_equal(self.flood.edges, sim.domain.edges):   # rebalanced
                self.flood.follow(sim.domain.edges)
            self.flood.update(p, None if self.bed is None else self.bed(p.x, p.y), sim.t, dt,
                              self.comm)
        self.gauges.sample(sim)
        self.sections.update(sim, dt)
        if self.snapshots is not None and sim.t >= self.next_snap - TOL * max(1.0, self.next_snap):
            self._snapshot(sim)
            while self.next_snap <= sim.t + TOL * max(1.0, sim.t):
                self.next_snap += self.snap_every

    def _snapshot(self, sim):
        t0 = time.perf_counter()
        p = sim.state
        self.snapshots.write(sim, None if self.bed is None else self.bed(p.x, p.y))
        self.snapshot_s += time.perf_counter() - t0
        self.snapshot_count += 1

    # -- checkpoints --------------------------------------------------------------------------
    def state(self):
        arrays, blocks = {}, {}
        if self.flood is not None:     # collective: every rank its own columns, complete
            blocks.update({f"flood_{k}": v for k, v in self.flood.state().items()})
        g = self.gauges.state()
        arrays["gauge_times"] = g["times"]
        arrays["gauge_values"] = g["values"]
        arrays["gauge_peaks"] = g["peaks"]
        c = self.sections.state()
        arrays.update(section_times=c["times"], section_values=c["values"],
                      section_volume=c["volume"], section_q_last=c["q_last"])
        sched = dict(next_snap=self.next_snap, next_ckpt=self.next_ckpt,
                     gauge_next=g["next_t"], section_next=c["next_t"],
                     checkpoints=[str(p) for p in self.checkpoints],
                     series=self.snapshots.state() if self.snapshots is not None else [])
        return dict(arrays=arrays, blocks=blocks, schedule=sched)

    def checkpoint(self, sim):
        """Collective: write checkpoints/ckpt_<step>.h5 and drop the oldest beyond `keep`."""
        folder = self.out / "checkpoints"
        if self.comm.Get_rank() == 0:
            folder.mkdir(parents=True, exist_ok=True)
        self.comm.Barrier()
        path = folder / f"ckpt_{sim.step:09d}.h5"
        st = self.state()
        t0 = time.perf_counter()
        write_checkpoint(path, sim, self.case_text, st, self.parallel)
        self.checkpoint_s += time.perf_counter() - t0
        self.checkpoint_count += 1
        self.checkpoints.append(path)
        if self.comm.Get_rank() == 0:
            while len(self.checkpoints) > self.keep:
                old = Path(self.checkpoints.pop(0))
                if old.exists():
                    old.unlink()
        else:
            self.checkpoints = self.checkpoints[-self.keep:]
        return path

    def restore(self, ck):
        """Continue the schedule and the records of a checkpoint (read_checkpoint's dict)."""
        s = ck["schedule"]
        self.next_snap = s["next_snap"]
        self.next_ckpt = s["next_ckpt"]
        mine = (self.out / "checkpoints").resolve()     # prune only this folder's checkpoints
        self.checkpoints = [Path(p) for p in s["checkpoints"]
                            if Path(p).resolve().parent == mine and Path(p).exists()]
        if self.snapshots is not None:
            self.snapshots.restore(s["series"])
        a = ck["output"]
        self.gauges.restore(dict(times=a.get("gauge_times", []), values=a.get("gauge_values", []),
                                 next_t=s["gauge_next"], peaks=a.get("gauge_peaks")))
        self.sections.restore(dict(times=a.get("section_times", []),
                                   values=a.get("section_values", []),
                                   volume=a.get("section_volume", []),
                                   q_last=a.get("section_q_last", []),
                                   next_t=s.get("section_next", 0.0)))
        if self.flood is not None and "flood_max_depth" in ck.get("output_layers", ()):
            with h5py.File(ck["path"], "r") as f:    # each rank reads its own columns of each layer
                def read(name, c0, c1):
                    key = f"output/flood_{name}"
                    return f[key][c0:c1] if key in f else None
                self.flood.restore(read)

    # -- the end of the run -------------------------------------------------------------------
    def finish(self, sim):
        """Collective: the last snapshot (unless one was just written), gauges and flood map.
        Returns the paths written (rank 0)."""
        paths = []
        if self.snapshots is not None and (not self.snapshots.series
                                           or abs(self.snapshots.series[-1][0] - sim.t) > TOL):
            self._snapshot(sim)
        if self.snapshots is not None and self.comm.Get_rank() == 0:
            paths.append(self.out / "snapshots.xdmf")
        flood = self.flood.write(self.out) if self.flood is not None else []  # collective
        if self.comm.Get_rank() == 0:
            paths += (self.gauges.write(self.out) + self.gauges.write_points(self.out)
                      + self.sections.write(self.out) + flood)
        return paths
