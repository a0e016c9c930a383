"""Solitary wave: a first-order solitary wave of height H on still water of level h0 over the bed,
travelling towards +x (analytic.solitary)."""
from parsw.analytic import solitary
from parsw.bathymetry import bed_of
from parsw.checks import REQUIRED, finite, positive
from parsw.lattice import nodes, wet

SECTION = {
    "depth": (positive, REQUIRED, "still-water level h0 above the bed's zero [m]"),
    "height": (positive, REQUIRED, "wave height H [m]"),
    "x0": (finite, REQUIRED, "crest position at t = 0 [m] (the wave travels towards +x)"),
}


def particles(case, window=None):
    s = case.solitary
    x, y, area = nodes(case, window)
    e, u = solitary(x, 0.0, s.depth, s.height, s.x0, case.numerics.gravity)
    return wet(case, x, y, area, s.depth + e - bed_of(case)(x, y), u)


def rest_level(case):
    return case.solitary.depth


def error_measure(case):
    """Crest loss and celerity on a flat 1D channel."""
    flat = not (case.bed.shapes or case.bed.dem)
    return "solitary" if flat and case.case.dim == 1 else None
