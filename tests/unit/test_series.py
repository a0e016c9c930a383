"""Time series of boundary values (parsw/series.py) and the checks of [boundary.<side>] tables
(parsw/config.py): each bad input refused before any work, naming the file and the key."""
import numpy as np
import pytest

from parsw import config
from parsw.series import SeriesError, check_covers, read_series


def test_inline_constant_and_file_series_interpolate_linearly(tmp_path):
    s = read_series([[0.0, 1.0], [2.0, 3.0]])
    assert s(1.0) == 2.0 and s(0.5) == 1.5 and s(2.0) == 3.0
    assert read_series(4.5)(123.0) == 4.5
    f = tmp_path / "wave.txt"
    f.write_text("time(s)  eta(m)\n0.0, 0.0\n# a comment\n1.0; 0.5\n3.0\t-0.5\n")
    s = read_series("wave.txt", tmp_path)
    assert (s.start, s.end) == (0.0, 3.0)
    assert s(2.0) == pytest.approx(0.0) and s(0.5) == pytest.approx(0.25)


@pytest.mark.parametrize("value,words", [
    ([[0.0, 1.0]], "at least two"),
    ([[0.0, 1.0], [0.0, 2.0]], "does not increase"),
    ([[0.0, 1.0], [1.0, float("nan")]], "not finite"),
    ("missing.txt", "no such file"),
    (True, "expected a number"),
])
def test_bad_series_are_refused(value, words, tmp_path):
    with pytest.raises(SeriesError, match=words):
        read_series(value, tmp_path, "[boundary.x_lo] discharge")


def test_a_bad_line_in_a_file_names_the_line_not_its_content(tmp_path):
    f = tmp_path / "q.csv"
    f.write_text("t,q\n0,1\n1,secret\n")
    with pytest.raises(SeriesError) as e:
        read_series("q.csv", tmp_path, "[boundary.x_lo] discharge")
    assert "line 3" in str(e.value) and "secret" not in str(e.value)


def test_coverage():
    check_covers(read_series([[0.0, 1.0], [10.0, 1.0]]), 10.0, "k")
    with pytest.raises(SeriesError, match="not the run"):
        check_covers(read_series([[0.0, 1.0], [5.0, 1.0]]), 10.0, "k")


def _raw(**domain):
    raw = {"case": {"dim": 1, "scene": "lake"}, "domain": {"x": [0.0, 10.0], **domain},
           "lake": {"eta": 1.0}, "particles": {"spacing": 0.5}, "run": {"t_end": 10.0}}
    return raw


@pytest.mark.parametrize("domain,boundary,words", [
    ({"x_lo": "inflow"}, {}, ["[boundary.x_lo] discharge", "missing"]),
    ({"x_lo": "inflow"}, {"x_lo": {"discharge": 1.0, "speed": 2}}, ["speed", "unknown key"]),
    ({}, {"x_lo": {"discharge": 1.0}}, ["[boundary.x_lo]", "wall"]),
    ({"x_lo": "inflow"}, {"x_lo": {"discharge": [[0, 1], [5, 1]]}}, ["discharge", "not the run"]),
    ({"x_lo": "inflow"}, {"x_lo": {"discharge": [[0, 1], [10, -1]]}}, ["discharge", "negative"]),
    ({"x_lo": "wave"}, {"x_lo": {"wave": [[1, 0], [20, 0]]}}, ["wave", "starts at t = 1"]),
    ({"x_hi": "outflow"}, {"x_hi": {"stage": 1.0, "level": 1.0}}, ["[boundary.x_hi]", "both"]),
    ({"x_lo": "stage"}, {"x_lo": {"stage": "nope.csv"}}, ["stage", "no such file"]),
    ({"y_lo": "wall"}, {}, ["y_lo", "1D case"]),
])
def test_bad_boundary_tables_are_refused(domain, boundary, words):
    raw = _raw(**domain)
    if boundary:
        raw["boundary"] = boundary
    with pytest.raises(config.CaseError) as e:
        config.from_dict(raw, "/tmp/case.toml")
    msg = str(e.value)
    assert msg.startswith("/tmp/case.toml")
    for w in words:
        assert w in msg, (w, msg)


def test_a_wave_series_may_end_before_the_run_and_y_sides_is_a_shorthand():
    raw = _raw(x_lo="wave")
    raw["boundary"] = {"x_lo": {"wave": [[0, 0], [2, 0.1]]}}
    case = config.from_dict(raw, "/tmp/case.toml")
    assert case.boundary["x_lo"]["wave"] == [[0, 0], [2, 0.1]]
    raw2 = {"case": {"dim": 2, "scene": "lake"}, "domain": {"x": [0.0, 4.0], "y": [0.0, 2.0],
            "y_sides": "wall", "y_hi": "outflow"}, "lake": {"eta": 1.0},
            "particles": {"spacing": 0.5}, "run": {"t_end": 1.0}}
    c2 = config.from_dict(raw2, "/tmp/case.toml")
    assert (c2.domain.y_lo, c2.domain.y_hi) == ("wall", "outflow")
    back = config.from_dict(__import__("tomllib").loads(config.to_toml(case)), "/tmp/case.toml")
    assert back.boundary == case.boundary


def test_the_integral_is_the_interpolants_exact_trapezoid_sum():
    s = read_series([[0.0, 0.0], [2.0, 4.0], [4.0, 4.0], [6.0, 0.0]])
    assert s.integral(0.0, 6.0) == 16.0                  # 4 + 8 + 4: trapezoids between samples
    assert s.integral(1.0, 3.0) == pytest.approx(7.0, rel=1e-15)     # (2 + 4) / 2 + 4 across a sample
    assert s.integral(0.5, 0.75) == pytest.approx(0.25 * 1.25, rel=1e-15)  # within one interval
    assert s.integral(6.0, 8.0) == 0.0 and s.integral(-1.0, 0.0) == 0.0    # held at its ends
    assert s.integral(3.0, 3.0) == 0.0
    cuts = np.linspace(0.0, 6.0, 38)
    pieces = sum(s.integral(a, b) for a, b in zip(cuts[:-1], cuts[1:]))
    assert pieces == pytest.approx(16.0, rel=1e-14)      # step by step: the same integral
    assert read_series(2.5).integral(1.0, 3.0) == 5.0
