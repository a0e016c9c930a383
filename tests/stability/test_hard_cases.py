"""The stability suite: hard cases that must run through with the volume kept to round-off, every
field finite (the health checks stop a run otherwise), the time step within a factor 100 of the
first, and their own physical check. A case that cannot is a defect to fix, not a test to loosen.

Each case is registered in HARD by name: a builder (folder) -> (case, hook, check), hook(sim)
called after every step on every rank (per-rank states: reduce through sim.domain), check(sim,
gathered, seen) on rank 0 with all particles gathered (seen: what the hook kept). The same cases
run at 2 and 3 ranks in tests/mpi/test_stability_mpi.py."""

import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.simulation import Simulation
from tests.conftest import CASES

HARD = {}


def hard(name, marks=()):
    """Register a hard case builder under name."""
    def register(builder):
        HARD[name] = (builder, marks)
        return builder
    return register


def run(case, comm=None, hook=None, t_end=None, edges=None):
    """Run to the end (hook(sim) after every step); the volume must be kept to round-off and the
    CFL step stay above a hundredth of the first. Returns the simulation."""
    sim = Simulation(case, comm=(comm or MPI.COMM_SELF).Dup(), edges=edges)
    v0 = sim.total("volume")
    steps = []

    def record(s, dt):
        steps.append(s.time_step())
        if hook is not None:
            hook(s)
    sim.run(t_end=t_end, hooks=[record])
    assert abs(sim.total("volume") / v0 - 1.0) < 1e-13
    assert min(steps) > 0.01 * steps[0], (min(steps), steps[0])
    return sim


def run_hard(name, folder, comm=None, edges=None):
    """Run hard case `name` (its files in folder) on comm and assert its physical check on every
    rank (rank 0 checks the gathered particles; the outcome is broadcast)."""
    case, hook, check = HARD[name][0](folder)
    sim = run(case, comm, hook, edges=edges)
    g = sim.gather()
    outcome = None
    if sim.domain.rank == 0:
        try:
            check(sim, g)
        except AssertionError as e:
            outcome = f"{name}: {e}"
    outcome = sim.domain.comm.bcast(outcome)
    assert outcome is None, outcome
    return sim


def text_case(text, name="hard.toml", folder=None):
    if folder:
        path = folder / name
        path.write_text(text)
        return config.load(path)
    import tomllib
    return config.from_dict(tomllib.loads(text), name)


def shipped(name, sets):
    return config.with_overrides(config.load(CASES / name), sets)


def against_analytic(bound):
    """check: the L1 depth error against the scene's analytic solution, over h0, below bound."""
    def check(sim, g):
        from parsw.scenes.dam_break import l1
        err = l1(sim.case, g, sim.t)[0]
        assert err < bound, err
    return check


# -- Stoker and Ritter at CFL 0.8-1.0 and with low viscosity ----------------------------------

def analytic(name, case_file, sets, bound):
    """Register a shipped analytic case with overrides `sets`: its check the L1 depth error."""
    hard(name)(lambda folder: (shipped(case_file, sets), None, against_analytic(bound)))


analytic("stoker_cfl0.9_alpha1.0", "stoker_1d.toml", ["numerics.cfl=0.9", "viscosity.alpha=1.0"],
         0.0013)
analytic("stoker_cfl1.0_alpha0.5", "stoker_1d.toml", ["numerics.cfl=1.0", "viscosity.alpha=0.5"],
         0.0013)
analytic("ritter_cfl0.9_alpha1.0", "dambreak_1d.toml", ["numerics.cfl=0.9", "viscosity.alpha=1.0"],
         0.0014)
analytic("ritter_cfl1.0_alpha0.3", "dambreak_1d.toml", ["numerics.cfl=1.0", "viscosity.alpha=0.3"],
         0.0014)
analytic("ritter_2d_cfl0.9", "dambreak_2d.toml", ["particles.spacing=10.0", "numerics.cfl=0.9"],
         0.0033)
# particles in the bore can overrun each other: the sound-speed CFL does not see a pair
# closing in; the depth-rate step limit (simulation.DEPTH_RATE) does
analytic("stoker_cfl0.8_alpha0.3", "stoker_1d.toml", ["numerics.cfl=0.8", "viscosity.alpha=0.3"],
         0.003)                                             # 0.094 %)


