"""Pictures of a run: depth and velocity along the channel against the exact solution, and a
planform map of the particles coloured by a field (2D), a flood-map layer, gauge series."""
import tomllib
from pathlib import Path

import h5py
import numpy as np

from parsw.io.atomic import atomic_path
from parsw.io.measured import read_gauge_table


def plot_dam_break(path, case, parts, profile, t, n=None):
    """PNG with the profile against the analytic solution (and a particle map in 2D of `parts`:
    all the particles, or a sample of the run's n). Returns False (and writes nothing) when
    matplotlib is not installed."""
    plt = pyplot()
    if plt is None:
        return False
    rows = 3 if case.case.dim == 2 else 2
    fig, ax = plt.subplots(rows, 1, figsize=(9, 2.6 * rows), constrained_layout=True)
    ax[0].plot(profile["x"], profile["depth_exact"], "k--", lw=1, label="exact")
    ax[0].plot(profile["x"], profile["depth"], "C0", lw=1.2, label="parsw (SPH interpolation)")
    ax[0].set_ylabel("depth [m]")
    ax[0].legend(loc="upper right")
    drawn = parts["x"].size
    n = drawn if n is None else n
    ax[0].set_title(f"{case.case.name}: t = {t:.2f} s, {n} particles"
                    + (f" ({drawn} drawn)" if drawn < n else ""))
    ax[1].plot(profile["x"], profile["velocity_exact"], "k--", lw=1)
    ax[1].plot(profile["x"], profile["velocity"], "C1", lw=1.2)
    ax[1].set_ylabel("velocity [m/s]")
    if rows == 3:
        sc = ax[2].scatter(parts["x"], parts["y"], c=parts["depth"], s=2, cmap="viridis")
        ax[2].set_ylabel("y [m]")
        fig.colorbar(sc, ax=ax[2], label="depth [m]")
    ax[-1].set_xlabel("x [m]")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return True


def pyplot():
    """matplotlib's pyplot on the Agg backend, or None where matplotlib is not installed."""
    try:                          # optional (parsw[plot]), and slow to import: to draw only
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    return plt


def save_png(plt, fig, png, dpi=110):
    """Write a figure whole or not at all (a temporary name, then renamed), and close it."""
    with atomic_path(png) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    plt.close(fig)


def _bed_map(case_text, n=160):
    """(X, Y, B) of the case's bed over its whole domain for contours, from the case text stored
    with a snapshot (analytic shapes; a DEM where its path still resolves), or None (a flat bed,
    a 1D case, a DEM not found)."""
    if isinstance(case_text, bytes):
        case_text = case_text.decode()
    try:
        # lazy: the case is read for its bed only; a flood map's picture loads no numba
        from parsw import config
        from parsw.bathymetry import bed_of
        case = config.from_dict(tomllib.loads(case_text), "<snapshot>")
        if case.case.dim != 2 or not (case.bed.shapes or case.bed.dem):
            return None
        (x0, x1), (y0, y1) = case.domain.x, case.domain.y
        X, Y = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n), indexing="ij")
        bed = bed_of(case)
        # one line of x at a time: a DEM is read a few columns at a time (tiles), never whole
        B = np.array([bed(X[i], Y[i]) for i in range(n)])
        return X, Y, B, (x0, x1, y0, y1)
    except Exception:                 # noqa: BLE001 - a picture without contours is still one
        return None


def _domain_of(case_text):
    """(x0, x1, y0, y1) of the case text's domain, or None."""
    if isinstance(case_text, bytes):
        case_text = case_text.decode()
    try:
        d = tomllib.loads(case_text)["domain"]
        return (*d["x"], *d["y"]) if "y" in d else None
    except (tomllib.TOMLDecodeError, KeyError, TypeError, ValueError):
        return None


def _obstacles_in(case_text):
    """The [obstacles] polygons of the case text stored with a snapshot ({} if none)."""
    if isinstance(case_text, bytes):
        case_text = case_text.decode()
    try:
        return dict(tomllib.loads(case_text).get("obstacles", {})) if case_text else {}
    except tomllib.TOMLDecodeError:
        return {}


