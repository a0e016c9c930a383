"""The paper's solitary wave (H/h0 = 0.05, h0 = 1 m) before it steepens: the wave (its excess
volume's centroid) travels at sqrt(g (h0 + H)) within 1 %; the crest, which the dispersionless
shallow-water equations move at the characteristic speed u + sqrt(g h) (4.7 % faster), runs
between the two; the amplitude falls steadily (numerical dissipation; the dispersionless wave
only steepens) and loses 2.6 % over 10 s at dx = h0 / 4."""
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
    assert np.all(np.diff(r[:, 3]) < 0)          # falls at every sample, never grows back
    assert 0.020 < loss < 0.033                  # +-25 % about this spacing's loss
    print(f"celerity: centroid {centroid / c - 1:+.2%}, crest {crest / c - 1:+.2%} of sqrt(g(h0+H)); "
          f"amplitude loss over 10 s {loss:.1%}")


def test_periodic_channel_carries_the_wave_over_the_seam():
    # the wave in an 80 m periodic channel (x_lo = x_hi = "periodic") crosses the seam at
    # x = 80 -> 0 and reads, wrapped, as the same wave in a 160 m channel: the seam is invisible
    # (the difference is the solitary tails that wrap round, 4e-4 m)
    def make(x1, periodic):
        raw = config.load(CASES / "solitary_1d.toml").as_dict()
        raw["domain"]["x"] = [0.0, x1]
        if periodic:
            raw["domain"].update(x_lo="periodic", x_hi="periodic")
        raw["solitary"]["x0"] = 60.0
        raw["particles"]["spacing"] = 0.5
        raw["run"]["t_end"] = 10.0
        return config.from_dict(raw, "periodic.toml")
    per, long = make(80.0, True), make(160.0, False)
    a = Simulation(per, comm=MPI.COMM_SELF.Dup())
    v0 = a.total("volume")
    a.run()
    b = Simulation(long, comm=MPI.COMM_SELF.Dup()).run()
    xs = np.linspace(85.0, 110.0, 200)                    # around the crest (at 92.3 m)
    ha, _, _ = interpolate(per, a.state, xs - 80.0, 0 * xs)
    hb, _, _ = interpolate(long, b.state, xs, 0 * xs)
    assert xs[np.argmax(ha)] == xs[np.argmax(hb)] and xs[np.argmax(ha)] > 90.0
    assert np.max(np.abs(ha - hb)) < 1e-3
    assert a.state.x.min() >= 0.0 and a.state.x.max() < 80.0
    assert abs(a.total("volume") / v0 - 1.0) < 1e-14
