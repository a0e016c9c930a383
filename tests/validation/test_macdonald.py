"""MacDonald's channels (SWASHES type 2, Manning friction; Delestre et al. 2013, MacDonald et al.
1997) reach their steady states with the default settings of a lake over a bed (the hybrid
form: eta_mean, with Vila's conservative form where the sensor sees a jump): the long channel
(1000 m, domain 1: choices 2 subcritical, 4 supercritical, 6 sub- to supercritical, 8 super- to
subcritical with a jump) and the short one (100 m, domain 2: choices 2 a smooth transition and a
jump, 4 supercritical, 6 sub- to supercritical), at 200 particles along the channel. Required
(issue 24): depth L1 below 0.5 %, discharge L1 below 1 % (over the particles four spacings in
from the sides), the jump within two spacings of SWASHES'.

The bed is SWASHES' own topography (the bed that makes its depth profile exact) as a 1D DEM;
the sides take SWASHES' boundary data: the discharge in, and the depth too where the inflow is
supercritical; the stage out where the outflow is subcritical, transmissive where not. Each
run starts as SWASHES' does (dry, or a lake at the outflow's stage). Measured (200 particles):
depth L1 0.20 - 0.39 %, discharge L1 0.31 - 0.42 % (the 0.34 % common to most is the lattice
sum's 1.0034: h u of a particle is 1.0034 times the volume flux), jumps 1.3 m (long, spacing
5 m) and 0.35 m (short, spacing 0.5 m) from SWASHES'. The eta_mean form alone breaks up at the
bore that runs into the short channel's lake (particles piling at 20 m/s, the step collapsing
at t = 74 s) and at the long channel's jump; the friction applied whole after each step (not
Strang-split about it) left the supercritical channel's h u 1.4 % below its volume flux."""
import subprocess

import numpy as np
import pytest

from parsw import config
from parsw.simulation import Simulation
from tests.validation.test_boundaries import _swashes_steady

# (domain, choice, t_end [s]): long enough to settle from the start (several transit times)
# (the same figures at 3000 s and 400 s to the second digit)
CASES = [(1, 2, 2000.0), (1, 4, 2000.0), (1, 6, 2000.0), (1, 8, 2000.0),
         (2, 2, 250.0), (2, 4, 250.0), (2, 6, 250.0)]
PARTICLES = 200
JUMPS = {(1, 8), (2, 2)}


def _boundary_data(domain, choice):
    """SWASHES' header: q in, the depth in and out where it imposes them, Manning's n, the
    initial stage (a lake) where there is one."""
    from tests.unit.test_analytic_strips import _swashes_exe
    out = subprocess.run([_swashes_exe(), "1", "2", str(domain), str(choice), "10"],
                         capture_output=True, text=True, timeout=60, check=True).stdout
    d = {}
    for line in out.splitlines():
        value = line.split(":")[-1].split()[0] if ":" in line else None
        if line.startswith("# Imposed discharge"):
            d["q"] = float(value)
        elif line.startswith("# Imposed water height on the left"):
            d["h_in"] = float(value)
        elif line.startswith("# Imposed water height on the right"):
            d["h_out"] = float(value)
        elif line.startswith("# Manning"):
            d["n"] = float(value)
        elif line.startswith("# Initial conditions: h = max("):
            d["eta0"] = float(line.split("max(")[1].split()[0])
    return d


def _jump(x, h, level):
    """Where h rises through `level` (the mean of the states either side of the jump), the
    crossing nearest the largest rise."""
    o = np.argsort(x)
    x, h = x[o], h[o]
    k = np.argmax(h[1:] - h[:-1])
    s = np.nonzero((h[:-1] < level) & (h[1:] >= level))[0]
    s = s[np.argmin(np.abs(s - k))]
    return x[s] + (level - h[s]) / (h[s + 1] - h[s]) * (x[s + 1] - x[s])


def run_channel(tmp_path, domain, choice, t_end, particles=PARTICLES, comm=None):
    case, ref = channel_case(tmp_path, domain, choice, t_end, particles)
    return case, Simulation(case, comm=comm).run(), ref


def channel_case(tmp_path, domain, choice, t_end, particles=PARTICLES):
    """(the case, (x, h, q, spacing) of SWASHES' steady state), its DEM written in tmp_path."""
    length = 1000.0 if domain == 1 else 100.0
    x, h, u, topo = _swashes_steady(1, 2, domain, choice, 2000)
    d = _boundary_data(domain, choice)
    dem = tmp_path / f"macdonald_{domain}_{choice}.asc"
    dem.write_text(f"ncols {x.size}\nnrows 1\nxllcenter {x[0]}\nyllcenter 0\ncellsize "
                   f"{x[1] - x[0]}\nNODATA_value -9999\n"
                   + " ".join(f"{z:.12g}" for z in topo) + "\n")
    inflow = {"discharge": d["q"]}
    if "h_in" in d:
        inflow["depth"] = d["h_in"]
    raw = {"case": {"dim": 1, "scene": "lake", "name": f"macdonald_{domain}_{choice}"},
           "domain": {"x": [0.0, length], "x_lo": "inflow", "x_hi": "outflow"},
           "boundary": {"x_lo": inflow,
                        "x_hi": {"stage": d["h_out"] + topo[-1]} if "h_out" in d else {}},
           "lake": {"eta": d.get("eta0", -100.0)}, "bed": {"dem": str(dem), "outside": "clamp"},
           "friction": {"manning": d["n"]},
           "particles": {"spacing": length / particles, "hsml_min_factor": 0.2},
           "run": {"t_end": t_end}}
    case = config.from_dict(raw, str(tmp_path / "macdonald.toml"))
    return case, (x, h, d["q"], length / particles)


def errors(sim, ref):
    x, h, q, dx = ref
    p = sim.state
    inside = (p.x > 4 * dx) & (p.x < x[-1] + x[0] - 4 * dx)
    href = np.interp(p.x[inside], x, h)
    l1h = np.sum(np.abs(p.depth[inside] - href)) / np.sum(href)
    l1q = np.mean(np.abs(p.depth[inside] * p.vx[inside] - q)) / q
    return l1h, l1q


@pytest.mark.slow        # 10 - 50 s each
@pytest.mark.parametrize("domain,choice,t_end", CASES)
def test_macdonalds_channel_reaches_its_steady_state_with_the_defaults(tmp_path, domain, choice,
                                                                      t_end):
    case, sim, ref = run_channel(tmp_path, domain, choice, t_end)
    assert case.numerics.momentum == "hybrid"
    l1h, l1q = errors(sim, ref)
    assert l1h < 0.005, l1h
    assert l1q < 0.01, l1q
    if (domain, choice) in JUMPS:
        x, h, _, dx = ref
        o = np.argsort(x)
        k = np.argmax(h[o][1:] - h[o][:-1])
        level = 0.5 * (h[o][max(k - 3, 0)] + h[o][k + 4])
        assert abs(_jump(sim.state.x, sim.state.depth, level) - _jump(x, h, level)) < 2 * dx
    assert abs(sim.volume_ledger()["balance"]) < 1e-12
