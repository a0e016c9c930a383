"""Interior obstacles: solid polygons (buildings, walls) inside a 2D domain (physics.md 6).

Water sees an obstacle through mirror particles: every local particle on the water side of an
edge, within the ghost width of it, gets an image reflected across the edge's line (same m, h,
l; the normal velocity reversed; tensors reflected, R T R with R = I - 2 n n^T), kept where the
image falls inside the polygon. Along a straight edge this is exactly the mirror of a domain
wall; at a corner pointing into the water the images that would land in the water are dropped.
No particle enters an obstacle: one that ended a step inside it, or closer than the wall gap to
its edge, is reflected about the line the gap off the nearest edge (as at the domain walls).
The initial lattice and every redistribution put no particle inside an obstacle.

Geometry only (numpy): the Domain makes the images, the Simulation pushes particles out.
Obstacles thinner than a kernel support (2 l) let the water on both sides see each other."""
import numpy as np


def inside_polygon(v, x, y):
    """Even-odd ray casting: points (arrays x, y) strictly inside polygon v ((k, 2) vertices, any
    orientation; also what parsw/friction.py uses for its zones)."""
    inside = np.zeros(x.shape, dtype=bool)
    xj, yj = v[-1]
    for xi, yi in v:
        cross = (yi > y) != (yj > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = (xj - xi) * (y - yi) / (yj - yi) + xi
        inside ^= cross & (x < xc)
        xj, yj = xi, yi
    return inside


def mirror(line, x, y):
    """Image of points (x, y) across the line through (ax, ay) with unit normal (nx, ny):
    p' = p - 2 ((p - a).n) n."""
    ax, ay, nx, ny = line
    d = (x - ax) * nx + (y - ay) * ny
    return x - 2.0 * d * nx, y - 2.0 * d * ny


class Obstacles:
    """Polygons given as {name: [[x, y], ...]} (at least 3 vertices each, any orientation)."""

    def __init__(self, polygons):
        self.names = list(polygons)
        self.polygons = []
        edges = []
        for k, (name, verts) in enumerate(polygons.items()):
            v = np.asarray(verts, dtype=float)
            area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
            if area < 0:                     # counter-clockwise: outward normal (dy, -dx) / L
                v = v[::-1]
            self.polygons.append(v)
            a, b = v, np.roll(v, -1, axis=0)
            d = b - a
            length = np.hypot(d[:, 0], d[:, 1])
            n = np.column_stack([d[:, 1], -d[:, 0]]) / length[:, None]
            for i in range(v.shape[0]):
                edges.append((a[i, 0], a[i, 1], b[i, 0], b[i, 1], n[i, 0], n[i, 1], length[i], k))
        self.edges = np.array(edges).reshape(-1, 8)

    def __bool__(self):
        return bool(self.polygons)

    def near(self, axis, at, width):
        """Whether any obstacle comes within `width` of the line {axis coordinate = at}."""
        return any(v[:, axis].min() - width < at < v[:, axis].max() + width
                   for v in self.polygons)

    def inside(self, x, y):
        """Points inside any obstacle."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        out = np.zeros(x.shape, dtype=bool)
        for v in self.polygons:
            out |= inside_polygon(v, x, y)
        return out

    def image_groups(self, x, y, width):
        """[(line, src)] for the mirror images: line = (ax, ay, nx, ny) of an edge, src the
        indices of the points within `width` in front of the edge whose image across it lies
        inside that edge's polygon (and of those inside the polygon within `width` behind the
        edge: a particle that crossed during an RK stage is mirrored back, as at a wall)."""
        groups = []
        for ax, ay, bx, by, nx, ny, length, k in self.edges:
            d = (x - ax) * nx + (y - ay) * ny
            tx, ty = (bx - ax) / length, (by - ay) / length
            s = (x - ax) * tx + (y - ay) * ty
            near = np.flatnonzero((np.abs(d) < width) & (s > -width) & (s < length + width))
            if near.size == 0:
                continue
            ix, iy = mirror((ax, ay, nx, ny), x[near], y[near])
            poly = self.polygons[int(k)]
            # in front of the edge with the image behind it, or (mid-step) the other way round
            keep = np.where(d[near] > 0.0, inside_polygon(poly, ix, iy),
                            inside_polygon(poly, x[near], y[near]))
            src = near[keep]
            if src.size:
                groups.append(((ax, ay, nx, ny), src))
        return groups

    def clear(self, x, y, gap):
        """Points outside every obstacle and at least `gap` from its edges (where a lattice
        node may carry water)."""
        _, dist, _ = self.nearest_edge(x, y)
        return ~self.inside(x, y) & (dist >= gap)

    def nearest_edge(self, x, y):
        """(index of the nearest edge, distance to it, signed distance to its line) for each
        point."""
        best = np.full(x.shape, np.inf)
        which = np.zeros(x.shape, dtype=np.int64)
        for e, (ax, ay, bx, by, nx, ny, length, k) in enumerate(self.edges):
            tx, ty = (bx - ax) / length, (by - ay) / length
            s = np.clip((x - ax) * tx + (y - ay) * ty, 0.0, length)
            dist = np.hypot(x - ax - s * tx, y - ay - s * ty)
            closer = dist < best
            best = np.where(closer, dist, best)
            which = np.where(closer, e, which)
        e = self.edges[which]
        return which, best, (x - e[:, 0]) * e[:, 4] + (y - e[:, 1]) * e[:, 5]

    def push_out(self, x, y, vx, vy, gap):
        """Reflect, in place, the points inside an obstacle or closer than `gap` in front of
        its nearest edge about the line `gap` off that edge, with the normal velocity made
        outward. Returns how many were moved."""
        if x.size == 0:
            return 0
        which, dist, d = self.nearest_edge(x, y)
        bad = np.flatnonzero(((dist < gap) & (d < gap)) | self.inside(x, y))
        if bad.size == 0:
            return 0
        e = self.edges[which[bad]]
        nx, ny = e[:, 4], e[:, 5]
        shift = 2.0 * (gap - d[bad])
        x[bad] += shift * nx
        y[bad] += shift * ny
        vn = vx[bad] * nx + vy[bad] * ny
        out = np.abs(vn) - vn                # normal velocity reversed where it points inwards
        vx[bad] += out * nx
        vy[bad] += out * ny
        return bad.size


def obstacles_of(case):
    """The Obstacles of a case (empty in 1D or without [obstacles])."""
    return Obstacles(dict(case.obstacles)) if getattr(case, "obstacles", None) else Obstacles({})
