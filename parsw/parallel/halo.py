"""Ghost particles: the plan is built from positions once per RK stage and applied to any fields.

Layout rule: owned particles first, then ghosts: first those received from the left and the right
strip, then the buffer particles of the buffer sides this rank holds (parsw/boundaries.py; their
values by field name: a field is gathered as (array, kind, name) where a buffer is present), then
images made locally by the boundaries (mirror images at walls, shifted copies across
periodic sides), in the order the boundaries are listed, so corners get images of images.

A field is gathered with a *kind* that says how boundaries transform it:
  "px", "py"  positions (reflected about a wall, shifted across a periodic side)
  "vx", "vy"  vector components (the normal one changes sign at a wall)
  "s"         scalars (copied)
  "t"         2x2 tensors as (n, 4) rows xx, xy, yx, yy (off-diagonals change sign at a wall)
  "m"         symmetric 2x2 tensors as (n, 3) rows xx, xy, yy (xy changes sign at a wall)
An obstacle edge (parsw/obstacles.py) images across a line of any direction, (ax, ay, nx, ny):
positions and vectors reflected, p' = p - 2 ((p - a).n) n, v' = v - 2 (v.n) n, tensors R T R with
R = I - 2 n n^T; "px" needs "py" and "vx" needs "vy" in the same gather.
"""
import numpy as np

from parsw.obstacles import mirror

# one boundary image group: (axis 0|1, "wall"|"periodic", position or shift, source indices)
_NORMAL = {0: ("px", "vx"), 1: ("py", "vy")}


class GhostPlan:
    """Which owned particles go to which neighbour strip, and which local particles are imaged by
    which boundary. Built by Domain.ghost_plan; `gather` fills owned + ghost arrays."""

    def __init__(self, comm, send_left, send_right, n_owned, n_from_left, n_from_right, left, right):
        self.comm = comm
        self.send_left = send_left
        self.send_right = send_right
        self.n_owned = n_owned
        self.n_from_left = n_from_left
        self.n_from_right = n_from_right
        self.left = left
        self.right = right
        self.images = []          # list of (axis, kind, offset, src) applied in order
        self.shift_left = 0.0     # added to the position along the strips of rows from the left
                                  # (periodic along them, rank 0: -L)
        self.shift_right = 0.0    # ... from the right (periodic, last rank: +L)
        self.shift_kind = "px"    # the position they shift: "px" (strips along x) or "py"
        self.buffer = None        # boundaries.Buffer rows after the halo, or None

    @property
    def n_buffer(self):
        return 0 if self.buffer is None else self.buffer.n

    @property
    def n_halo(self):
        return self.n_from_left + self.n_from_right

    @property
    def n_images(self):
        return sum(src.size for _, _, _, src in self.images)

    @property
    def n_local(self):
        return self.n_owned + self.n_halo + self.n_buffer + self.n_images

    def exchange(self, cols):
        """Send rows of the owned (n_owned, k) matrix to the neighbours; return the received rows
        (from the left first, then from the right)."""
        k = cols.shape[1]
        from_left = np.empty((self.n_from_left, k))
        from_right = np.empty((self.n_from_right, k))
        comm = self.comm
        reqs = []
        if self.left is not None:
            reqs.append(comm.Irecv(from_left, source=self.left, tag=11))
        if self.right is not None:
            reqs.append(comm.Irecv(from_right, source=self.right, tag=12))
        bufs = []
        if self.left is not None:
            b = np.ascontiguousarray(cols[self.send_left])
            bufs.append(b)
            reqs.append(comm.Isend(b, dest=self.left, tag=12))
        if self.right is not None:
            b = np.ascontiguousarray(cols[self.send_right])
            bufs.append(b)
            reqs.append(comm.Isend(b, dest=self.right, tag=11))
        if reqs:
            type(reqs[0]).Waitall(reqs)
        return np.concatenate([from_left, from_right])

    def gather(self, *fields):
        """fields: (array over owned [n] or [n, 4], kind) pairs, or (array, kind, name) triples
        (the name picks the buffer particles' values; needed where a buffer is present).
        Returns the arrays over owned + ghosts, in the same order."""
        names = [f[2] if len(f) > 2 else None for f in fields]
        fields = [f[:2] for f in fields]
        widths = [1 if a.ndim == 1 else a.shape[1] for a, _ in fields]
        cols = np.empty((self.n_owned, sum(widths)))
        c = 0
        for (a, _), w in zip(fields, widths):
            cols[:, c:c + w] = a[:self.n_owned].reshape(self.n_owned, w)
            c += w
        recv = self.exchange(cols) if (self.left is not None or self.right is not None) \
            else np.empty((0, cols.shape[1]))
        full = np.empty((self.n_local, cols.shape[1]))
        full[:self.n_owned] = cols
        n = self.n_owned + self.n_halo
        full[self.n_owned:n] = recv
        if self.shift_left != 0.0 or self.shift_right != 0.0:
            c = 0
            for (_, kind), w in zip(fields, widths):
                if kind == self.shift_kind:
                    full[self.n_owned:self.n_owned + self.n_from_left, c] += self.shift_left
                    full[self.n_owned + self.n_from_left:n, c] += self.shift_right
                c += w
        nb = self.n_buffer
        if nb:
            c = 0
            for name, w in zip(names, widths):
                if name is None:
                    raise ValueError("a field gathered with buffer particles present needs a name")
                v = self.buffer.x if name == "x" else self.buffer.y if name == "y" \
                    else self.buffer.values[name]
                full[n:n + nb, c:c + w] = v.reshape(nb, w)
                c += w
            n += nb
        kinds = []
        for (_, kind), w in zip(fields, widths):
            kinds += [kind] * w
        for axis, bkind, offset, src in self.images:
            block = full[src]
            if bkind == "line":
                _reflect_line(block, fields, widths, offset)
                full[n:n + src.size] = block
                n += src.size
                continue
            pos, vel = _NORMAL[axis]
            c = 0
            for (a, kind), w in zip(fields, widths):
                if kind == pos:
                    block[:, c] = (2.0 * offset - block[:, c]) if bkind == "wall" else block[:, c] + offset
                elif kind == vel and bkind == "wall":
                    block[:, c] = -block[:, c]
                elif kind == "t" and bkind == "wall":
                    block[:, c + 1] = -block[:, c + 1]
                    block[:, c + 2] = -block[:, c + 2]
                elif kind == "m" and bkind == "wall":
                    block[:, c + 1] = -block[:, c + 1]
                c += w
            full[n:n + src.size] = block
            n += src.size
        out = []
        c = 0
        for (a, kind), w in zip(fields, widths):
            out.append(full[:, c].copy() if w == 1 else full[:, c:c + w].copy())
            c += w
        return out


