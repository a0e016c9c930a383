"""Image particles: how a side or an obstacle edge transforms every kind of field it images.

A wall, a periodic side and an obstacle edge each add images of the particles near them, so that
the water next to them has a full kernel support (walls and edges: mirror images; periodic
sides: the partner side's particles shifted by the period). One object per image kind says how
each field transforms, and the halo exchange (parallel/halo.py), the ghost positions
(parallel/ghosts.py) and point sampling (sampling.py) all use that one object:

  kind      positions p             vectors v      tensors t (2x2)    symmetric m (2x2)
  Mirror    p' = a + R (p - a)      v' = R v       t' = R t R         m' = R m R
  Shift     p' = p + s e_axis       v' = v         t' = t             m' = m
with R = I - 2 n n^T the reflection across the line through a with unit normal n. A wall across
axis k is the line {x_k = at}: R = diag(-1, 1) (k = 0) or diag(1, -1) (k = 1), so the normal
component of a vector changes sign and the off-diagonals of t and m change sign; its positions are
2 at - x_k (exact, the same float as the mirror written out).

Fields are laid out as columns of a block by kind (halo.GhostPlan.gather):
  "px", "py"  positions      "vx", "vy"  vector components      "s"  scalars (copied)
  "t"         2x2 tensors as (n, 4) rows xx, xy, yx, yy
  "m"         symmetric 2x2 tensors as (n, 3) rows xx, xy, yy
"""
import numpy as np

WIDTHS = {"px": 1, "py": 1, "vx": 1, "vy": 1, "s": 1, "t": 4, "m": 3}


def mirror(line, x, y):
    """Image of points (x, y) across the line through (ax, ay) with unit normal (nx, ny):
    p' = p - 2 ((p - a).n) n."""
    ax, ay, nx, ny = line
    d = (x - ax) * nx + (y - ay) * ny
    return x - 2.0 * d * nx, y - 2.0 * d * ny


class Image:
    """One image transform. Subclasses give positions, vectors, tensors and matrices; `apply`
    transforms a block of columns laid out by kind."""

    def positions(self, x, y):
        """(x', y') of the images of points (x, y); a component given as None stays None."""
        raise NotImplementedError

    def vectors(self, u, v):
        """(u', v') of a vector field's components (None: not present)."""
        raise NotImplementedError

    def tensors(self, t):
        """Images of 2x2 tensors, (n, 4) rows xx, xy, yx, yy."""
        raise NotImplementedError

    def matrices(self, m):
        """Images of symmetric 2x2 tensors, (n, 3) rows xx, xy, yy."""
        raise NotImplementedError

    def apply(self, block, kinds):
        """Transform the rows of `block` in place; kinds: the kind of each field in column order
        (a "t" takes 4 columns, an "m" 3, every other kind 1)."""
        cols = {}
        c = 0
        for kind in kinds:
            if kind in ("t", "m"):
                sl = slice(c, c + WIDTHS[kind])
                block[:, sl] = (self.tensors if kind == "t" else self.matrices)(block[:, sl])
            elif kind != "s":
                cols.setdefault(kind, []).append(c)
            c += WIDTHS[kind]
        for a, b, f in (("px", "py", self.positions), ("vx", "vy", self.vectors)):
            ia, ib = cols.get(a, []), cols.get(b, [])
            self._need(ia, ib)
            for k in range(max(len(ia), len(ib))):
                ca = ia[k] if k < len(ia) else None
                cb = ib[k] if k < len(ib) else None
                u, v = f(None if ca is None else block[:, ca], None if cb is None else block[:, cb])
                if ca is not None:
                    block[:, ca] = u
                if cb is not None:
                    block[:, cb] = v

    def _need(self, ia, ib):
        """Whether fields given without their other component can be imaged (a line mirror
        mixes the two)."""


class Mirror(Image):
    """Reflection across the line through (ax, ay) with unit normal (nx, ny): an obstacle edge."""

    def __init__(self, line):
        self.line = tuple(float(v) for v in line)
        nx, ny = self.line[2], self.line[3]
        self.r = np.array([[1.0 - 2.0 * nx * nx, -2.0 * nx * ny],
                           [-2.0 * nx * ny, 1.0 - 2.0 * ny * ny]])

    def _need(self, ia, ib):
        if len(ia) != len(ib):
            raise ValueError("an obstacle image needs both components of a position or vector")

    def positions(self, x, y):
        return mirror(self.line, x, y)

    def vectors(self, u, v):
        """A vector: the mirror through the origin, v - 2 (v.n) n."""
        return mirror((0.0, 0.0, self.line[2], self.line[3]), u, v)

    def tensors(self, t):
        r = self.r
        return (r @ t.reshape(-1, 2, 2) @ r).reshape(-1, 4)

    def matrices(self, m):
        r = self.r
        t = np.stack([np.stack([m[:, 0], m[:, 1]], -1), np.stack([m[:, 1], m[:, 2]], -1)], -2)
        t = r @ t @ r
        return np.column_stack([t[:, 0, 0], t[:, 0, 1], t[:, 1, 1]])


class Wall(Image):
    """Reflection across the wall {x_axis = at}: the mirror with n = e_axis, written out."""

    def __init__(self, axis, at):
        self.axis, self.at = int(axis), float(at)

    def positions(self, x, y):
        if self.axis == 0:
            return (None if x is None else 2.0 * self.at - x), y
        return x, (None if y is None else 2.0 * self.at - y)

    def vectors(self, u, v):
        if self.axis == 0:
            return (None if u is None else -u), v
        return u, (None if v is None else -v)

    def tensors(self, t):
        out = t.copy()
        out[:, 1] = -t[:, 1]
        out[:, 2] = -t[:, 2]
        return out

    def matrices(self, m):
        out = m.copy()
        out[:, 1] = -m[:, 1]
        return out


class Shift(Image):
    """Translation by `offset` along the axis: the images of a periodic pair."""

    def __init__(self, axis, offset):
        self.axis, self.offset = int(axis), float(offset)

    def positions(self, x, y):
        if self.axis == 0:
            return (None if x is None else x + self.offset), y
        return x, (None if y is None else y + self.offset)

    def vectors(self, u, v):
        return u, v

    def tensors(self, t):
        return t

    def matrices(self, m):
        return m
