"""Strip arithmetic: pure functions, no MPI. Strip r owns x in [edges[r], edges[r+1]) with
edges[0] = -inf and edges[-1] = +inf, so that every x has exactly one owner."""
import numpy as np


class DecompositionError(RuntimeError):
    """The decomposition cannot serve the run (strips narrower than the interaction range, ...).
    width: the ghost layer or support range [m] that did not fit in a strip (None where the
    strips' widths are not the cause): strips at least that wide would serve it."""

    def __init__(self, message, width=None):
        super().__init__(message)
        self.width = width


def balanced_edges(x, nranks):
    """Edges giving each of `nranks` strips about the same number of the points x (any order).

    Interior edges sit half-way between the sorted points at the count quantiles, so ties do not
    split a column of a lattice. Returns an array of nranks + 1 edges."""
    edges = np.empty(nranks + 1)
    edges[0] = -np.inf
    edges[-1] = np.inf
    xs = np.sort(np.asarray(x, dtype=np.float64))
    n = xs.size
    for r in range(1, nranks):
        k = (r * n) // nranks
        if n == 0:
            edges[r] = 0.0
        elif k <= 0:
            edges[r] = xs[0]
        elif k >= n:
            edges[r] = np.nextafter(xs[-1], np.inf)
        else:
            edges[r] = 0.5 * (xs[k - 1] + xs[k])
    return edges

def owner_of(x, edges):
    """Rank owning each x: r with edges[r] <= x < edges[r+1]."""
    return np.searchsorted(edges[1:-1], x, side="right")

def narrowest_strip(edges):
    """Width of the narrowest bounded strip (inf with one or two strips: the outer ones are open)."""
    inner = np.diff(edges[1:-1])
    return float(inner.min()) if inner.size else np.inf