def _reflect_line(block, fields, widths, line):
    """Reflect the rows of `block` (columns laid out as fields/widths) across the line through
    (ax, ay) with unit normal (nx, ny), in place."""
    nx, ny = line[2], line[3]
    cols = {}
    c = 0
    for (_, kind), w in zip(fields, widths):
        cols.setdefault(kind, c)
        c += w
    if ("px" in cols) != ("py" in cols) or ("vx" in cols) != ("vy" in cols):
        raise ValueError("an obstacle image needs both components of a position or vector")
    if "px" in cols:
        i, j = cols["px"], cols["py"]
        block[:, i], block[:, j] = mirror(line, block[:, i], block[:, j])
    if "vx" in cols:                 # a vector: the mirror through the origin
        i, j = cols["vx"], cols["vy"]
        block[:, i], block[:, j] = mirror((0.0, 0.0, nx, ny), block[:, i], block[:, j])
    r = np.array([[1.0 - 2.0 * nx * nx, -2.0 * nx * ny], [-2.0 * nx * ny, 1.0 - 2.0 * ny * ny]])
    c = 0
    for (_, kind), w in zip(fields, widths):
        if kind == "t":              # rows xx, xy, yx, yy
            t = block[:, c:c + 4].reshape(-1, 2, 2)
            block[:, c:c + 4] = (r @ t @ r).reshape(-1, 4)
        elif kind == "m":            # rows xx, xy, yy (symmetric)
            m = block[:, c:c + 3]
            t = np.stack([np.stack([m[:, 0], m[:, 1]], -1), np.stack([m[:, 1], m[:, 2]], -1)], -2)
            t = r @ t @ r
            block[:, c] = t[:, 0, 0]
            block[:, c + 1] = t[:, 0, 1]
            block[:, c + 2] = t[:, 1, 1]
        c += w
