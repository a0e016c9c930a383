"""The plain sides of the domain: wall, periodic and open (the buffer sides: parsw/buffers.py).
Each owns what it does: the images it adds to the ghosts (Side.image_group, its transform a
parsw.images.Image), what it does to particles after a step (reflection, the periodic wrap) and
its images in point sampling (Side.sample_images)."""
import numpy as np

from parsw import images


class Side:
    """One side: axis 0 (x) or 1 (y), end 0 (low) or 1 (high), at the coordinate `at`."""
    kind = None

    def __init__(self, axis, end, at):
        self.axis, self.end, self.at = axis, end, float(at)

    def image_group(self, width):
        """(image, select) of the images this side adds to ghosts `width` deep, or None: image
        the parsw.images.Image that transforms every field, select(x, y) -> the indices of the
        local particles it images (parallel/ghosts.py)."""
        return None

    def image(self):
        """This side's image transform (None: it makes no images)."""
        return None

    def reflect(self, p, gap):
        """Move owned particles that crossed the side or came closer than `gap` back in."""

    def wrap(self, p):
        """Bring particles that left through a periodic side in through its partner."""

    @staticmethod
    def sample_images(pts, axis, end, lo, hi, cell):
        """Images this kind of side adds in point sampling (parsw/sampling.py) to the points
        pts = [source index, x, y, sign of vx, sign of vy(, inverse metric)] within `cell` of
        it: none."""
        return pts


class Open(Side):
    """Water runs on past the side (a truncated kernel; particles that leave are no longer
    confined, and leave the strips' range)."""
    kind = "open"


class Wall(Side):
    """A reflecting wall: mirror images of the particles within reach, and no particle closer
    than the wall gap (a particle pressed on its own image would see h ~ (C / d)^d diverge)."""
    kind = "wall"

    def image(self):
        return images.Wall(self.axis, self.at)

    def image_group(self, width):
        at, axis = self.at, self.axis
        if self.end == 0:
            return self.image(), lambda a, b: np.flatnonzero((a, b)[axis] < at + width)
        return self.image(), lambda a, b: np.flatnonzero((a, b)[axis] > at - width)

    @staticmethod
    def sample_images(pts, axis, end, lo, hi, cell):
        """Mirror images (the wall's image: the normal velocity's sign flipped): a gauge by a
        wall reads the full depth, not the half-support sum."""
        at = (lo, hi)[end]
        a = pts[1 + axis]
        near = np.flatnonzero(a < at + cell) if end == 0 else np.flatnonzero(a > at - cell)
        return _images(pts, near, images.Wall(axis, at))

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

    def image(self):
        """The images of the particles by this side: the partner's side, across the period."""
        return images.Shift(self.axis, self.period if self.end == 0 else -self.period)

    def image_group(self, width):
        lo, hi, axis = self.lo, self.hi, self.axis
        if self.end == 0:
            return self.image(), lambda a, b: np.flatnonzero((a, b)[axis] < lo + width)
        return self.image(), lambda a, b: np.flatnonzero((a, b)[axis] >= hi - width)

    @staticmethod
    def sample_images(pts, axis, end, lo, hi, cell):
        """Shifted copies across the pair (once, from the low side)."""
        if end == 1:
            return pts
        a = pts[1 + axis]
        period = hi - lo
        near_lo, near_hi = np.flatnonzero(a < lo + cell), np.flatnonzero(a > hi - cell)
        pts = _images(pts, near_lo, images.Shift(axis, period))
        return _images(pts, near_hi, images.Shift(axis, -period))

    def wrap(self, p):
        if self.end == 0:                 # once per pair
            pos = "x" if self.axis == 0 else "y"
            setattr(p, pos, self.lo + np.mod(getattr(p, pos) - self.lo, self.period))


def _images(pts, near, image):
    """pts = [source index, x, y, sx, sy(, minv)] with the images of the entries `near`
    appended: their positions, their velocity signs (sx, sy: a vector) and, where given, their
    kernels' inverse metrics (minv, (n, 3) rows xx, xy, yy) transformed by `image`."""
    ix, iy = image.positions(pts[1][near], pts[2][near])
    sx, sy = image.vectors(pts[3][near], pts[4][near])
    new = [pts[0][near], ix, iy, sx, sy] + ([image.matrices(pts[5][near])] if len(pts) > 5 else [])
    return [np.concatenate([a, b]) for a, b in zip(pts, new)]
