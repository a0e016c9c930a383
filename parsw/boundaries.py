"""Boundaries: the sides of the domain and the interior obstacles. Each side is one object of a
small set of kinds (Wall, Open, Periodic), owning what that kind of side does: the boundary images
it adds to the ghosts (Domain.ghost_plan asks it) and what it does to particles after a step
(reflection off a wall, the periodic wrap). `Boundaries.confine` is that after-step work for all
sides and obstacles.

Sides come from `[domain] x_lo, x_hi` and, in 2D, `y_sides` (both y sides)."""
import numpy as np


class Side:
    """One side: axis 0 (x) or 1 (y), end 0 (low) or 1 (high), at the coordinate `at`."""
    kind = None

    def __init__(self, axis, end, at):
        self.axis, self.end, self.at = axis, end, float(at)

    def image_group(self, width):
        """(axis, kind, offset, select) of the images this side adds to ghosts `width` deep, or
        None: select(x, y) -> the indices of the local particles to image (halo.GhostPlan)."""
        return None

    def reflect(self, p, gap):
        """Move owned particles that crossed the side or came closer than `gap` back in."""

    def wrap(self, p):
        """Bring particles that left through a periodic side in through its partner."""


class Open(Side):
    """Water runs on past the side (a truncated kernel; particles that leave are no longer
    confined, and leave the strips' range)."""
    kind = "open"


class Wall(Side):
    """A reflecting wall: mirror images of the particles within reach, and no particle closer
    than the wall gap (a particle pressed on its own image would see h ~ (C / d)^d diverge)."""
    kind = "wall"

    def image_group(self, width):
        at, axis = self.at, self.axis
        if self.end == 0:
            return axis, "wall", at, lambda a, b: np.flatnonzero((a, b)[axis] < at + width)
        return axis, "wall", at, lambda a, b: np.flatnonzero((a, b)[axis] > at - width)

    def reflect(self, p, gap):
        """A particle that ended a step closer than `gap` (a quarter of the initial spacing;
        lattice particles start half a spacing off the wall) is reflected about the line `gap`
        inside the wall, with its normal velocity pointing inwards."""
        pos, vel = ("x", "vx") if self.axis == 0 else ("y", "vy")
        c, v = getattr(p, pos), getattr(p, vel)
        if self.end == 0:
            out = c < self.at + gap
            if out.any():
                setattr(p, pos, np.where(out, 2.0 * (self.at + gap) - c, c))
                setattr(p, vel, np.where(out, np.abs(v), v))
        else:
            out = c > self.at - gap
            if out.any():
                setattr(p, pos, np.where(out, 2.0 * (self.at - gap) - c, c))
                setattr(p, vel, np.where(out, -np.abs(v), v))


class Periodic(Side):
    """One of a periodic pair [lo, hi): water leaving through one side enters through the other.
    Its images are the partner side's particles shifted by the period (along x with several
    ranks the strips form a ring instead: Domain)."""
    kind = "periodic"

    def __init__(self, axis, end, lo, hi):
        super().__init__(axis, end, (lo, hi)[end])
        self.lo, self.hi = float(lo), float(hi)
        self.period = self.hi - self.lo

    def image_group(self, width):
        lo, hi, axis = self.lo, self.hi, self.axis
        if self.end == 0:
            return axis, "periodic", self.period, \
                lambda a, b: np.flatnonzero((a, b)[axis] < lo + width)
        return axis, "periodic", -self.period, \
            lambda a, b: np.flatnonzero((a, b)[axis] >= hi - width)

    def wrap(self, p):
        if self.end == 0:                 # once per pair
            pos = "x" if self.axis == 0 else "y"
            setattr(p, pos, self.lo + np.mod(getattr(p, pos) - self.lo, self.period))


SIDE_KINDS = {"wall": Wall, "open": Open, "periodic": Periodic}


class Boundaries:
    """The sides (x_lo, x_hi; y_lo, y_hi in 2D, else None) and the interior obstacles
    (parsw.obstacles.Obstacles or None) of a case."""

    def __init__(self, x_lo, x_hi, y_lo=None, y_hi=None, obstacles=None, gap=0.0):
        self.x_lo, self.x_hi, self.y_lo, self.y_hi = x_lo, x_hi, y_lo, y_hi
        self.obstacles = obstacles
        self.gap = gap

    @property
    def sides(self):
        return [s for s in (self.x_lo, self.x_hi, self.y_lo, self.y_hi) if s is not None]

    @property
    def x_period(self):
        """(x_lo, x_hi) when the x ends are periodic, else None."""
        return (self.x_lo.lo, self.x_lo.hi) if self.x_lo.kind == "periodic" else None

    @property
    def y_range(self):
        return (self.y_lo.at, self.y_hi.at) if self.y_lo is not None else (0.0, 0.0)

    def image_groups(self, rank, size, width):
        """The boundary image groups this rank adds to its ghosts, in order: the x sides it holds
        (x_lo on the first strip, x_hi on the last; periodic x images only on a single rank,
        the ring of strips does it otherwise), then the y sides (every strip)."""
        groups = []
        for side in (self.x_lo, self.x_hi):
            holds = rank == 0 if side.end == 0 else rank == size - 1
            if side.kind == "periodic":
                holds = size == 1
            if holds and (g := side.image_group(width)) is not None:
                groups.append(g)
        for side in (self.y_lo, self.y_hi):
            if side is not None and (g := side.image_group(width)) is not None:
                groups.append(g)
        return groups

    def confine(self, p):
        """After a step: walls reflect, obstacles push out the particles in or too close to them,
        periodic sides wrap (y, then x)."""
        for side in self.sides:
            side.reflect(p, self.gap)
        if self.obstacles:
            self.obstacles.push_out(p.x, p.y, p.vx, p.vy, self.gap)
        for side in (self.y_lo, self.x_lo):
            if side is not None:
                side.wrap(p)


def boundaries_of(case):
    """The Boundaries of a case ([domain] sides, [obstacles], the wall gap)."""
    from parsw.lattice import wall_gap
    from parsw.obstacles import obstacles_of
    d = case.domain
    x0, x1 = d.x

    def side(kind, axis, end, lo, hi):
        if kind == "periodic":
            return Periodic(axis, end, lo, hi)
        return SIDE_KINDS[kind](axis, end, (lo, hi)[end])

    x_lo, x_hi = side(d.x_lo, 0, 0, x0, x1), side(d.x_hi, 0, 1, x0, x1)
    y_lo = y_hi = None
    if case.case.dim == 2:
        y0, y1 = d.y
        y_lo, y_hi = side(d.y_sides, 1, 0, y0, y1), side(d.y_sides, 1, 1, y0, y1)
    return Boundaries(x_lo, x_hi, y_lo, y_hi, obstacles_of(case), wall_gap(case))
