"""Interior obstacles: solid polygons (buildings, walls) inside a 2D domain (physics.md 6).

Water sees an obstacle through mirror particles: every local particle on the water side of an
edge, within the ghost width of it, gets an image reflected across the edge's line (same m, h,
l; the normal velocity reversed; tensors reflected, R T R with R = I - 2 n n^T), kept where the
image falls inside the polygon. Along a straight edge this is exactly the mirror of a domain
wall; at a corner pointing into the water the images that would land in the water are dropped.
No particle enters an obstacle: one that ended a step inside it, or closer than the wall gap to
its edge, is reflected about the line the gap off the nearest edge (as at the domain walls).
The initial lattice and every redistribution put no particle inside an obstacle.

Geometry only (numpy): the ghost layer makes the images (parsw/images.py: Mirror, one per edge
line), the Simulation pushes particles out.
Obstacles thinner than a kernel support (2 l) let the water on both sides see each other."""
import numpy as np


def inside_polygon(v, x, y):
    """Even-odd ray casting: points (arrays x, y) strictly inside polygon v ((k, 2) vertices, any
    orientation; also what parsw/friction.py uses for its zones)."""
    inside = np.zeros(x.shape, dtype=bool)
    xj, yj = v[-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        for xi, yi in v:
            cross = (yi > y) != (yj > y)
            xc = (xj - xi) * (y - yi) / (yj - yi) + xi
            inside ^= cross & (x < xc)
            xj, yj = xi, yi
    return inside


class Obstacles:
    """Polygons given as {name: [[x, y], ...]} (at least 3 vertices each, any orientation).

    Every query looks at a polygon's edges only for the points inside its bounding box grown by
    the query's reach (the points sorted by x once per query where there are many polygons), so
    that a town of buildings costs about what the points near them cost, not points x edges."""

    SORT_FROM = 8        # polygons from which the points are sorted by x to find each box's

    def __init__(self, polygons):
        self.names = list(polygons)
        self.polygons = []
        edges = []
        self.first = []                      # index of each polygon's first edge
        for k, (name, verts) in enumerate(polygons.items()):
            v = np.asarray(verts, dtype=float)
            area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
            if area < 0:                     # counter-clockwise: outward normal (dy, -dx) / L
                v = v[::-1]
            self.polygons.append(v)
            self.first.append(len(edges))
            a, b = v, np.roll(v, -1, axis=0)
            d = b - a
            length = np.hypot(d[:, 0], d[:, 1])
            n = np.column_stack([d[:, 1], -d[:, 0]]) / length[:, None]
            for i in range(v.shape[0]):
                edges.append((a[i, 0], a[i, 1], b[i, 0], b[i, 1], n[i, 0], n[i, 1], length[i], k))
        self.edges = np.array(edges).reshape(-1, 8)
        self.first.append(len(edges))
        self.box = np.array([[v[:, 0].min(), v[:, 0].max(), v[:, 1].min(), v[:, 1].max()]
                             for v in self.polygons]).reshape(-1, 4)

    def __bool__(self):
        return bool(self.polygons)

    def _near_box(self, x, y, reach):
        """[(k, indices of the points within `reach` of polygon k's bounding box)] for the
        polygons with any such point."""
        out = []
        if x.size == 0:
            return out
        if len(self.polygons) >= self.SORT_FROM:
            order = np.argsort(x, kind="stable")
            xs = x[order]
            for k, (x0, x1, y0, y1) in enumerate(self.box):
                a, b = np.searchsorted(xs, [x0 - reach, x1 + reach])
                if a == b:
                    continue
                idx = order[a:b]
                yy = y[idx]
                idx = np.sort(idx[(yy >= y0 - reach) & (yy <= y1 + reach)])
                if idx.size:
                    out.append((k, idx))
            return out
        for k, (x0, x1, y0, y1) in enumerate(self.box):
            idx = np.flatnonzero((x >= x0 - reach) & (x <= x1 + reach) & (y >= y0 - reach)
                                 & (y <= y1 + reach))
            if idx.size:
                out.append((k, idx))
        return out

    def near(self, axis, at, width):
        """Whether any obstacle comes within `width` of the line {axis coordinate = at}."""
        lo, hi = self.box[:, 2 * axis], self.box[:, 2 * axis + 1]
        return bool(np.any((lo - width < at) & (at < hi + width)))

    def inside(self, x, y):
        """Points inside any obstacle."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        out = np.zeros(x.shape, dtype=bool)
        fx, fy, flat = x.ravel(), y.ravel(), out.reshape(-1)
        for k, idx in self._near_box(fx, fy, 0.0):
            flat[idx] |= inside_polygon(self.polygons[k], fx[idx], fy[idx])
        return out

    def image_groups(self, x, y, width):
        """[(line, src)] for the mirror images: line = (ax, ay, nx, ny) of an edge, src the
        indices of the points within `width` in front of the edge whose image across it lies
        inside that edge's polygon (and of those inside the polygon within `width` behind the
        edge: a particle that crossed during an RK stage is mirrored back, as at a wall).
        In the order of the edges."""
        groups = []
        # a point within width of an edge's line and of its span is within sqrt(2) width of
        # the edge's bounding box
        for k, cand in self._near_box(x, y, 1.5 * width):
            found = []                                   # (edges, points) near them
            for eidx, pts in self._blocks(k, cand, x, y, 1.5 * width):
                e = self.edges[eidx]
                ax, ay, bx, by, nx, ny, length = (e[:, i] for i in range(7))
                cx, cy = x[pts][:, None], y[pts][:, None]       # (points, edges)
                d = (cx - ax) * nx + (cy - ay) * ny
                s = ((cx - ax) * (bx - ax) + (cy - ay) * (by - ay)) / length
                j, at = np.nonzero(((np.abs(d) < width) & (s > -width)
                                    & (s < length + width)).T)
                if j.size:
                    found.append((eidx[j], pts[at], d[at, j]))
            if not found:
                continue
            edge = np.concatenate([f[0] for f in found])
            src = np.concatenate([f[1] for f in found])
            dd = np.concatenate([f[2] for f in found])
            # in front of the edge with the image behind it, or (mid-step) the other way round:
            # one point-in-polygon test for all the polygon's edges
            e = self.edges[edge]
            px, py = x[src], y[src]
            ix, iy = px - 2.0 * dd * e[:, 4], py - 2.0 * dd * e[:, 5]
            keep = inside_polygon(self.polygons[k], np.where(dd > 0.0, ix, px),
                                  np.where(dd > 0.0, iy, py))
            edge, src = edge[keep], src[keep]
            order = np.argsort(edge, kind="stable")      # by edge, each edge's points in order
            edge, src = edge[order], src[order]
            cut = np.flatnonzero(np.diff(edge)) + 1
            for j, part in zip(edge[np.concatenate([[0], cut])] if edge.size else [],
                               np.split(src, cut)):
                ax, ay, _, _, nx, ny, _, _ = self.edges[j]
                groups.append(((ax, ay, nx, ny), np.sort(part)))
        return groups

    BLOCK = 1 << 18      # (points x edges) of one array operation at most

    def _blocks(self, k, cand, x, y, reach):
        """(edge indices, point indices) covering the edges of polygon k and the points `cand`
        within `reach` of them: all at once where that is small, else edge by edge, each with
        the points within `reach` of its own bounding box (the points sorted by x once)."""
        e0, e1 = self.first[k], self.first[k + 1]
        if (e1 - e0) * cand.size <= self.BLOCK:
            yield np.arange(e0, e1), cand
            return
        order = np.argsort(x[cand], kind="stable")
        pts = cand[order]
        xs, ys = x[pts], y[pts]
        for j in range(e0, e1):
            ax, ay, bx, by = self.edges[j, :4]
            a, b = np.searchsorted(xs, [min(ax, bx) - reach, max(ax, bx) + reach])
            if a == b:
                continue
            yy = ys[a:b]
            near = pts[a:b][(yy >= min(ay, by) - reach) & (yy <= max(ay, by) + reach)]
            if near.size:
                yield np.array([j]), np.sort(near)

    def clear(self, x, y, gap):
        """Points outside every obstacle and at least `gap` from its edges (where a lattice
        node may carry water)."""
        _, dist, _ = self.nearest_edge(x, y, reach=gap)
        return ~self.inside(x, y) & (dist >= gap)

    def nearest_edge(self, x, y, reach=np.inf):
        """(index of the nearest edge, distance to it, signed distance to its line) for each
        point; with a finite `reach`, only the edges of the polygons whose bounding box is within
        `reach` of the point are looked at (a point farther from all of them: distance inf)."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        best = np.full(x.shape, np.inf)
        which = np.zeros(x.shape, dtype=np.int64)
        if np.isfinite(reach):
            parts = self._near_box(x, y, reach)
            blocks = ((k, b) for k, idx in parts for b in self._blocks(k, idx, x, y, reach))
        else:                       # every edge: in blocks of edges that fit BLOCK
            every = np.arange(x.size)
            step = max(1, self.BLOCK // max(x.size, 1))
            blocks = ((k, (np.arange(a, min(a + step, self.first[k + 1])), every))
                      for k in range(len(self.polygons))
                      for a in range(self.first[k], self.first[k + 1], step))
        for _, (eidx, idx) in blocks:
            e = self.edges[eidx]
            ax, ay, bx, by, length = e[:, 0], e[:, 1], e[:, 2], e[:, 3], e[:, 6]
            px, py = x[idx][:, None], y[idx][:, None]            # (points, edges)
            tx, ty = (bx - ax) / length, (by - ay) / length
            s = np.clip((px - ax) * tx + (py - ay) * ty, 0.0, length)
            dist = np.hypot(px - ax - s * tx, py - ay - s * ty)
            j = np.argmin(dist, axis=1)                          # the first of equal ones
            dj = dist[np.arange(j.size), j]
            b = best[idx]
            closer = dj < b                                      # (earlier edges win ties)
            best[idx] = np.where(closer, dj, b)
            which[idx] = np.where(closer, eidx[j], which[idx])
        e = self.edges[which]
        return which, best, (x - e[:, 0]) * e[:, 4] + (y - e[:, 1]) * e[:, 5]

    def push_out(self, x, y, vx, vy, gap):
        """Reflect, in place, the points inside an obstacle or closer than `gap` in front of
        its nearest edge about the line `gap` off that edge, with the normal velocity made
        outward. Returns how many were moved."""
        if x.size == 0:
            return 0
        which, dist, d = self.nearest_edge(x, y, reach=gap)
        into = self.inside(x, y)
        if into.any():                       # the nearest edge of all, as for a deep point
            w, di, dd = self.nearest_edge(x[into], y[into])
            which[into], dist[into], d[into] = w, di, dd
        bad = np.flatnonzero(((dist < gap) & (d < gap)) | into)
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
