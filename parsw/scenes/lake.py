"""Lake: still water at surface elevation eta over the bed, wherever eta > bed (the rest state of
well-balancing; with gauges and a measured record, e.g. a wave's basin before the wave)."""
import numpy as np

from parsw.bathymetry import bed_of
from parsw.checks import REQUIRED, finite
from parsw.lattice import nodes, wet

SECTION = {
    "eta": (finite, REQUIRED, "still-water surface elevation [m]; water wherever eta > bed"),
}


def particles(case, window=None):
    x, y, area = nodes(case, window)
    return wet(case, x, y, area, case.lake.eta - bed_of(case)(x, y))


def rest_level(case):
    return case.lake.eta


def _still(case):
    """Whether the lake is left alone: no side lets water in or out, no source, no rain (else
    its largest speed and surface deviation from the level measure nothing)."""
    d = case.domain
    sides = [d.x_lo, d.x_hi] + ([d.y_lo, d.y_hi] if case.case.dim == 2 else [])
    rain = case.rain
    fed = bool(case.sources) or (rain is not None and (rain.rate is not None
                                                         or rain.raster is not None))
    return not fed and not any(s in ("inflow", "stage", "wave", "outflow") for s in sides)


def errors(case, parts, t, bed, comm=None):
    """Still water stays still: the largest speed and surface deviation (none where water comes
    in or goes out: _still). With `comm`, parts are this rank's own particles and the maxima are
    taken over the ranks (collective)."""
    if not _still(case):
        return {}, None
    b = bed(parts["x"], parts["y"]) if bed is not None else 0.0
    eta = parts["depth"] + b
    top = np.array([np.max(np.hypot(parts["vx"], parts["vy"]), initial=-np.inf),
                    np.max(np.abs(eta - case.lake.eta), initial=-np.inf)])
    if comm is not None:
        from parsw.parallel.mpi import MPI      # lazy: reading a case (config) starts no MPI
        largest = np.empty(2)
        comm.Allreduce(top, largest, op=MPI.MAX)
        top = largest
    return dict(max_speed=float(top[0]), max_surface_deviation=float(top[1])), None