# what `parsw plot --field` draws from a particle file: (label, function of the particle group)
MAX_POINTS = 2_000_000       # a map reads at most this many particles (every k-th row)
END_SAMPLE = 200_000         # the picture at the end of a run draws at most about this many


def particle_sample(p, comm, bed=None, limit=None):
    """Collective: a sample of every rank's particles p (a Particles) gathered on rank 0 for a
    picture, the same whatever the rank count: those whose global id is a multiple of a stride
    (ceil(N / limit), doubled while more than 1.5 limit are chosen; limit default END_SAMPLE),
    as a dict of x, y, depth, vx, vy and bed (bed(x, y) on the rank holding each; 0 without
    one) sorted by id, with `n` the number of particles in the run. None on the other ranks."""
    limit = END_SAMPLE if limit is None else limit
    n = int(comm.allreduce(int(p.n)))
    stride = max(1, -(-n // limit))
    while True:
        keep = p.gid % stride == 0
        if stride >= n or int(comm.allreduce(int(np.count_nonzero(keep)))) <= 1.5 * limit:
            break
        stride *= 2
    x, y = p.x[keep], p.y[keep]
    mine = dict(gid=p.gid[keep], x=x, y=y, depth=p.depth[keep], vx=p.vx[keep], vy=p.vy[keep],
                bed=(np.zeros(x.size) if bed is None or not x.size else
                     np.asarray(bed(x, y), dtype=float)))
    got = comm.gather(mine, root=0)
    if got is None or comm.Get_rank() != 0:
        return None
    out = {k: np.concatenate([g[k] for g in got]) for k in mine}
    order = np.argsort(out["gid"], kind="stable")
    out = {k: v[order] for k, v in out.items()}
    out["n"] = n
    return out


class _Rows:
    """Every `step`-th row of the datasets of an HDF5 group, read on access as arrays (a map of a
    large run reads a bounded sample, never the whole file)."""

    def __init__(self, group, step):
        self.group, self.step = group, step

    def __contains__(self, name):
        return name in self.group

    def __getitem__(self, name):
        return self.group[name][::self.step]


PARTICLE_FIELDS = {
    "depth": ("depth [m]", lambda g: g["depth"][...]),
    "eta": ("surface elevation [m]", lambda g: g["eta"][...] if "eta" in g else g["xyz"][:, 2]),
    "speed": ("speed [m/s]", lambda g: g["speed"][...] if "speed" in g
              else np.hypot(g["vx"][...], g["vy"][...])),
    "hazard": ("depth x speed [m^2/s]", lambda g: g["depth"][...] * (
        g["speed"][...] if "speed" in g else np.hypot(g["vx"][...], g["vy"][...]))),
    "bed": ("bed elevation [m]", lambda g: g["bed"][...] if "bed" in g
            else g["xyz"][:, 2] - g["depth"][...]),
}


def plot_flood(png, flood_h5, field="max_depth"):
    """PNG of one layer of flood.h5 (max_depth, max_eta, max_speed, max_depth_speed,
    arrival_time, wet_duration, hazard_aidr, hazard_rating, hazard_rating_class: flood_grid.LAYERS)
    on its raster, in metres, NODATA blank, with a colour bar (in the layer's unit).
    Returns False without matplotlib; raises ValueError naming the layers for an unknown one."""
    plt = pyplot()
    if plt is None:
        return False
    with h5py.File(flood_h5, "r") as f:
        if field not in f:
            raise ValueError(f"{flood_h5}: no layer {field!r}; expected one of {', '.join(f)}")
        ny, nx = f[field].shape
        z, k = _blocks_of(f[field])
        unit = f[field].attrs.get("unit", "")
        meaning = f[field].attrs.get("meaning", field)
        x0, y0, cell = (float(f.attrs[k]) for k in ("x0", "y0", "cell"))
    fig, ax = plt.subplots(figsize=(9, 4.5), constrained_layout=True)
    if ny == 1:                         # a channel: the layer against x
        ax.plot(x0 + (np.arange(z.shape[1]) * k + 0.5 * min(k, nx)) * cell, z[0], "-")
        ax.set_ylabel(f"{field} [{unit}]")
    else:
        im = ax.imshow(np.ma.masked_invalid(z), origin="lower", cmap="viridis",
                       extent=(x0, x0 + z.shape[1] * k * cell, y0, y0 + z.shape[0] * k * cell),
                       interpolation="nearest")
        ax.set_aspect("equal")
        ax.set_ylabel("y [m]")
        fig.colorbar(im, ax=ax, label=f"{field} [{unit}]", shrink=0.8)
    ax.set_xlabel("x [m]")
    ax.set_title(f"{Path(flood_h5).name}: {meaning}")
    with atomic_path(png) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return True


FLOOD_CELLS = 1_000_000      # a flood-map picture draws at most about this many values


def _blocks_of(d):
    """(z, k) of a (ny, nx) dataset for a picture: the whole layer where it has at most
    FLOOD_CELLS cells, else the largest value (NaN ignored) of each k x k block of cells, read a
    band of rows at a time (a large raster is never read whole)."""
    ny, nx = d.shape
    k = max(1, int(np.ceil(np.sqrt(ny * nx / FLOOD_CELLS))))
    if k == 1:
        return d[...], 1
    mx, my = -(-nx // k), -(-ny // k)
    z = np.full((my, mx), np.nan)
    rows = max(k, (1 << 20) // max(nx, 1) // k * k)     # whole blocks of rows per band
    for r0 in range(0, ny, rows):
        band = d[r0:min(r0 + rows, ny)]
        b = np.full((-(-band.shape[0] // k) * k, mx * k), np.nan)
        b[:band.shape[0], :nx] = band
        b = np.fmax.reduce(b.reshape(b.shape[0] // k, k, mx, k), axis=(1, 3))
        z[r0 // k:r0 // k + b.shape[0]] = b
    return z, k


def plot_snapshot(png, snapshot, field="depth"):
    """PNG map of the particles of a snapshot (snapshots/snap_*.h5 or final.h5) coloured by
    `field` (PARTICLE_FIELDS: depth, eta, speed, hazard, bed); a channel (all y = 0) is drawn as
    the field against x. Returns False without matplotlib."""
    if pyplot() is None:
        return False
    with h5py.File(snapshot, "r") as f:
        g = f["particles"]
        n = g["depth"].shape[0]
        g = _Rows(g, max(1, -(-n // MAX_POINTS)))
        if "xyz" in g:
            x, y = g["xyz"][:, 0], g["xyz"][:, 1]
        else:
            x, y = g["x"][...], g["y"][...]
        label, get = PARTICLE_FIELDS[field]
        values = get(g)
        bed = PARTICLE_FIELDS["bed"][1](g)
        t = float(f.attrs.get("time", np.nan))
        case_text = f.attrs.get("case", "")
    name = snapshot.name if hasattr(snapshot, "name") else snapshot
    return _particle_map(png, x, y, values, label, bed, t, case_text, name, n)


def plot_sample(png, sample, t, case_text, name="final.h5"):
    """PNG map of the depth of a particle_sample (the run's particles, at most about
    END_SAMPLE of them), as plot_snapshot draws a file. Returns False without matplotlib."""
    if pyplot() is None:
        return False
    return _particle_map(png, sample["x"], sample["y"], sample["depth"],
                         PARTICLE_FIELDS["depth"][0], sample["bed"], t, case_text, name,
                         sample["n"])


def _particle_map(png, x, y, depth, label, bed_values, t, case_text, name, n):
    """The map of plot_snapshot: particles at (x, y) coloured by `depth` (a field labelled
    `label`), the bed's contours (the case text's bed, else bed_values under the particles),
    obstacles; a channel drawn as the field against x; n: the particles of the file or run."""
    plt = pyplot()
    g_bed = {"bed": bed_values}
    obstacles = _obstacles_in(case_text)
    fig, ax = plt.subplots(figsize=(9, 4.5), constrained_layout=True)
    if np.all(y == 0):
        ax.plot(x, depth, ".", ms=2)
        ax.set_ylabel(label)
    else:
        sc = ax.scatter(x, y, c=depth, s=max(0.2, min(6.0, 2e4 / max(x.size, 1))), cmap="viridis",
                        linewidths=0)
        if np.ptp(x) < 5 * max(np.ptp(y), 1e-300):      # maps to scale; long channels stretched
            ax.set_aspect("equal")
        ax.set_ylabel("y [m]")
        fig.colorbar(sc, ax=ax, label=label, shrink=0.8)
        bed = _bed_map(case_text)
        if bed is not None:            # bed contours over the whole domain, 10 levels
            cs = ax.contour(bed[0], bed[1], bed[2], levels=10, colors="0.45", linewidths=0.5)
            ax.clabel(cs, fontsize=6, fmt="%.3g")
        elif "bed" in g_bed and x.size > 3 and np.ptp(g_bed["bed"]) > 0:
            # the bed under the particles (a DEM the case text's path no longer finds)
            try:
                cs = ax.tricontour(x, y, g_bed["bed"], levels=10, colors="0.45", linewidths=0.5)
                ax.clabel(cs, fontsize=6, fmt="%.3g")
            except (ValueError, RuntimeError):
                pass
        box = _domain_of(case_text)
        if box is not None:            # the whole domain, no blank margins
            ax.set_xlim(box[0], box[1])
            ax.set_ylim(box[2], box[3])
        for name, verts in obstacles.items():
            v = np.array(list(verts) + [verts[0]])
            ax.fill(v[:, 0], v[:, 1], color="0.35")
    ax.set_xlabel("x [m]")
    ax.set_title(f"{name}: t = {t:.3f} s, {n} particles"
                 + (f" ({x.size} drawn)" if x.size < n else ""))
    with atomic_path(png) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return True


def plot_gauges(png, gauges_csv, measured=None, shift=0.0, quantity="eta", datum=None):
    """PNG of each gauge's series (surface elevation by default) from gauges.csv, with the
    measured record of the same gauge name when a measured file (ts2b.txt format) is given;
    measured times are shifted by -shift (model time = lab time - shift). Measured records are
    usually elevations about still water: the parsw surface is drawn less `datum` (default with a
    measured file: each gauge's first reading, the still-water level). Returns False without
    matplotlib."""
    from parsw.gauges import QUANTITIES, read_gauges_csv   # lazy: gauges.py loads numba
    plt = pyplot()
    if plt is None:
        return False
    names, t, val = read_gauges_csv(gauges_csv)
    k = QUANTITIES.index(quantity)
    meas = {}
    if measured is not None:
        mnames, mt, mv = read_gauge_table(measured)
        meas = {n: (mt - shift, mv[:, i]) for i, n in enumerate(mnames)}
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 1.9 * len(names) + 0.6), sharex=True,
                             constrained_layout=True, squeeze=False)
    for ax, (i, name) in zip(axes[:, 0], enumerate(names)):
        m = meas.get(name.upper())
        d = 0.0
        if quantity == "eta" and measured is not None and t.size:
            d = val[0, i, k] if datum is None else datum
        ax.plot(t, val[:, i, k] - d, "C0", lw=1.2, label="parsw" + (f" - {d:.4g} m" if d else ""))
        if m is not None:
            sel = (m[0] >= t.min()) & (m[0] <= t.max()) if t.size else slice(None)
            ax.plot(m[0][sel], m[1][sel], "k.", ms=1.5, label="measured")
        ax.set_ylabel(f"{name}\n{quantity} [{'m/s' if quantity.startswith('v') else 'm'}]")
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    with atomic_path(png) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return True
