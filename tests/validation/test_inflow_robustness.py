"""Water let in through the sides in the hard cases (parsw/boundaries.py, parsw/series.py,
parsw/simulation.py, parsw/health.py): a run that starts dry, an obstacle at an inflow side, a
film running off the domain, an error inside a step, an imposed depth of 0, and the volume a
hydrograph lets in, which is the exact integral of its piecewise-linear interpolant."""
import json

import h5py
import numpy as np
import pytest

from parsw import config
from parsw.cli import run_case
from parsw.simulation import Simulation

G = 9.81


def _write(tmp_path, raw, name="case"):
    """raw as a case file in tmp_path (through the case's own TOML writer)."""
    path = tmp_path / f"{name}.toml"
    path.write_text(config.to_toml(config.from_dict(raw, str(path))))
    return path


def _dry_channel(dim, discharge, t_end, spacing=0.1, **extra):
    """A flat dry channel 10 m long (2D: 1 m wide, walls along it), a discharge in at x = 0,
    an absorbing outflow towards dry land at x = 10 m."""
    raw = {"case": {"dim": dim, "scene": "lake", "name": f"dry{dim}d"},
           "domain": {"x": [0.0, 10.0], "x_lo": "inflow", "x_hi": "outflow"},
           "boundary": {"x_lo": {"discharge": discharge}, "x_hi": {"level": -1.0}},
           "lake": {"eta": -1.0},
           "particles": {"spacing": spacing, "hsml_min_factor": 0.2}, "run": {"t_end": t_end}}
    if dim == 2:
        raw["domain"].update(y=[0.0, 1.0], y_sides="wall")
    for k, v in extra.items():
        raw.setdefault(k, {}).update(v)
    return raw


def _trapezoid(q, t_end):
    """The integral over [0, t_end] of the piecewise-linear series q = [[t, v], ...] (t_end at
    or before its last time), by hand."""
    t = np.array([a for a, _ in q], dtype=float)
    v = np.array([b for _, b in q], dtype=float)
    keep = t < t_end
    tt = np.concatenate([t[keep], [t_end]])
    vv = np.concatenate([v[keep], [np.interp(t_end, t, v)]])
    return float(np.sum(0.5 * (vv[1:] + vv[:-1]) * np.diff(tt)))


# ---------------------------------------------------------------- row 6: a run that starts dry

def test_a_dry_1d_start_filled_by_an_inflow_writes_run_json(tmp_path):
    """No water at t = 0, q = 0.5 m^2/s in: the run ends with exit 0 and a run.json whose
    volume_change is null (no initial volume to be relative to) and whose ledger holds what
    entered: q t less at most one buffer row still on its way (h_c dx / S = 0.03 m^2)."""
    path = _write(tmp_path, _dry_channel(1, 0.5, 2.0))
    assert run_case(path, tmp_path / "out", quiet=True) == 0
    summary = json.loads((tmp_path / "out" / "run.json").read_text())
    assert summary["volume_change"] is None
    led = summary["volume_ledger"]
    assert led["initial"] == 0.0 and led["stored"] > 0.9
    hc = (0.25 / G) ** (1.0 / 3.0)
    assert 1.0 - hc * 0.1 <= led["inflow"] <= 1.0 + 1e-12
    assert abs(led["balance"]) < 1e-12


def test_a_dry_2d_channel_fills_from_a_hydrograph_that_starts_at_zero():
    """Q(t) from 0 at t = 0 to 0.5 m^3/s at 2 s into a dry channel: nothing limits the first
    steps but the water the inflow will bring, so each is CFL l0 / (q / h_c + sqrt(g h_c)) at the
    series' largest discharge (h_c = (q^2 / g)^(1/3), critical depth of the unit discharge), and
    the channel fills: the volume let in is the series' integral (1.0 m^3 by t = 3 s) less at
    most a buffer row (0.03 m^3)."""
    case = config.from_dict(_dry_channel(2, [[0.0, 0.0], [2.0, 0.5], [10.0, 0.5]], 3.0),
                            "/tmp/dry2d.toml")
    sim = Simulation(case)
    assert sim.count() == 0
    steps = []
    sim.run(hooks=[lambda s, dt: steps.append(dt)])
    hc = (0.5 ** 2 / G) ** (1.0 / 3.0)
    l0 = case.particles.hsml_factor * 0.1
    assert steps[0] == pytest.approx(case.numerics.cfl * l0 / (2.0 * np.sqrt(G * hc)), rel=1e-12)
    assert sim.t == pytest.approx(3.0)
    led = sim.volume_ledger()
    assert 0.97 < led["inflow"] <= 1.0 + 1e-12
    p = sim.state
    assert p.n > 200 and p.x.max() > 2.0                      # a front running down the channel
    assert np.all((p.y > 0.0) & (p.y < 1.0))


# ---------------------------------------------------------------- row 7: obstacles at an inflow

def _obstacle_case(block, t_end=1.5):
    raw = _dry_channel(2, 1.0, t_end, **{"domain": {"y": [0.0, 2.0], "x": [0.0, 4.0]}})
    raw["obstacles"] = {"block": block}
    return config.from_dict(raw, "/tmp/obstacle.toml")


