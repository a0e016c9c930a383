"""Plane polygons as a case writes them (tuples of (x, y) vertices): whether two edges cross,
the area, the part inside a box. The case's checks use them (parsw/named_tables.py,
parsw/consistency.py); footprints.py has its own, with a tolerance, for polygons read from
files."""


def segments_cross(a, b, c, d):
    """Whether segments a-b and c-d cross at a point inside both (touching is not crossing)."""
    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    return (orient(a, b, c) * orient(a, b, d) < 0) and (orient(c, d, a) * orient(c, d, b) < 0)


def crossing(pts):
    """(i, j) of two edges of polygon pts that cross, or None (a simple polygon)."""
    n = len(pts)
    edges = [(pts[k], pts[(k + 1) % n]) for k in range(n)]
    for i in range(n):
        for j in range(i + 2, n):
            if not (i == 0 and j == n - 1) and segments_cross(*edges[i], *edges[j]):
                return i, j
    return None


def area(pts):
    """Area of polygon pts (shoelace; either orientation)."""
    n = len(pts)
    return 0.5 * abs(sum(pts[i][0] * pts[i - 1][1] - pts[i - 1][0] * pts[i][1] for i in range(n)))


def clip_to_box(pts, x0, x1, y0, y1):
    """Polygon pts clipped to the box [x0, x1] x [y0, y1] (Sutherland-Hodgman: one half-plane
    after the other; for a concave polygon the result may hold zero-width bridges, its area is
    that of the overlap)."""
    planes = [(lambda p: p[0] - x0, 0, x0), (lambda p: x1 - p[0], 0, x1),
              (lambda p: p[1] - y0, 1, y0), (lambda p: y1 - p[1], 1, y1)]
    out = list(pts)
    for inside, axis, value in planes:
        src, out = out, []
        for k, q in enumerate(src):
            p = src[k - 1]
            dp, dq = inside(p), inside(q)
            if (dp >= 0) != (dq >= 0):              # the edge p -> q crosses the line
                t = dp / (dp - dq)
                cut = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]
                cut[axis] = value
                out.append(tuple(cut))
            if dq >= 0:
                out.append(q)
        if not out:
            break
    return out
