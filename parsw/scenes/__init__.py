"""Scenes: the states a run starts from, one module each under parsw/scenes/, found by name
(`[case] scene = "<module name>"`). Adding a scene is adding one module; nothing else lists them.

A scene module defines:
    SECTION            its case-file table [<name>]: key -> (check, default, meaning), the checks
                       of parsw/checks.py (config validates it like any section)
    particles(case, window=None)
                       the wet lattice nodes at t = 0: (x, y, depth, area, vx, vy) arrays, usually
                       parsw.lattice.wet(case, *parsw.lattice.nodes(case, window), depth, ...);
                       window: a parsw.lattice.Window (i0, i1, axis), only the lattice columns
                       (axis 0) or rows (axis 1) i0 .. i1 - 1 (one rank's strip:
                       parsw/parallel/initial.py; lattice.nodes cuts them). A scene whose
                       particles() takes no window is made whole and cut to the window.
and may define:
    check(case, err)        consistency checks across keys; raise err(where, what was expected)
    defaults(case)          {"section.key": value} for keys the file left unset (the devices the
                            scene needs, e.g. the elliptic kernel for a spreading 2D dam break)
    bed_shapes(case)        bed shapes the scene itself sets (Thacker's paraboloid)
    rest_level(case)        its still-water surface over a non-flat bed (well-balancing), or None
    errors(case, parts, t, bed, comm=None)   (dict of errors, profile dict or None) of a finished
                            run against what the scene is known to do (exact solutions); parts:
                            all the particles, or with comm this rank's own (then collective:
                            sums and maxima over the ranks, the same figures on every rank)
    error_measure(case)     the name of the error parsw workprecision scores it by, or None
"""
import importlib
import inspect
import pkgutil
from dataclasses import dataclass
from typing import Callable

from parsw.bathymetry import bed_of
from parsw.lattice import line_index, make_particles, nodes, wet, window_of


def _none(case, *args):
    return None


def _nothing(case, *args):
    return ()


def _no_errors(case, parts, t, bed, comm=None):
    return {}, None


def _no_defaults(case):
    return {}


@dataclass(frozen=True)
class Scene:
    """One scene (see the module docstring for what each entry does)."""
    name: str
    doc: str
    section: dict
    particles: Callable
    check: Callable = _none
    defaults: Callable = _no_defaults
    bed_shapes: Callable = _nothing
    rest_level: Callable = _none
    errors: Callable = _no_errors
    error_measure: Callable = _none

    @property
    def has_errors(self):
        """Whether the scene compares a finished run with what it is known to do."""
        return self.errors is not _no_errors


OPTIONAL = ("check", "defaults", "bed_shapes", "rest_level", "errors", "error_measure")


def _load():
    scenes = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        mod = importlib.import_module(f"{__name__}.{info.name}")
        doc = (mod.__doc__ or info.name).strip().splitlines()[0]
        extra = {k: getattr(mod, k) for k in OPTIONAL if hasattr(mod, k)}
        make = mod.particles
        if "window" not in inspect.signature(make).parameters:
            make = _cut_to_window(make)
        scenes[info.name] = Scene(info.name, doc, mod.SECTION, make, **extra)
    return scenes


def _cut_to_window(make):
    """particles(case, window) of a scene that makes the whole lattice only."""

    def particles(case, window=None):
        arrays = make(case)
        if window is None:
            return arrays
        w = window_of(window)
        i = line_index(case, arrays[0], arrays[1], w.axis)
        keep = (i >= w.i0) & (i < w.i1)
        return tuple(a[keep] for a in arrays)
    return particles


SCENES = _load()


def scene_of(case):
    """The Scene of a case."""
    return SCENES[case.case.scene]


class EmptyScene(ValueError):
    """The scene puts no water on any lattice node; the message names the file and the keys."""


def initial_particles(case, window=None):
    """The particles of the case's scene at t = 0 (before the depth solve) on the whole lattice,
    or on the lines of a lattice.Window: global ids in lattice order over the whole lattice,
    0 .. n - 1 over a window (parsw/parallel/initial.py numbers strips). Raises EmptyScene if
    no lattice node is wet (whole lattice only)."""
    p = make_particles(case, *scene_of(case).particles(case, window))
    if window is None:
        check_not_empty(case, p.n)
    return p


def check_not_empty(case, n):
    """Raise EmptyScene when the scene wets no node (n: all ranks' count) and no side brings
    water."""
    if n == 0 and not _brings_water(case):
        raise EmptyScene(f"{case.path}: [case] scene = {case.case.scene!r}: no lattice node is wet "
                         f"(every depth at most [particles] wet_depth = {case.particles.wet_depth:g} "
                         "m, or covered by obstacles); expected water somewhere in the domain")


def _brings_water(case):
    """Whether a side lets water in (inflow, stage, wave), or a source or rain does
    (parsw/sources.py): then the domain may start dry."""
    d = case.domain
    rain = getattr(case, "rain", None)
    if getattr(case, "sources", None) or getattr(rain, "rate", None) is not None \
            or getattr(rain, "raster", None) is not None:
        return True
    return any(k in ("inflow", "stage", "wave") for k in (d.x_lo, d.x_hi, d.y_lo, d.y_hi))


def rest_level(case):
    """The still-water surface of the case's scene over a non-flat bed (None: no rest state, or
    a flat bed, where there is nothing to balance)."""
    if not (case.bed.shapes or case.bed.dem):
        return None
    return scene_of(case).rest_level(case)


def rest_particles(case, level, window=None):
    """The particles of still water at surface `level` over the case's bed (a lake), on the
    whole lattice or the lines of a lattice.Window."""
    x, y, area = nodes(case, window)
    return make_particles(case, *wet(case, x, y, area, level - bed_of(case)(x, y)))
