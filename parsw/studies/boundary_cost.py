"""Cost of the buffer sides, like for like: wall time per particle-step with the buffer sides
against walls in their place.

The same developed flow (a 20 m x 4 m channel, 1 m deep, 4 m^3/s entering through x = 0 and a
1 m stage at x = 20 m, run to t = 5 s) is continued 40 steps with its buffer sides and 40 steps
with walls in their place (same particles, same Newton iterations), alternating, four times.
Run on one core:

    taskset -c 0 .venv/bin/python -m parsw.studies.boundary_cost
"""
import copy
import time

import numpy as np

from parsw import config
from parsw.particles import Particles
from parsw.simulation import Simulation


def channel(open_sides):
    raw = {"case": {"dim": 2, "scene": "lake", "name": "boundary_cost"},
           "domain": {"x": [0.0, 20.0], "y": [0.0, 4.0], "y_sides": "wall",
                      "x_lo": "inflow" if open_sides else "wall",
                      "x_hi": "outflow" if open_sides else "wall"},
           "lake": {"eta": 1.0}, "particles": {"spacing": 0.05}, "run": {"t_end": 100.0},
           "bed": {"shapes": [{"type": "plane", "z0": 0.0, "slope": [0.0, 0.0]}]}}
    if open_sides:
        raw["boundary"] = {"x_lo": {"discharge": 4.0}, "x_hi": {"stage": 1.0}}
    return config.from_dict(raw, "<boundary_cost>")


def continued(base, open_sides):
    """A Simulation of the channel with or without its buffer sides, holding base's state."""
    s = Simulation(channel(open_sides))
    s.state = Particles(**{k: v.copy() for k, v in base.state.as_dict().items()})
    s.acc = tuple(a.copy() for a in base.acc)
    s.physics.dlnh = None if base.physics.dlnh is None else base.physics.dlnh.copy()
    s.t, s.step, s.n_global = base.t, base.step, base.state.n
    if open_sides:
        s.domain.boundaries = copy.deepcopy(base.domain.boundaries)
        s.physics.domain = s.domain
        s.next_gid, s.ledger = base.next_gid, dict(base.ledger)
    return s


def main(steps=40, repeats=4):
    base = Simulation(channel(True)).run(t_end=5.0)
    res = {False: [], True: []}
    for _ in range(repeats):
        for open_sides in (False, True):
            s = continued(base, open_sides)
            s.run(max_steps=s.step + 3)                      # warm
            ps0, t0 = s.particle_steps, time.perf_counter()
            s.run(max_steps=s.step + steps)
            res[open_sides].append((time.perf_counter() - t0) / (s.particle_steps - ps0))
    for open_sides, v in res.items():
        print(f"{'inflow + stage' if open_sides else 'walls':15s} us per particle-step: "
              + " ".join(f"{1e6 * x:.3f}" for x in v))
    ratio = np.median(res[True]) / np.median(res[False])
    print(f"particles {base.state.n}; buffer sides cost {100 * (ratio - 1):+.1f} % per "
          "particle-step (median)")


if __name__ == "__main__":
    main()
