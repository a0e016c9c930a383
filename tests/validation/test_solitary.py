"""The paper's solitary wave (H/h0 = 0.05, h0 = 1 m) before it steepens: the wave (its excess
volume's centroid) travels at sqrt(g (h0 + H)) within 1 %; the crest, which the dispersionless
shallow-water equations move at the characteristic speed u + sqrt(g h) (4.7 % faster), runs
between the two; the amplitude loss over 10 s stays below 10 % at dx = h0 / 4."""
import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.sampling import interpolate
from parsw.simulation import Simulation
from tests.conftest import CASES


def track(case, times):
    sim = Simulation(case, comm=MPI.COMM_SELF)
    xs = np.linspace(*case.domain.x, 16001)
    rows = []
    for t in times:
        if t > 0:
            sim.run(t_end=t)
        h, _, _ = interpolate(case, sim.gather(), xs, 0 * xs)
        e = np.maximum(h - case.solitary.depth, 0.0)
        i = int(np.argmax(h))
        a, b, c = h[i - 1], h[i], h[i + 1]
        crest = xs[i] + 0.5 * (a - c) / (a - 2 * b + c) * (xs[1] - xs[0])
        rows.append((sim.t, crest, np.sum(xs * e) / np.sum(e), b - case.solitary.depth))
    return np.array(rows), sim


def test_solitary_wave_celerity_and_amplitude():
    case = config.load(CASES / "solitary_1d.toml")
    s = case.solitary
    r, sim = track(case, [0, 2, 4, 6, 8, 10])
    c = np.sqrt(case.numerics.gravity * (s.depth + s.height))
    u_crest = c * s.height / (s.depth + s.height)
    centroid = np.polyfit(r[:, 0], r[:, 2], 1)[0]
    crest = np.polyfit(r[:, 0], r[:, 1], 1)[0]
    assert centroid == pytest.approx(c, rel=0.01)
    assert c < crest < u_crest + c
    loss = 1 - r[-1, 3] / s.height
    assert 0 < loss < 0.10
    print(f"celerity: centroid {centroid / c - 1:+.2%}, crest {crest / c - 1:+.2%} of sqrt(g(h0+H)); "
          f"amplitude loss over 10 s {loss:.1%}")
