"""What a run's outputs will cost, checked before its time loop: an output interval shorter than
the first time step (every step would end at an output time and write a file), and the disk the
whole run's files need against the space free in the output folder. Both refuse the run with
exit 2 and a message naming the [output] key; nothing is written before.

The sizes are estimates from the particle count at t = 0 and the flood-map raster (they grow
with the water an inflow or a source brings, which is not counted):
  snapshot    SNAPSHOT_BYTES per particle (io/snapshots.py: 17 numbers per row) per file;
  final.h5    the same, once; fault.h5 is not counted (written only when a run fails);
  checkpoint  CHECKPOINT_BYTES per particle, output.checkpoint_keep of them at once, plus the
              flood map's layers;
  flood map   flood.h5 (8 bytes per cell and layer) and the rasters (ESRI ASCII: up to 14
              characters per cell; GeoTIFF: 4 bytes)."""
import os

SNAPSHOT_BYTES = 8 * 17
CHECKPOINT_BYTES = 8 * 28
MARGIN = 1.1            # headroom on the estimate


def interval_problem(case, dt0):
    """A message where an output interval is shorter than the first step dt0 (None if fine)."""
    o = case.output
    if not (dt0 > 0.0 and dt0 < float("inf")):
        return None
    for key in ("snapshot_every", "checkpoint_every"):
        every = getattr(o, key)
        if 0.0 < every < dt0:
            return (f"{case.path}: [output] {key} = {every:g}: shorter than the first time step "
                    f"{dt0:.3g} s, so every step would end at an output time and write a file "
                    f"(about {case.run.t_end / every:.3g} files); expected at least {dt0:.3g} s, "
                    "or 0 for none")
    return None


def disk_need(case, n):
    """{what: bytes} the run's files need (module docstring), n particles at t = 0."""
    from parsw.config import flood_cells
    from parsw.floodmap import LAYERS
    o = case.output
    t_end = case.run.t_end
    snaps = int(t_end / o.snapshot_every) + 1 if o.snapshot_every > 0 else 0
    cells = flood_cells(case)
    layers = len(LAYERS)
    raster = (4 if o.raster_format == "tif" else 14) * cells * layers
    need = {"snapshots": snaps * n * SNAPSHOT_BYTES,
            "final state": n * SNAPSHOT_BYTES,
            "checkpoints": (min(o.checkpoint_keep, int(t_end / o.checkpoint_every) + 1)
                            * (n * CHECKPOINT_BYTES + 8 * cells * layers)
                            if o.checkpoint_every > 0 else 0),
            "flood map": 8 * cells * layers + raster}
    return need


def disk_problem(case, n, folder):
    """A message where the run's files (disk_need) do not fit in the space free in `folder`
    (None if they do, or where the free space cannot be read)."""
    need = disk_need(case, n)
    total = sum(need.values()) * MARGIN
    try:
        st = os.statvfs(folder)
    except (OSError, AttributeError):
        return None
    free = st.f_bavail * st.f_frsize
    if total <= free:
        return None
    what = ", ".join(f"{k} {v / 1e9:.3g} GB" for k, v in need.items() if v)
    key = max(need, key=need.get)
    hint = {"snapshots": "[output] snapshot_every (a longer interval)",
            "checkpoints": "[output] checkpoint_every or checkpoint_keep",
            "flood map": "[output] flood_cell (coarser cells)",
            "final state": "[particles] spacing"}[key]
    return (f"{folder}: the run's output needs about {total / 1e9:.3g} GB ({what}) and "
            f"{free / 1e9:.3g} GB are free there; expected less output: {hint}, or another "
            "--out")
