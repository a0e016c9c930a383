"""Cross sections ([sections], parsw/sections.py): the case-file checks, the discharge of a
uniform flow through lines of any shape (exact: the interpolation reproduces a uniform state),
the 1D dam break's discharge at the dam against Ritter's h u = 8/27 h0 sqrt(g h0), and a
restart continuing the series."""
import json
import tomllib

import numpy as np
import pytest
from mpi4py import MPI

from parsw import config
from parsw.analytic import ritter
from parsw.cli import run_case
from parsw.io.state import read_state
from parsw.sampling import interpolate_global
from parsw.sections import Sections, read_sections_csv, sample_points

G, H0 = 9.81, 10.0
Q_RITTER = 8.0 / 27.0 * H0 * np.sqrt(G * H0)      # h u at the dam: h = 4 h0 / 9, u = 2 c0 / 3


def case_2d(sections, kernel_shape="circular", gauges=None):
    return config.from_dict({
        "case": {"dim": 2, "scene": "lake"},
        "domain": {"x": [0.0, 10.0], "y": [0.0, 5.0], "x_lo": "wall", "x_hi": "wall",
                   "y_sides": "periodic"},
        "lake": {"eta": 1.0},
        "particles": {"spacing": 0.25},
        "numerics": {"kernel_shape": kernel_shape},
        "run": {"t_end": 1.0},
        "gauges": gauges or {},
        "sections": sections,
    }, "sec.toml")


def lattice(case, depth, vx, vy, metric=(1.0, 0.0, 1.0)):
    """The particles of a uniform state on the case's lattice (dict of arrays)."""
    dx = case.particles.spacing
    (x0, x1), (y0, y1) = case.domain.x, case.domain.y
    x, y = np.meshgrid(np.arange(x0 + dx / 2, x1, dx), np.arange(y0 + dx / 2, y1, dx))
    x, y = x.ravel(), y.ravel()
    n = x.size
    full = lambda v: np.full(n, float(v))              # noqa: E731
    return dict(x=x, y=y, vx=full(vx), vy=full(vy), volume=full(depth * dx * dx),
                depth=full(depth), hsml=full(case.particles.hsml_factor * dx),
                mxx=full(metric[0]), mxy=full(metric[1]), myy=full(metric[2]))


# --- the case file ------------------------------------------------------------------------------

def test_sections_are_read_and_written_back():
    case = case_2d({"weir": [[5.0, 0.0], [5.0, 5.0]], "bend": [[2.0, 1.0], [3.0, 2.0], [2.0, 4.0]]})
    assert case.sections == {"weir": ((5.0, 0.0), (5.0, 5.0)),
                             "bend": ((2.0, 1.0), (3.0, 2.0), (2.0, 4.0))}
    again = config.from_dict(tomllib.loads(config.to_toml(case)), "sec.toml")
    assert again.sections == case.sections
    one = config.from_dict({"case": {"dim": 1, "scene": "lake"}, "domain": {"x": [0.0, 10.0]},
                            "lake": {"eta": 1.0}, "particles": {"spacing": 0.5},
                            "run": {"t_end": 1.0}, "sections": {"a": 2.0, "b": [3]}}, "one.toml")
    assert one.sections == {"a": ((2.0, 0.0),), "b": ((3.0, 0.0),)}
    assert config.from_dict(tomllib.loads(config.to_toml(one))).sections == one.sections


@pytest.mark.parametrize("value, gauges, expected", [
    ([[5.0, 0.0]], {}, "[sections] s = [[5.0, 0.0]]: expected at least 2 points, not 1"),
    ([[1.0, 1.0], [2.0, 2.0], [1.0, 1.0]], {}, "points 0 and 2 are the same"),
    ([[1.0, 1.0], [1.0, 1.0]], {}, "points 0 and 1 are the same"),
    ([[1.0, 1.0], [11.0, 1.0]], {}, "[sections] s: point 1, [11.0, 1.0], lies outside the domain"),
    ([[1.0, -0.5], [1.0, 1.0]], {}, "[sections] s: point 0, [1.0, -0.5], lies outside the domain"),
    ([[1.0, 1.0], [2.0, 2.0]], {"s": [1.0, 1.0]}, "[sections] s: a gauge has this name too"),
    (3.0, {}, "[sections] s = 3.0: expected a polyline"),
    ([[1.0, 1.0], [2.0]], {}, "expected a polyline"),
    ([[1.0, "a"], [2.0, 2.0]], {}, "expected a polyline"),
])
def test_bad_sections_are_refused_naming_the_key(value, gauges, expected):
    with pytest.raises(config.CaseError) as e:
        case_2d({"s": value}, gauges=gauges)
    assert str(e.value).startswith("sec.toml: [sections] s")
    assert expected in str(e.value)