def test_an_obstacle_overhanging_an_inflow_side_gets_no_water_inside():
    """A block from x = -0.5 to 1 m over y = 0.6 .. 1.4 m overhangs the inflow side: its 8 of the
    20 lattice columns get no water, the others carry the whole discharge (Q t to a buffer row),
    and no particle is ever inside the block."""
    case = _obstacle_case([[-0.5, 0.6], [1.0, 0.6], [1.0, 1.4], [-0.5, 1.4]])
    sim = Simulation(case)
    inflow = sim.domain.boundaries.x_lo
    assert int(inflow.blocked.sum()) == 8
    assert np.all(inflow.blocked == ((inflow.tang > 0.6) & (inflow.tang < 1.4)))
    obstacles = sim.domain.boundaries.obstacles
    inside = []
    sim.run(hooks=[lambda s, dt: inside.append(int(obstacles.inside(s.state.x, s.state.y).sum()))])
    assert max(inside) == 0
    led = sim.volume_ledger()
    assert 1.5 - 0.1 * 2.0 * 0.5 < led["inflow"] <= 1.5 + 1e-12
    assert abs(led["balance"]) < 1e-12


def test_an_obstacle_covering_a_whole_inflow_side_is_refused():
    with pytest.raises(config.CaseError) as e:
        _obstacle_case([[-0.5, -0.5], [0.3, -0.5], [0.3, 2.5], [-0.5, 2.5]])
    msg = str(e.value)
    assert "[obstacles] block" in msg and "x_lo" in msg and "whole inflow side" in msg, msg


# ---------------------------------------------------------------- row 9: failures in a step

FILM = {"case": {"dim": 2, "scene": "dam_break", "name": "film"},
        "domain": {"x": [0.0, 4.0], "y": [0.0, 1.0], "x_hi": "open"},
        "dam_break": {"dam_x": 4.0, "depth_upstream": 0.01},
        "bed": {"shapes": [{"type": "plane", "z0": 2.0, "slope": [-0.5, 0.0]}]},
        "particles": {"spacing": 0.1}, "run": {"t_end": 2.0}}


def test_a_film_that_runs_off_a_steep_slope_runs_on(tmp_path):
    """1 cm of water on a 1:2 slope with the 2D dam break's redistribution every 20 steps: it
    all runs out through the open side by t = 1.4 s; the redistributions after that have no water
    inside the domain to remap and leave the water past the side as it is."""
    path = _write(tmp_path, FILM)
    assert run_case(path, tmp_path / "out", quiet=True) == 0
    summary = json.loads((tmp_path / "out" / "run.json").read_text())
    assert summary["redistributions"] >= 3
    assert abs(summary["volume_change"]) < 1e-12               # the water past the side is kept


def test_a_redistribution_that_finds_no_wet_node_stops_with_a_fault(tmp_path, capsys):
    """Shepard sums that can never reach shepard_min: the first redistribution (step 20) finds
    no node to put water on; exit 3 with the step, a diagnosis and fault.h5."""
    raw = json.loads(json.dumps(FILM))
    raw["domain"]["x_hi"] = "wall"
    raw["redistribution"] = {"shepard_min": 100.0}
    path = _write(tmp_path, raw)
    assert run_case(path, tmp_path / "out", quiet=True) == 3
    err = capsys.readouterr().err
    for words in ("step 20, t = ", "redistribution found no wet lattice node", "Likely cause",
                  "wet_depth", "shepard_min", "fault.h5"):
        assert words in err, err
    with h5py.File(tmp_path / "out" / "fault.h5") as f:
        assert "no wet lattice node" in f.attrs["fault"] and f.attrs["step"] == 20
        assert f["particles/depth"].shape[0] > 0
    assert not (tmp_path / "out" / "final.h5").exists()


def test_any_error_inside_a_step_becomes_a_fault(tmp_path, capsys, monkeypatch):
    """An exception of any type raised by the physics inside the time loop (here a ValueError
    from the post-step at the 4th step) ends the run through the health report: exit 3, the
    exception named with the step, a diagnosis, fault.h5."""
    from parsw.physics import ShallowWater
    post_step = ShallowWater.post_step
    calls = []

    def failing(self, p, dt, grad):
        calls.append(1)
        if len(calls) == 4:
            raise ValueError("a broken post-step")
        return post_step(self, p, dt, grad)

    monkeypatch.setattr(ShallowWater, "post_step", failing)
    path = _write(tmp_path, _dry_channel(1, 0.5, 1.0))
    assert run_case(path, tmp_path / "out", quiet=True) == 3
    err = capsys.readouterr().err
    for words in ("step 4, t = ", "ValueError: a broken post-step", "Likely cause", "fault.h5"):
        assert words in err, err
    with h5py.File(tmp_path / "out" / "fault.h5") as f:
        assert "ValueError" in f.attrs["fault"]


# ---------------------------------------------------------------- row 14: an imposed depth of 0

@pytest.mark.parametrize("depth,ok", [(0.0, False), ([[0.0, 0.5], [5.0, 0.0], [10.0, 0.5]], False),
                                      (0.3, True)])
