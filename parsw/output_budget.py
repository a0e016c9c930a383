"""What a run will cost, checked before any work: the memory of its set-up and the number of
output files when the case is read (config.from_dict, through consistency.check_case), and after
set-up, before the time loop, an output interval shorter than the first time step (every step
would end at an output time and write a file) and the disk the whole run's files need against
the space free in the output folder. Each refuses the run with exit 2 and a message naming the
key; nothing is written before.

Memory: BYTES_PER_NODE per node of the initial lattice over the whole domain and
BYTES_PER_PARTICLE per particle (the set-up holds both), and the flood-map raster
(flood_bytes_per_cell per cell); each rank sets up its own strip and holds its share of the
raster, so a node needs its ranks' share of the whole (launch_ranks).

Disk: estimates from the particle count at t = 0 and the flood-map raster (they grow with the
water an inflow or a source brings, which is not counted):
  snapshot    SNAPSHOT_BYTES per particle (io/snapshots.py: 17 numbers per row) per file;
  final.h5    the same, once; fault.h5 is not counted (written only when a run fails);
  checkpoint  CHECKPOINT_BYTES per particle, output.checkpoint_keep of them at once, plus the
              flood map's layers;
  flood map   flood.h5 (8 bytes per cell and layer) and the rasters (ESRI ASCII: up to 14
              characters per cell; GeoTIFF: 4 bytes)."""
import math
import os

from parsw.flood_grid import LAYERS, MAXIMA, grid_shape

SNAPSHOT_BYTES = 8 * 17
CHECKPOINT_BYTES = 8 * 28
MARGIN = 1.1            # headroom on the disk estimate
# memory per particle while running and per lattice node at set-up (`parsw bench` reports a
# run's own figures)
BYTES_PER_PARTICLE = 450
BYTES_PER_NODE = 100
MAX_OUTPUT_FILES = 100_000     # snapshots (or checkpoints written) in one run


def lattice_nodes(c):
    """Nodes of the initial lattice over the whole domain (the set-up builds them all)."""
    dx = c.particles.spacing
    x0, x1 = c.domain.x
    n = math.floor((x1 - x0) / dx + 1e-9)
    if c.case.dim == 2:
        y0, y1 = c.domain.y
        n *= max(round((y1 - y0) / dx), 1)
    return n


def available_memory():
    """Bytes of memory available on this node (MemAvailable), or None where unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def launch_ranks(env=None):
    """(ranks in the job, ranks on this node) from the launcher's environment (Open MPI, MPICH /
    Intel MPI, SLURM), without MPI itself; (1, 1) outside a launcher."""
    env = os.environ if env is None else env

    def first(*names):
        for k in names:
            try:
                v = int(env[k])
            except (KeyError, ValueError):
                continue
            if v > 0:
                return v
        return None
    world = first("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE", "SLURM_NTASKS") or 1
    local = first("OMPI_COMM_WORLD_LOCAL_SIZE", "MPI_LOCALNRANKS", "SLURM_NTASKS_PER_NODE")
    return world, min(local or world, world)


def flood_cells(c):
    """Cells of the case's flood-map raster (0 without one), from the headers only."""
    if not c.output.flood_map:
        return 0
    nx, ny, _ = grid_shape(c)
    return nx * ny


def flood_bytes_per_cell():
    """Bytes a rank holds per flood-map cell: every layer kept, the wet duration, the step's
    wet marks."""
    return 8 * (len(MAXIMA) + 2) + 1


def memory_need(c):
    """(bytes the whole set-up needs, its parts {what: bytes}): the initial lattice and its
    particles, and the flood-map raster (held in strips: the ranks share it)."""
    parts = {"lattice": lattice_nodes(c) * (BYTES_PER_NODE + BYTES_PER_PARTICLE),
             "flood map": flood_cells(c) * flood_bytes_per_cell()}
    return sum(parts.values()), parts


def memory_problem(c):
    """(where, message) where the case's set-up cannot fit in this node's memory (checked before
    allocating it), else None: the initial lattice and the flood-map raster. Each rank sets up
    its own strip (parallel/initial.py) and holds its share of the raster, so this node needs its
    ranks' share of the whole: (ranks on this node) / (ranks in the job)."""
    world, local = launch_ranks()
    total, parts = memory_need(c)
    need = total * local / world
    avail = available_memory()
    if avail is None or need <= avail:
        return None
    share = f" ({local} of the job's {world} ranks on this node)" if world > 1 else ""
    what = ", ".join(f"{k} {v / 1e9:.3g} GB" for k, v in parts.items() if v)
    if parts["flood map"] > parts["lattice"]:
        nx_ny = flood_cells(c)
        cell = c.output.flood_cell or "the DEM's"
        return (f"[output] flood_cell = {c.output.flood_cell:g}",
                f"the flood map has {nx_ny:.3g} cells ({cell} m cells over the domain): "
                f"about {need / 1e9:.3g} GB to set up on this node{share} ({what}), and "
                f"{avail / 1e9:.3g} GB are available here; expected a coarser "
                "output.flood_cell (or output.flood_map = false)")
    dx = c.particles.spacing
    fit = dx * math.sqrt(need / avail) if c.case.dim == 2 else dx * need / avail
    return (f"[particles] spacing = {dx:g}", f"the initial lattice has "
            f"{lattice_nodes(c):.3g} nodes, about {need / 1e9:.3g} GB to set up on this "
            f"node{share} ({what}), and {avail / 1e9:.3g} GB are available here; expected a "
            f"spacing of at least {fit:.3g} m (or a smaller domain, or more nodes)")


def file_count_problem(c):
    """(where, message) where an output interval would write more than MAX_OUTPUT_FILES files
    over the run (a typo such as 1e-9 writes one per step until the disk fills), else None."""
    for key in ("snapshot_every", "checkpoint_every"):
        every = getattr(c.output, key)
        if every > 0 and c.run.t_end / every > MAX_OUTPUT_FILES:
            return (f"[output] {key} = {every:g}",
                    f"{c.run.t_end / every:.3g} files over [run] t_end = {c.run.t_end:g} s; "
                    f"expected at most {MAX_OUTPUT_FILES} (an interval of at least "
                    f"{c.run.t_end / MAX_OUTPUT_FILES:.3g} s), or 0 for none")

    return None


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