def test_bad_sections_in_1d_and_bad_names_are_refused():
    base = {"case": {"dim": 1, "scene": "lake"}, "domain": {"x": [0.0, 10.0]},
            "lake": {"eta": 1.0}, "particles": {"spacing": 0.5}, "run": {"t_end": 1.0}}
    for sec, expected in [({"s": [[1.0, 0.0], [2.0, 0.0]]}, "[sections] s = [[1.0, 0.0], [2.0, "
                           "0.0]]: expected a position x (1D"),
                          ({"s": 12.0}, "[sections] s: x = 12 lies outside the domain x [0.0, "
                           "10.0]"),
                          ({"a b": 1.0}, "[sections] 'a b': expected a name of letters"),
                          ("weir", "[sections]: expected a table of name = ")]:
        with pytest.raises(config.CaseError) as e:
            config.from_dict({**base, "sections": sec}, "one.toml")
        assert expected in str(e.value), str(e.value)


def test_a_bad_section_stops_the_run_before_any_work(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('[case]\ndim = 1\nscene = "lake"\n[domain]\nx = [0.0, 10.0]\n'
                    '[lake]\neta = 1.0\n[particles]\nspacing = 0.5\n[run]\nt_end = 1.0\n'
                    '[sections]\nweir = 20.0\n')
    assert run_case(path, tmp_path / "out", comm=MPI.COMM_SELF, quiet=True) == 2
    assert "[sections] weir: x = 20 lies outside the domain" in capsys.readouterr().err
    assert not (tmp_path / "out" / "final.h5").exists()


# --- the discharge of a state -------------------------------------------------------------------

def test_sample_points_cover_the_line_with_its_normal_to_the_right():
    px, py, wx, wy = sample_points(((1.0, 1.0), (1.0, 3.0), (4.0, 7.0)), 0.5)
    # pieces of at most 0.125: 16 on the first segment (length 2), 40 on the second (length 5)
    assert px.size == 56
    assert wx.sum() == pytest.approx(6.0, rel=1e-14)       # sum of L n = (dy, -dx) over segments
    assert wy.sum() == pytest.approx(-3.0, rel=1e-14)
    assert np.allclose(np.hypot(wx[:16], wy[:16]), 0.125, rtol=1e-14)
    assert px[0] == 1.0 and py[0] == pytest.approx(1.0625, rel=1e-14)


@pytest.mark.parametrize("kernel_shape, metric", [("circular", (1.0, 0.0, 1.0)),
                                                  ("elliptic", (1.5, 0.5, 5.0 / 6.0))])
def test_uniform_flow_discharge_is_exact_through_any_line(kernel_shape, metric):
    """A uniform state (h, u, v) is interpolated exactly (Shepard depth, depth-weighted
    velocity), so Q through any polyline is h (u (y_end - y_start) - v (x_end - x_start))."""
    h, u, v = 1.5, 0.3, -0.2
    lines = {"up": [[5.0, 0.0], [5.0, 5.0]],                      # walking +y: +x flow positive
             "down": [[5.0, 5.0], [5.0, 0.0]],
             "zigzag": [[3.0, 0.5], [6.0, 2.0], [4.0, 3.1], [7.0, 4.5]],
             "across": [[2.0, 2.0], [8.0, 2.0]],                  # walking +x: -y flow positive
             "seam": [[2.0, 4.9], [2.5, 0.0], [3.5, 4.9]]}         # near the periodic seam
    case = case_2d(lines, kernel_shape)
    q = Sections(case).discharge(lattice(case, h, u, v, metric), MPI.COMM_SELF)
    exact = [h * (u * (b[1] - a[1]) - v * (b[0] - a[0])) for a, b in
             ((pts[0], pts[-1]) for pts in lines.values())]
    np.testing.assert_allclose(q, exact, rtol=1e-12, atol=1e-12)
    assert q[0] == pytest.approx(2.25, rel=1e-12) and q[1] == pytest.approx(-2.25, rel=1e-12)


def test_only_the_particles_that_reach_the_line_are_summed():
    """The particles a rank keeps (near the line, or near a side whose images reach it) give the
    interpolation of all of them, on a state that varies everywhere."""
    case = case_2d({"seam": [[2.0, 4.9], [2.5, 0.1]], "wall": [[9.9, 1.0], [9.7, 3.0]]})
    p = lattice(case, 1.0, 0.0, 0.0)
    rng = np.random.default_rng(3)
    p["x"] = p["x"] + rng.uniform(-0.05, 0.05, p["x"].size)
    p["depth"] = 1.0 + 0.2 * np.sin(p["x"]) * np.cos(2 * p["y"])
    p["volume"] = p["depth"] * 0.25 ** 2
    p["vx"], p["vy"] = np.cos(p["y"]), np.sin(p["x"] + p["y"])
    sec = Sections(case)
    h, u, v = interpolate_global(case, MPI.COMM_SELF, p, sec.px, sec.py)
    every = np.bincount(sec.owner, weights=h * (u * sec.wx + v * sec.wy))
    assert sec._near(p.__getitem__).sum() < 0.7 * p["x"].size
    np.testing.assert_allclose(sec.discharge(p, MPI.COMM_SELF), every, rtol=1e-14, atol=1e-14)


# --- runs ----------------------------------------------------------------------------------------

def trapezoid(f, t):
    return float(0.5 * np.sum((f[1:] + f[:-1]) * np.diff(t)))


DAM_1D = """
[case]
dim = 1
scene = "dam_break"
[domain]
x = [0.0, 2000.0]
[dam_break]
dam_x = 1000.0
depth_upstream = 10.0
depth_downstream = 0.0
[particles]
spacing = {dx}
[run]
t_end = {t_end}
[output]
gauge_every = {every}
checkpoint_every = {ckpt}
flood_map = false
progress_every = 1e9
[sections]
dam = 1000.0
upstream = [900.0]
"""


def test_dam_break_discharge_at_the_dam_is_ritters(tmp_path):
    """Ritter: h u = 8/27 h0 sqrt(g h0) at the dam for every t > 0 (until the end walls' waves
    come back); 100 m upstream Ritter's h u there once the rarefaction's head (a kink the kernel
    smooths) has passed it, at t = 100 m / c0. The kernel's smoothing of the initial step keeps
    the early discharge low: the tolerances tighten with time."""
    path = tmp_path / "dam.toml"
    path.write_text(DAM_1D.format(dx=4.0, t_end=20.0, every=0.0, ckpt=0.0))
    assert run_case(path, tmp_path / "out", comm=MPI.COMM_SELF, quiet=True) == 0
    names, t, q = read_sections_csv(tmp_path / "out" / "sections.csv")
    assert names == ["dam", "upstream"]
    assert t[0] == 0.0 and np.all(q[0] == 0.0) and t[-1] == pytest.approx(20.0)
    run = json.loads((tmp_path / "out" / "run.json").read_text())
    assert t.size == run["steps"] + 1                      # gauge_every = 0: every step
    dam, up = q[:, 0], q[:, 1]
    late = t >= 10.0
    assert np.abs(dam[t >= 1.0] / Q_RITTER - 1).max() < 0.04
    assert np.abs(dam[late] / Q_RITTER - 1).max() < 0.01
    assert abs(dam[-1] / Q_RITTER - 1) < 0.002
    after = t >= 15.0
    hx, ux = ritter(900.0, t[after], 1000.0, H0)
    assert np.abs(up[after] - hx * ux).max() < 0.02 * Q_RITTER
    assert abs(up[-1] - hx[-1] * ux[-1]) < 0.005 * Q_RITTER
    assert np.abs(up[t < 0.5 * 100.0 / np.sqrt(G * H0)]).max() < 1e-3 * Q_RITTER   # still
    # the volume that crossed: the trapezoid rule over the steps (here every step is in the
    # series), within 3 % of Ritter's q t_end (the early deficit), and within one particle's
    # volume of the particles beyond the dam at the end
    vol = run["section_volumes"]
    assert vol["dam"] == pytest.approx(trapezoid(dam, t), rel=1e-12)
    assert vol["upstream"] == pytest.approx(trapezoid(up, t), rel=1e-12, abs=1e-9)
    assert abs(vol["dam"] / (Q_RITTER * 20.0) - 1) < 0.03
    final, _ = read_state(tmp_path / "out" / "final.h5")
    beyond = final["volume"][final["x"] > 1000.0].sum()
    assert abs(vol["dam"] - beyond) < H0 * 4.0


def test_restart_continues_the_sections(tmp_path):
    path = tmp_path / "dam.toml"
    path.write_text(DAM_1D.format(dx=8.0, t_end=10.0, every=0.5, ckpt=5.0))
    assert run_case(path, tmp_path / "full", comm=MPI.COMM_SELF, quiet=True) == 0
    ckpt = sorted((tmp_path / "full" / "checkpoints").glob("ckpt_*.h5"))[0]
    assert run_case(path, tmp_path / "res", comm=MPI.COMM_SELF, restart_path=ckpt, quiet=True) == 0
    a = (tmp_path / "full" / "sections.csv").read_text()
    b = (tmp_path / "res" / "sections.csv").read_text()
    assert a == b and len(a.splitlines()) == 22          # header, t = 0, 0.5, ..., 10
    va = json.loads((tmp_path / "full" / "run.json").read_text())["section_volumes"]
    vb = json.loads((tmp_path / "res" / "run.json").read_text())["section_volumes"]
    assert va == vb and va["dam"] > 0.0
