"""Gauges: surface elevation, depth and velocity over time at the points a case lists.

A gauge reads the SPH interpolation of the particles around it (sampling.py): each rank adds
its own particles' share and the shares are summed, so the reading does not depend on which strip
holds the point. A gauge on dry ground reads depth 0 (and surface elevation = bed). Over a bed the
surface elevation is interpolated itself (Shepard), not depth + bed: a kernel spans several
centimetres of bed height on a slope, the surface is smooth."""
from pathlib import Path

import numpy as np

from parsw.io.atomic import atomic_path
from parsw.sampling import interpolate_global

QUANTITIES = ("eta", "depth", "vx", "vy")


class Gauges:
    def __init__(self, case, bed=None, bed_points=None):
        """bed(x, y): the bed at this rank's particles (None: flat); bed_points(x, y): the bed
        at points given alike on every rank (collective: Simulation.bed_points; default bed,
        right on one rank)."""
        self.case = case
        self.names = list(case.gauges)
        pts = np.array([case.gauges[k] for k in self.names], dtype=float).reshape(-1, 2)
        self.px, self.py = pts[:, 0].copy(), pts[:, 1].copy()
        self.bed_fn = bed
        at = bed_points if bed_points is not None else bed
        self.bed = np.zeros(len(self.names)) if bed is None else np.asarray(at(self.px, self.py))
        self.every = case.output.gauge_every
        self.times = []
        self.rows = []            # (n_gauges, 4) per sample
        self.next_t = 0.0

    def __bool__(self):
        return bool(self.names)

    def sample(self, sim, force=False):
        """Collective: record the gauges at sim.t when a sample is due."""
        if not self.names or not (force or sim.t >= self.next_t * (1 - 1e-12) or self.every == 0):
            return
        p = sim.state
        if self.bed_fn is None:
            h, u, v = interpolate_global(self.case, sim.domain.comm, p, self.px, self.py)
            eta = h
        else:       # surface interpolated as a surface: no smearing of the bed into it
            h, u, v, eta = interpolate_global(self.case, sim.domain.comm, p, self.px, self.py,
                                              p.depth + self.bed_fn(p.x, p.y), self.bed)
        self.times.append(float(sim.t))
        self.rows.append(np.column_stack([eta, h, u, v]))
        if self.every > 0:
            while self.next_t <= sim.t * (1 + 1e-12):
                self.next_t += self.every

    def arrays(self):
        """(times (n,), values (n, n_gauges, 4))."""
        if not self.rows:
            return np.zeros(0), np.zeros((0, len(self.names), 4))
        return np.array(self.times), np.stack(self.rows)

    def write(self, out):
        """gauges.csv (time, then eta, depth, vx, vy per gauge) and gauges.h5. Rank 0 only."""
        if not self.names:
            return []
        import h5py
        t, val = self.arrays()
        out = Path(out)
        cols = ["time"] + [f"{g}_{q}" for g in self.names for q in QUANTITIES]
        table = np.column_stack([t] + [val[:, i, k] for i in range(len(self.names))
                                       for k in range(4)]) if t.size else np.zeros((0, len(cols)))
        csv = out / "gauges.csv"
        with atomic_path(csv) as tmp:
            np.savetxt(tmp, table, delimiter=",", header=",".join(cols), comments="", fmt="%.10g")
        h5 = out / "gauges.h5"
        with atomic_path(h5) as tmp:
            with h5py.File(tmp, "w") as f:
                f.create_dataset("time", data=t).attrs["unit"] = "s"
                for i, g in enumerate(self.names):
                    grp = f.create_group(g)
                    grp.attrs["x"] = self.px[i]
                    grp.attrs["y"] = self.py[i]
                    for k, q in enumerate(QUANTITIES):
                        grp.create_dataset(q, data=val[:, i, k]).attrs["unit"] = \
                            "m/s" if q.startswith("v") else "m"
        return [csv, h5]

    def state(self):
        t, val = self.arrays()
        return dict(times=t, values=val, next_t=self.next_t)

    def restore(self, st):
        self.times = [float(v) for v in st["times"]]
        self.rows = [np.asarray(r) for r in st["values"]]
        self.next_t = float(st["next_t"])


def read_gauges_csv(path):
    """(names, times, values (n, n_gauges, 4)) of a gauges.csv."""
    path = Path(path)
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    names = []
    for c in header[1:]:
        g = c.rsplit("_", 1)[0]
        if g not in names:
            names.append(g)
    vals = data[:, 1:].reshape(data.shape[0], len(names), len(QUANTITIES))
    return names, data[:, 0], vals