def test_an_inflow_depth_of_zero_where_water_enters_is_refused(depth, ok):
    raw = _dry_channel(1, 1.0, 10.0)
    raw["boundary"]["x_lo"]["depth"] = depth
    if ok:
        config.from_dict(raw, "/tmp/d.toml")
        return
    with pytest.raises(config.CaseError) as e:
        config.from_dict(raw, "/tmp/d.toml")
    msg = str(e.value)
    assert "[boundary.x_lo] depth" in msg and "expected a depth > 0" in msg, msg


def test_an_inflow_depth_of_zero_where_no_water_enters_is_accepted():
    raw = _dry_channel(1, [[0.0, 0.0], [2.0, 0.0], [4.0, 1.0], [10.0, 1.0]], 10.0)
    raw["boundary"]["x_lo"]["depth"] = [[0.0, 0.0], [2.0, 0.0], [4.0, 0.5], [10.0, 0.5]]
    config.from_dict(raw, "/tmp/d.toml")


# ---------------------------------------------------------------- row 15: a hydrograph's volume

HYDROGRAPH = [[0.0, 0.2], [5.0, 1.0], [15.0, 1.0], [25.0, 0.0], [30.0, 0.0]]


def _sloping_channel(t_end, spacing):
    """A dry 40 m channel of slope 0.01, Manning n = 0.03, HYDROGRAPH (q [m^2/s]) in at x = 0."""
    raw = {"case": {"dim": 1, "scene": "lake", "name": "hydro"},
           "domain": {"x": [0.0, 40.0], "x_lo": "inflow", "x_hi": "outflow"},
           "boundary": {"x_lo": {"discharge": HYDROGRAPH}, "x_hi": {"level": -1.0}},
           "lake": {"eta": -1.0}, "friction": {"manning": 0.03},
           "bed": {"shapes": [{"type": "plane", "z0": 0.4, "slope": -0.01}]},
           "particles": {"spacing": spacing, "hsml_min_factor": 0.2}, "run": {"t_end": t_end}}
    return config.from_dict(raw, "/tmp/hydro.toml")


def test_the_volume_let_in_is_the_series_integral_with_what_is_in_transit():
    """Every step the inflow owes the exact integral of the interpolant over the step; the rows
    that enter carry it and what they do not yet carry waits in transit: the ledger's inflow
    (particles + in transit) is the integral to round-off, what waits is less than a row's volume
    (h dx, h < 0.5 m), and the balance, with it counted as stored, closes."""
    sim = Simulation(_sloping_channel(6.0, 0.5)).run()
    exact = _trapezoid(HYDROGRAPH, 6.0)
    led = sim.volume_ledger()
    assert led["inflow"] == pytest.approx(exact, rel=1e-13)
    assert led["in_transit"] == sim.domain.boundaries.x_lo.owed
    assert abs(led["in_transit"]) < 0.5 * 0.5
    assert abs(led["balance"]) < 1e-12
    raw = sim.volume_ledger(raw=True)                # the particles' part alone
    assert raw["inflow"] + led["in_transit"] == pytest.approx(exact, rel=1e-13)


@pytest.mark.slow
def test_the_water_let_in_is_the_hydrographs_integral():
    """The whole hydrograph (18 m^2 by the trapezoid rule) into a dry sloping channel: the
    ledger books it to round-off; the particles that entered carry all of it but what waits in
    the buffer rows that stopped when the discharge fell to 0 (under a row, h dx), and the
    balance closes."""
    sim = Simulation(_sloping_channel(30.0, 0.25)).run()
    led = sim.volume_ledger()
    exact = _trapezoid(HYDROGRAPH, 30.0)
    assert led["inflow"] == pytest.approx(exact, rel=1e-12)
    assert led["inflow"] - led["in_transit"] == pytest.approx(exact, rel=3e-3)
    assert 0.0 <= led["in_transit"] < 0.5 * 0.25
    assert abs(led["balance"]) < 1e-12


@pytest.mark.mpi(min_size=2)
def test_a_dry_start_on_several_ranks_fills_like_one_rank():
    """With no water to share the strips by, a dry start cuts the domain in equal shares (not
    strips closed up on the inflow side, where the first particles' supports reached past the
    empty end strip): the run goes through and equals the 1-rank run."""
    from parsw.parallel.mpi import MPI
    case = config.from_dict(_dry_channel(1, 0.5, 1.0), "/tmp/dry1d.toml")
    par = Simulation(case, comm=MPI.COMM_WORLD.Dup()).run()
    ser = Simulation(case, comm=MPI.COMM_SELF.Dup()).run()
    assert par.step == ser.step and par.count() == ser.count() > 0
    lp, ls = par.volume_ledger(), ser.volume_ledger()
    assert lp["inflow"] == pytest.approx(0.5, rel=1e-13) == ls["inflow"]
    gp, gs = par.gather(), ser.gather()
    if MPI.COMM_WORLD.rank == 0:
        for k in ("x", "vx", "depth"):
            assert np.max(np.abs(gp[k] - gs[k])) < 1e-10 * max(1.0, np.max(np.abs(gs[k]))), k
