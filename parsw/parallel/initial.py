"""The initial particles made strip by strip: no rank makes, holds or sends the whole particle
set at set-up (a cluster run of 1e8 particles starts on ranks that each hold 1 / P of it).

1. Counting. The lattice columns are dealt out to the ranks in equal blocks; each rank makes the
   scene's wet nodes of its block a chunk of at most CHUNK nodes at a time, counts them per
   column and per row and notes each line's x or y. One Allreduce of the per-line counts and
   centres: O(columns + rows), which is O(sqrt N) in 2D (O(N) in 1D, at 16 B per column).
2. The strip axis ([parallel] axis; "auto": the longer extent of the wet lattice) and edges at
   the count quantiles of its lines: the same edges as strips.balanced_edges of all particles'
   coordinate along it (half-way between the (k-1)-th and the k-th particle's line, a line
   never split).
3. Each rank makes the particles of its own strip's lines (columns, or rows for strips along y)
   and numbers them in the line-by-line order of the whole set: gid = the wet nodes of the
   lines before its line + its index in the line. The same ids, positions and volumes as the
   whole set cut into strips."""
import numpy as np

from parsw.bathymetry import hold_dem
from parsw.lattice import Window, axes, column_index, line_index, row_index
from parsw.parallel.strips import owner_of
from parsw.scenes import check_not_empty, initial_particles, scene_of

CHUNK = 1 << 18        # lattice nodes made at once while counting


def line_counts(case, comm):
    """Collective: the scene's wet nodes at t = 0 counted per lattice column and per lattice row
    over all ranks: (columns, rows), each a pair (counts, centre) per line (the line's x or y;
    -inf where the line is dry). One pass over the lattice, dealt out in blocks of columns."""
    from parsw.parallel.mpi import MPI   # start-up: --dry-run counts without starting MPI
    xs, ys, dx, _ = axes(case)
    ncol, nrow = xs.size, ys.size
    rank, size = comm.Get_rank(), comm.Get_size()
    lo, hi = ncol * rank // size, ncol * (rank + 1) // size
    if hi > lo:                   # the DEM's columns under this block only
        hold_dem(case, xs[lo] - dx, xs[hi - 1] + dx)
    per = max(1, CHUNK // max(nrow, 1))
    counts = np.zeros(ncol + nrow, np.int64)
    centre = np.full(ncol + nrow, -np.inf)
    make = scene_of(case).particles
    for c0 in range(lo, hi, per):
        x, y = make(case, Window(c0, min(c0 + per, hi)))[:2]
        if x.size:
            i = column_index(case, x)
            j = row_index(case, y)
            counts[:ncol] += np.bincount(i, minlength=ncol)
            counts[ncol:] += np.bincount(j, minlength=nrow)
            centre[i] = x
            centre[ncol + j] = y
    if size > 1:
        total, cmax = np.empty_like(counts), np.empty_like(centre)
        comm.Allreduce(counts, total, op=MPI.SUM)
        comm.Allreduce(centre, cmax, op=MPI.MAX)
        counts, centre = total, cmax
    return (counts[:ncol], centre[:ncol]), (counts[ncol:], centre[ncol:])


def strip_axis(case, columns, rows):
    """The axis the strips are cut along ([parallel] axis; "auto": the longer extent of the wet
    lattice at t = 0, x unless y's is longer by more than a lattice spacing; the domain's where
    nothing is wet; always x in 1D), 0 or 1."""
    want = case.parallel.axis
    if case.case.dim == 1 or want == "x":
        return 0
    if want == "y":
        return 1

    def extent(counts, centre, lo_hi):
        wet = np.flatnonzero(counts > 0)
        if wet.size == 0:
            return lo_hi[1] - lo_hi[0]
        return float(centre[wet[-1]] - centre[wet[0]])
    if columns[0].sum() == 0:
        ex, ey = (case.domain.x[1] - case.domain.x[0]), (case.domain.y[1] - case.domain.y[0])
    else:
        ex, ey = extent(*columns, case.domain.x), extent(*rows, case.domain.y)
    return 1 if ey > ex + case.particles.spacing else 0


def edges_of(counts, colx, nranks):
    """Strip edges giving every rank the same number of particles, from the per-line counts
    and centres: strips.balanced_edges of all particles (along the lines' axis), without them."""
    cum = np.cumsum(counts)
    n = int(cum[-1]) if cum.size else 0
    edges = np.empty(nranks + 1)
    edges[0], edges[-1] = -np.inf, np.inf

    def point(k):                        # the coordinate of the k-th particle in lattice order
        return colx[int(np.searchsorted(cum, k, side="right"))]
    for r in range(1, nranks):
        k = (r * n) // nranks
        if n == 0:
            edges[r] = 0.0
        elif k <= 0:
            edges[r] = point(0)
        elif k >= n:
            edges[r] = np.nextafter(point(n - 1), np.inf)
        else:
            edges[r] = 0.5 * (point(k - 1) + point(k))
    return edges


def strip_particles(case, comm, edges=None, axis=None):
    """Collective: (this rank's initial Particles, the strip edges, the global count, the strip
    axis). edges: given strip edges (None: balanced on the count); axis: 0 or 1 (None: the
    case's [parallel] axis, strip_axis). Raises scenes.EmptyScene (on every rank) where no node
    is wet and no side brings water."""
    columns, rows = line_counts(case, comm)
    n = int(columns[0].sum())
    check_not_empty(case, n)
    if axis is None:
        axis = strip_axis(case, columns, rows)
    counts, centre = (columns, rows)[axis]
    size, rank = comm.Get_size(), comm.Get_rank()
    if edges is None:
        edges = edges_of(counts, centre, size)
    wet = np.flatnonzero(counts > 0)
    own = wet[owner_of(centre[wet], edges) == rank]   # contiguous: centres increase with the index
    window = Window(int(own[0]), int(own[-1]) + 1, axis) if own.size else Window(0, 0, axis)
    if own.size:
        xs, ys, dx, dy = axes(case)
        lines, d = (xs, dx) if axis == 0 else (ys, dy)
        hold_dem(case, lines[window.i0] - d, lines[window.i1 - 1] + d, axis)
    p = initial_particles(case, window)
    i = line_index(case, p.x, p.y, axis)
    if p.n and np.any(np.diff(i) < 0):          # line by line (a scene cut to rows is by x)
        order = np.argsort(i, kind="stable")
        p, i = p.subset(order), i[order]
    made = np.bincount(i - window.i0, minlength=window.i1 - window.i0) if p.n else \
        np.zeros(window.i1 - window.i0, np.int64)
    if not np.array_equal(made, counts[window.i0:window.i1]):
        raise RuntimeError(f"{case.path}: the {case.case.scene} scene made other nodes on the "
                           "same lattice lines twice (its particles() must depend on the "
                           "lines only)")
    before = np.cumsum(counts) - counts               # wet nodes in the lines before
    within = np.arange(p.n) - np.searchsorted(i, i, side="left")
    p.gid = (before[i] + within).astype(np.int64)
    return p, np.asarray(edges, dtype=np.float64), n, axis
