"""Ghost particles: the plan is built from positions once per RK stage and applied to any fields.

Layout rule: owned particles first, then ghosts: first those received from the left and the right
strip, then the buffer particles of the buffer sides this rank holds (parsw/boundaries.py; their
values by field name: a field is gathered as (array, kind, name) where a buffer is present), then
images made locally by the boundaries (mirror images at walls, shifted copies across
periodic sides), in the order the boundaries are listed, so corners get images of images.

A field is gathered with a *kind* that says how an image transforms it ("px", "py" positions,
"vx", "vy" vector components, "s" scalars, "t" 2x2 tensors as (n, 4) rows, "m" symmetric 2x2
tensors as (n, 3) rows): each image group is one parsw.images.Image (a wall's Wall, a periodic
side's Shift, an obstacle edge's Mirror) with the indices of the local particles it images, and
that object transforms every kind.
"""
from contextlib import nullcontext

import numpy as np

from parsw.images import WIDTHS


class GhostPlan:
    """Which owned particles go to which neighbour strip, and which local particles are imaged by
    which boundary. Built by GhostLayer.plan (parallel/ghosts.py); `gather` fills owned + ghost arrays."""

    def __init__(self, comm, send_left, send_right, n_owned, n_from_left, n_from_right, left, right):
        self.comm = comm
        self.send_left = send_left
        self.send_right = send_right
        self.n_owned = n_owned
        self.n_from_left = n_from_left
        self.n_from_right = n_from_right
        self.left = left
        self.right = right
        self.images = []          # list of (parsw.images.Image, src) applied in order
        # the ring's seam: rows from the left (right) neighbour arrive across the period on the
        # first (last) strip of a ring, shifted by it (parsw.images.Shift), else None
        self.seam_left = None
        self.seam_right = None
        self.buffer = None        # boundaries.Buffer rows after the halo, or None
        self.clock = None         # a parsw.clock.PhaseClock the messages are booked to, or None

    @property
    def n_buffer(self):
        return 0 if self.buffer is None else self.buffer.n

    @property
    def n_halo(self):
        return self.n_from_left + self.n_from_right

    @property
    def n_images(self):
        return sum(src.size for _, src in self.images)

    @property
    def n_local(self):
        return self.n_owned + self.n_halo + self.n_buffer + self.n_images

    def exchange(self, cols):
        """Send rows of the owned (n_owned, k) matrix to the neighbours; return the received rows
        (from the left first, then from the right)."""
        with self.clock("exchange") if self.clock is not None else nullcontext():
            return self._exchange(cols)

    def _exchange(self, cols):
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
        for (_, kind), w in zip(fields, widths):
            if WIDTHS.get(kind) != w:
                raise ValueError(f"a field of kind {kind!r} has {w} columns; expected "
                                 f"{WIDTHS.get(kind)}")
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
        kinds = [kind for _, kind in fields]
        if self.seam_left is not None:             # (views: transformed in place)
            self.seam_left.apply(full[self.n_owned:self.n_owned + self.n_from_left], kinds)
        if self.seam_right is not None:
            self.seam_right.apply(full[self.n_owned + self.n_from_left:n], kinds)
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
        for image, src in self.images:
            block = full[src]
            image.apply(block, kinds)
            full[n:n + src.size] = block
            n += src.size
        out = []
        c = 0
        for (a, kind), w in zip(fields, widths):
            out.append(full[:, c].copy() if w == 1 else full[:, c:c + w].copy())
            c += w
        return out

