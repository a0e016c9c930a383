"""Particles: a struct of arrays over the owned particles of one rank.

FIELDS lists every per-particle field once, with its dtype and SI unit (d = 1 in a channel, 2 in
planform). All fields migrate with their particle; ghosts are built per stage by the GhostPlan
and live only in the local arrays of the physics evaluation."""
import numpy as np

FIELDS = {
    # name: (dtype, unit, meaning)
    "x": (np.float64, "m", "position along the channel"),
    "y": (np.float64, "m", "position across (0 in 1D)"),
    "vx": (np.float64, "m/s", "depth-averaged velocity, x"),
    "vy": (np.float64, "m/s", "depth-averaged velocity, y"),
    "volume": (np.float64, "m^(d+1)", "water volume of the column m = w h, constant (the paper's "
               "particle mass over the density; `mass` in files before 2026-12)"),
    "hsml_coef": (np.float64, "m^((d+1)/d)", "C = l0 h0^(1/d), so that l = C h^(-1/d)"),
    "depth": (np.float64, "m", "water depth h by summation"),
    "hsml": (np.float64, "m", "smoothing length l"),
    "alpha": (np.float64, "m", "-sum_j m_j r_ij dW/dr (Newton-Raphson derivative term)"),
    "mxx": (np.float64, "-", "kernel shape metric M = A A^T (det 1), xx; 1 for the circular kernel"),
    "mxy": (np.float64, "-", "kernel shape metric, xy; 0 for the circular kernel"),
    "myy": (np.float64, "-", "kernel shape metric, yy; 1 for the circular kernel"),
    "gid": (np.int64, "-", "global particle id, unique over all ranks"),
}


class Particles:
    """Owned particles of one rank: `p.x`, `p.depth`, ... are numpy arrays of length p.n."""

    def __init__(self, **arrays):
        n = None
        for name, (dtype, _, _) in FIELDS.items():
            a = np.ascontiguousarray(arrays.pop(name), dtype=dtype)
            if n is None:
                n = a.shape[0]
            if a.shape != (n,):
                raise ValueError(f"field {name}: shape {a.shape}, expected ({n},)")
            setattr(self, name, a)
        if arrays:
            raise ValueError(f"unknown particle fields {sorted(arrays)}")
        self.n = n

    def as_dict(self):
        return {name: getattr(self, name) for name in FIELDS}

    @classmethod
    def from_dict(cls, d):
        return cls(**{k: d[k] for k in FIELDS})

    def subset(self, index):
        return Particles(**{k: v[index] for k, v in self.as_dict().items()})

    def metric(self):
        """Shape metrics as an (n, 3) array (mxx, mxy, myy)."""
        return np.column_stack([self.mxx, self.mxy, self.myy])

    def set_metric(self, m):
        self.mxx, self.mxy, self.myy = (np.ascontiguousarray(m[:, k]) for k in range(3))
