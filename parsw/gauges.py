"""Gauges: surface elevation, depth and velocity over time at the points a case lists.

A gauge reads the SPH interpolation of the particles around it (sampling.py): each rank adds
its own particles' share and the shares are summed, so the reading does not depend on which strip
holds the point. A gauge on dry ground reads depth 0 (and surface elevation = bed). Over a bed the
surface elevation is interpolated itself (Shepard), not depth + bed: a kernel spans several
centimetres of bed height on a slope, the surface is smooth.

The points' peaks (points.csv, run.json "points") are read at every step, whatever gauge_every
is, so a peak between two samples of the series is not missed: the highest surface elevation,
depth and speed of each gauge over the run and the first time each was reached, over the
readings where the point is wet (its depth above [output] arrival_depth, the flood map's wet
threshold). A point never wet has no peaks (null). Only the particles whose kernel (or its
images at the domain's sides) can reach a point take part in the readings."""
from pathlib import Path

import h5py
import numpy as np

from parsw.io.atomic import atomic_path
from parsw.kernels.anisotropic import inverse_metric
from parsw.sampling import interpolate_global

QUANTITIES = ("eta", "depth", "vx", "vy")
PEAKS = ("stage", "depth", "speed")          # points.csv: peak_<q>, t_peak_<q> for each
POINT_COLUMNS = ("name", "x", "y") + tuple(c for q in PEAKS for c in (f"peak_{q}", f"t_peak_{q}"))
_FIELDS = ("x", "y", "vx", "vy", "volume", "depth", "hsml")
_METRIC = ("mxx", "mxy", "myy")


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
        self.wet_depth = case.output.arrival_depth
        # per gauge: peak stage, its time, peak depth, its time, peak speed, its time (NaN: never
        # wet)
        self.peaks = np.full((len(self.names), 2 * len(PEAKS)), np.nan)

    def __bool__(self):
        return bool(self.names)

    def sample(self, sim, force=False):
        """Collective, after every step: read the gauges at sim.t, raise their peaks, and record
        the reading in the series when a sample is due."""
        if not self.names:
            return
        p = sim.state
        near = self._near(p)
        sub = {k: getattr(p, k)[near] for k in _FIELDS}
        if self.case.numerics.kernel_shape == "elliptic":
            sub.update({k: getattr(p, k)[near] for k in _METRIC})
        if self.bed_fn is None:
            h, u, v = interpolate_global(self.case, sim.domain.comm, sub, self.px, self.py)
            eta = h
        else:       # surface interpolated as a surface: no smearing of the bed into it
            b = (np.asarray(self.bed_fn(sub["x"], sub["y"]), dtype=float) if sub["x"].size
                 else np.zeros(0))
            h, u, v, eta = interpolate_global(self.case, sim.domain.comm, sub, self.px, self.py,
                                              sub["depth"] + b, self.bed)
        self._raise_peaks(float(sim.t), eta, h, np.hypot(u, v))
        if not (force or sim.t >= self.next_t * (1 - 1e-12) or self.every == 0):
            return
        self.times.append(float(sim.t))
        self.rows.append(np.column_stack([eta, h, u, v]))
        if self.every > 0:
            while self.next_t <= sim.t * (1 + 1e-12):
                self.next_t += self.every

    def _raise_peaks(self, t, eta, h, speed):
        """Raise the peaks of the gauges wet now (depth above the wet threshold) to this reading
        where it is higher (or the first), with its time."""
        wet = h > self.wet_depth
        for k, q in enumerate((eta, h, speed)):
            old = self.peaks[:, 2 * k]
            up = wet & (np.isnan(old) | (q > old))
            self.peaks[up, 2 * k] = q[up]
            self.peaks[up, 2 * k + 1] = t

    def _near(self, p):
        """This rank's particles whose kernel can reach a gauge, or whose images can: those
        within their own kernel support (2 l, times the elliptic kernel's largest axis) of a
        gauge or of a side of the domain (an image reaching a gauge is as far beyond the side as
        its particle is inside)."""
        x, y = p.x, p.y
        if x.size == 0:
            return np.zeros(0, dtype=bool)
        if self.case.numerics.kernel_shape == "elliptic":
            m = np.column_stack([getattr(p, k) for k in _METRIC])
            inv, amax = np.empty((x.size, 3)), np.empty(x.size)
            inverse_metric(m, inv, amax)
            r = 2.0 * p.hsml * amax
        else:
            r = 2.0 * p.hsml
        r = r * (1.0 + 1e-9)
        d = self.case.domain
        two_d = self.case.case.dim == 2
        keep = (x < d.x[0] + r) | (x > d.x[1] - r)
        if two_d:
            keep |= (y < d.y[0] + r) | (y > d.y[1] - r)
        # most particles: cells of one size R, a particle within R of a gauge lies in the
        # gauge's cell or one of its neighbours; the few with a larger support (a thin front's)
        # are tested against every gauge
        reach = float(np.quantile(r, 0.99))
        small = r <= reach
        cx = np.floor((x - d.x[0]) / reach).astype(np.int64)
        gx = np.floor((self.px - d.x[0]) / reach).astype(np.int64)
        if two_d:
            cy = np.floor((y - d.y[0]) / reach).astype(np.int64)
            gy = np.floor((self.py - d.y[0]) / reach).astype(np.int64)
        else:
            cy, gy = np.zeros_like(cx), np.zeros_like(gx)
        x0, y0 = min(cx.min(), gx.min()) - 1, min(cy.min(), gy.min()) - 1
        span = max(cx.max(), gx.max()) - x0 + 2

        def key(i, j):
            return (j - y0) * span + (i - x0)
        rows = (-1, 0, 1) if two_d else (0,)
        wanted = np.unique(np.concatenate([key(gx + a, gy + b) for a in (-1, 0, 1)
                                           for b in rows]))
        keep |= small & np.isin(key(cx, cy), wanted)
        big = np.flatnonzero(~small & ~keep)
        for k in range(0, big.size, 4096):
            i = big[k:k + 4096]
            ri = r[i][:, None]
            close = np.abs(x[i][:, None] - self.px[None, :]) < ri
            if two_d:
                close &= np.abs(y[i][:, None] - self.py[None, :]) < ri
            keep[i] = close.any(axis=1)
        return keep

    def arrays(self):
        """(times (n,), values (n, n_gauges, 4))."""
        if not self.rows:
            return np.zeros(0), np.zeros((0, len(self.names), 4))
        return np.array(self.times), np.stack(self.rows)

    def write(self, out):
        """gauges.csv (time, then eta, depth, vx, vy per gauge) and gauges.h5. Rank 0 only."""
        if not self.names:
            return []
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

    def points(self):
        """{name: {x, y, peak_stage, t_peak_stage, peak_depth, t_peak_depth, peak_speed,
        t_peak_speed}}, None where the point was never wet (run.json's "points")."""
        table = {}
        for i, g in enumerate(self.names):
            row = {"x": float(self.px[i]), "y": float(self.py[i])}
            for c, v in zip(POINT_COLUMNS[3:], self.peaks[i]):
                row[c] = None if np.isnan(v) else float(v)
            table[g] = row
        return table

    def write_points(self, out):
        """points.csv: one row per gauge (POINT_COLUMNS), an empty field where the point was
        never wet. Rank 0 only."""
        if not self.names:
            return []
        csv = Path(out) / "points.csv"
        lines = [",".join(POINT_COLUMNS)]
        for g, row in self.points().items():
            lines.append(",".join([g] + ["" if row[c] is None else f"{row[c]:.10g}"
                                         for c in POINT_COLUMNS[1:]]))
        with atomic_path(csv) as tmp:
            Path(tmp).write_text("\n".join(lines) + "\n")
        return [csv]

    def state(self):
        t, val = self.arrays()
        return dict(times=t, values=val, next_t=self.next_t, peaks=self.peaks.copy())

    def restore(self, st):
        self.times = [float(v) for v in st["times"]]
        self.rows = [np.asarray(r) for r in st["values"]]
        self.next_t = float(st["next_t"])
        peaks = st.get("peaks")
        if peaks is not None and np.shape(peaks) == self.peaks.shape:
            self.peaks = np.array(peaks, dtype=float)
        else:           # a checkpoint written without them: the peaks of its series so far
            self.peaks[:] = np.nan
            for t, r in zip(self.times, self.rows):
                r = np.asarray(r, dtype=float)
                if r.shape == (len(self.names), 4):
                    self._raise_peaks(t, r[:, 0], r[:, 1], np.hypot(r[:, 2], r[:, 3]))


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


def read_points_csv(path):
    """{name: {x, y, peak_stage, t_peak_stage, ...}} of a points.csv, None where empty."""
    lines = Path(path).read_text().splitlines()
    header = lines[0].split(",")
    table = {}
    for line in lines[1:]:
        cells = line.split(",")
        table[cells[0]] = {c: (float(v) if v != "" else None)
                           for c, v in zip(header[1:], cells[1:])}
    return table