@hard("stoker_alpha0")
def stoker_without_the_linear_viscosity(folder):
    # alpha = 0: the supersonic quadratic term (beta = 1) alone keeps the bore's particles from
    # overrunning each other (with beta = 0 too the step collapses and the run stops, exit 3:
    # tests/unit/test_health.py); the bore is noisier, not lost
    return (shipped("stoker_1d.toml", ["viscosity.alpha=0"]), None,
            against_analytic(0.005))                        # 0.094 %)


# -- colliding fronts ------------------------------------------------------------------------

COLLIDE = """
[case]
dim = 2
scene = "dam_break"
[domain]
x = [0.0, 400.0]
y = [0.0, 40.0]
x_lo = "periodic"
x_hi = "periodic"
[dam_break]
dam_x = 100.0
depth_upstream = 5.0
[particles]
spacing = 4.0
[run]
t_end = 40.0
"""


@hard("colliding_fronts")
def colliding_fronts(folder):
    # a reservoir on [0, 100) of a periodic 400 m channel: its two fronts run into each other head
    # on at x = 250 (t ~ 11 s at 2 c0) and slosh back; the flow stays symmetric about x = 50
    def check(sim, g):
        from parsw.sampling import interpolate
        s = np.linspace(5.0, 195.0, 40)
        left, _, _ = interpolate(sim.case, g, np.mod(50.0 - s, 400.0), np.full(s.size, 20.0))
        right, _, _ = interpolate(sim.case, g, 50.0 + s, np.full(s.size, 20.0))
        assert np.mean(np.abs(left - right)) < 1e-10
        assert np.max(g["depth"]) < 5.0                               # no spike
    return text_case(COLLIDE), None, check


# -- a solitary wave breaking on a beach -----------------------------------------------------

SOLITARY_BEACH = """
[case]
dim = 1
scene = "solitary"
[domain]
x = [0.0, 80.0]
[solitary]
depth = 1.0
height = 0.2
x0 = 10.0
[bed]
shapes = [{type = "ramp", x0 = 30.0, slope = 0.05}]
[particles]
spacing = 0.1
[run]
t_end = 25.0
"""


def beach_runup(low, high):
    def check(sim, g):
        runup = 0.05 * (g["x"].max() - 30.0) - 1.0
        assert low < runup < high, runup
    return check


@hard("beach")
def solitary_beach(folder):
    # H/d = 0.2 on a 1:20 slope breaks (Synolakis' criterion H/d > 0.818 cot(b)^(-10/9) = 0.029)
    # and runs up the beach above still water, near Synolakis' (1987)
    # breaking law R/d = 0.918 (H/d)^0.606 = 0.35 (the non-breaking law would give 1.69)
    return text_case(SOLITARY_BEACH), None, beach_runup(0.3, 0.6)


@hard("beach_eta_form")
def solitary_beach_eta_form(folder):
    # the eta-gradient form runs up the beach past the shoreline: the quadratic viscosity acts
    # on supersonic pairs only (kernels/momentum.viscosity_pi)
    return (config.with_overrides(text_case(SOLITARY_BEACH), ['numerics.momentum="eta_gradient"']),
            None, beach_runup(0.3, 0.6))


# -- a thin film draining down a steep DEM slope ---------------------------------------------

FILM = """
[case]
dim = 1
scene = "dam_break"
[domain]
x = [0.0, 100.0]
[dam_break]
dam_x = 20.0
level_upstream = 32.0
[bed]
dem = "slope.asc"
[particles]
spacing = 0.25
[run]
t_end = 20.0
"""


