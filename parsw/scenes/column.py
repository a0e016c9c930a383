"""Column: a cylindrical column of water (radius, depth) on the bed, dry around it (the
cylindrical dam break)."""
import numpy as np

from parsw.bathymetry import bed_of
from parsw.checks import REQUIRED, point, positive
from parsw.lattice import nodes, wet

SECTION = {
    "center": (point, REQUIRED, "centre of the water column [m] (cylindrical dam break)"),
    "radius": (positive, REQUIRED, "radius of the column [m]"),
    "depth": (positive, REQUIRED, "depth of the column [m] (the bed around it is dry)"),
}


def particles(case, window=None):
    c = case.column
    x, y, area = nodes(case, window)
    r2 = (x - c.center[0]) ** 2 + ((y - c.center[1]) ** 2 if case.case.dim == 2 else 0.0)
    inside = r2 < c.radius**2
    h = np.where(inside, c.depth, 0.0) - np.where(inside, bed_of(case)(x, y), 0.0)
    return wet(case, x, y, area, h)


def check(case, err):
    c = case.column
    if len(c.center) != case.case.dim:
        raise err(f"[column] center = {c.center!r}",
                  f"expected {'x' if case.case.dim == 1 else '[x, y]'} for a {case.case.dim}D case")


def error_measure(case):
    """The radial reference (parsw/radial_reference.py) on a flat bed."""
    return "radial" if not (case.bed.shapes or case.bed.dem) else None
