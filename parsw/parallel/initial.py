"""The initial particles made strip by strip: no rank makes, holds or sends the whole particle
set at set-up (a cluster run of 1e8 particles starts on ranks that each hold 1 / P of it).

1. Counting. The lattice columns are dealt out to the ranks in equal blocks; each rank makes the
   scene's wet nodes of its block a chunk of at most CHUNK nodes at a time, counts them per
   column and notes each column's x. One Allreduce of the per-column counts and x: O(columns),
   which is O(sqrt N) in 2D (O(N) in 1D, at 16 B per column).
2. Edges at the count quantiles of the columns: the same edges as strips.balanced_edges of all
   particles (half-way between the (k-1)-th and the k-th particle's column, a column never split).
3. Each rank makes the particles of its own strip's columns and numbers them in the lattice
   order of the whole set: gid = the wet nodes of the columns before its column + its index in
   the column. The same ids, positions and volumes as the whole set cut into strips."""
import numpy as np

from parsw.lattice import axes, column_index
from parsw.parallel.strips import owner_of

CHUNK = 1 << 18        # lattice nodes made at once while counting


def column_counts(case, comm):
    """Collective: (counts, x) per lattice column over all ranks: the scene's wet nodes in each
    column at t = 0 and the column's x (-inf where the column is dry)."""
    from parsw.bathymetry import hold_dem
    from parsw.parallel.mpi import MPI
    from parsw.scenes import scene_of
    xs, ys, dx, _ = axes(case)
    ncol = xs.size
    rank, size = comm.Get_rank(), comm.Get_size()
    lo, hi = ncol * rank // size, ncol * (rank + 1) // size
    if hi > lo:                   # the DEM's columns under this block only
        hold_dem(case, xs[lo] - dx, xs[hi - 1] + dx)
    per = max(1, CHUNK // max(ys.size, 1))
    counts = np.zeros(ncol, np.int64)
    colx = np.full(ncol, -np.inf)
    make = scene_of(case).particles
    for c0 in range(lo, hi, per):
        x = make(case, (c0, min(c0 + per, hi)))[0]
        if x.size:
            i = column_index(case, x)
            counts += np.bincount(i, minlength=ncol)
            colx[i] = x
    if size > 1:
        total, xmax = np.empty_like(counts), np.empty_like(colx)
        comm.Allreduce(counts, total, op=MPI.SUM)
        comm.Allreduce(colx, xmax, op=MPI.MAX)
        return total, xmax
    return counts, colx


def edges_of(counts, colx, nranks):
    """Strip edges giving every rank the same number of particles, from the per-column counts
    and x: strips.balanced_edges of all particles, without them."""
    cum = np.cumsum(counts)
    n = int(cum[-1]) if cum.size else 0
    edges = np.empty(nranks + 1)
    edges[0], edges[-1] = -np.inf, np.inf

    def point(k):                        # the x of the k-th particle (0-based) in lattice order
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


def strip_particles(case, comm, edges=None):
    """Collective: (this rank's initial Particles, the strip edges, the global count). edges:
    given strip edges (None: balanced on the count). Raises scenes.EmptyScene (on every rank)
    where no node is wet and no side brings water."""
    from parsw.scenes import check_not_empty, initial_particles
    counts, colx = column_counts(case, comm)
    n = int(counts.sum())
    check_not_empty(case, n)
    size, rank = comm.Get_size(), comm.Get_rank()
    if edges is None:
        edges = edges_of(counts, colx, size)
    wet = np.flatnonzero(counts > 0)
    own = wet[owner_of(colx[wet], edges) == rank]     # contiguous: colx increases with the index
    window = (int(own[0]), int(own[-1]) + 1) if own.size else (0, 0)
    if own.size:
        from parsw.bathymetry import hold_dem
        xs, _, dx, _ = axes(case)
        hold_dem(case, xs[window[0]] - dx, xs[window[1] - 1] + dx)
    p = initial_particles(case, window)
    i = column_index(case, p.x)
    made = np.bincount(i - window[0], minlength=window[1] - window[0]) if p.n else \
        np.zeros(window[1] - window[0], np.int64)
    if not np.array_equal(made, counts[window[0]:window[1]]):
        raise RuntimeError(f"{case.path}: the {case.case.scene} scene made other nodes on the "
                           "same lattice columns twice (its particles() must depend on the "
                           "columns only)")
    before = np.cumsum(counts) - counts               # wet nodes in the columns before
    within = np.arange(p.n) - np.searchsorted(i, i, side="left")
    p.gid = (before[i] + within).astype(np.int64)
    return p, np.asarray(edges, dtype=np.float64), n