@hard("thin_film_down_a_dem_slope")
def thin_film(folder):
    # a reservoir 2-8 m deep (surface 32 m over a bed 30 - 0.3 x, a DEM) released down the 0.3
    # slope: a sheet 0.2-0.5 m thin at 24 m/s (Mach 10) slams into the end wall at t = 4.4 s.
    # The supersonic quadratic viscosity keeps its front particles from bouncing through each
    # other (a depth spike, a collapsing step). The water must pool against the wall: its
    # 100 m^2 fill the wedge h^2 / (2 * 0.3), 7.75 m deep there
    n = 401
    cells = " ".join(f"{30.0 - 0.3 * k * 0.25:.6f}" for k in range(n))
    (folder / "slope.asc").write_text(f"ncols {n}\nnrows 1\nxllcorner -0.125\nyllcorner -0.125\n"
                                      f"cellsize 0.25\nNODATA_value -9999\n{cells}\n")
    seen = {"peak": 0.0}

    def hook(s):
        if s.t > 1.0:
            seen["peak"] = s.domain.max(float(s.state.depth.max()) if s.state.n else 0.0)

    def check(sim, g):
        wall = float(g["depth"][np.argmax(g["x"])])
        pool = np.sqrt(2 * 0.3 * g["volume"].sum())
        assert abs(wall / pool - 1.0) < 0.2, (wall, pool)
        assert seen["peak"] < 2.0 * pool, seen
    return text_case(FILM, folder=folder), hook, check


# -- a dam-break front slamming into the end wall through a redistribution -------------------

@hard("dam_break_slam_with_redistribution")
def slam(folder):
    # a redistribution while the thin sheet slams into the end wall puts a lattice node moving
    # back from the wall (-7.7 m/s) next to one coming in (+18.6 m/s), one spacing apart: the
    # pair can close within two CFL steps; the depth-rate step limit resolves it
    def check(sim, g):
        assert g["x"].max() < 2000.0                       # none through the wall
        assert g["depth"][g["x"] > 1950.0].max() > 3.0     # the sheet piled up against it (6.1 m)
    case = shipped("dambreak_2d.toml", ["particles.spacing=10.0", 'numerics.momentum="vila_muscl"',
                                        "run.t_end=80.0"])
    return case, None, check


# -- run-up onto an island with the elliptic kernel and redistribution -----------------------

@hard("island_runup_case_c")
def island(folder):
    # the conical island (cases/conical_island.toml: elliptic kernel, redistribution every 20
    # steps) hit by case C's wave, H/d = 0.181, the largest of the experiment, at dx 0.25 m: the
    # wave runs up the front face above its own height but below the plane-beach law for the
    # 1:4 slope (Synolakis 1987: R/d = 2.831 sqrt(cot b) (H/d)^1.25 = 0.67, R = 0.21 m: an
    # island's face spreads the wave sideways), and its two arms wrap round and run up the lee
    d, height, cx = 0.32, 0.0579, 12.96
    seen = {"front": -d, "lee": -d}

    def hook(s):
        p = s.state
        b = s.physics.bed_at(p.x, p.y)
        wet = p.depth > 0.002
        for side, where in (("front", p.x < cx), ("lee", p.x > cx)):
            top = float(b[wet & where].max()) - d if (wet & where).any() else -d
            seen[side] = max(seen[side], s.domain.max(top))

    def check(sim, g):
        assert sim.redistribution.last                        # it redistributed (every 20 steps)
        assert height < seen["front"] < 0.21, seen
        assert seen["lee"] > 0.3 * height, seen
    case = shipped("conical_island.toml", ["particles.spacing=0.25", "solitary.height=0.0579",
                                           "run.t_end=12.0"])
    return case, hook, check


# -- a lake over a cliff DEM for 10,000 steps ------------------------------------------------

@hard("lake_over_a_dem_cliff_10000_steps", marks=(pytest.mark.slow,))
def lake_cliff(folder):
    n = 100
    cells = " ".join("0" if (i + 0.5) * 0.1 < 5.0 else "0.39" for i in range(n))
    (folder / "cliff.asc").write_text(f"ncols {n}\nnrows 1\nxllcorner 0\nyllcorner -0.05\n"
                                      f"cellsize 0.1\nNODATA_value -9999\n{cells}\n")
    case = text_case('[case]\ndim = 1\nscene = "lake"\n[domain]\nx = [0.0, 10.0]\n[lake]\n'
                     'eta = 1.0\n[bed]\ndem = "cliff.asc"\n[particles]\nspacing = 0.05\n[run]\n'
                     't_end = 1000.0\nmax_steps = 10000\n', folder=folder)

    def check(sim, g):
        assert sim.step == 10000
        assert np.max(np.abs(g["vx"])) < 1e-10
    return case, None, check


@pytest.mark.parametrize("name", [pytest.param(n, marks=m) for n, (_, m) in HARD.items()])
def test_hard_case_runs_through(name, tmp_path):
    run_hard(name, tmp_path)
