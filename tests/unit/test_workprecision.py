"""The work-precision study: its scoring helpers against hand-made series, and one tiny run of the
command end to end (CSV rows for every configuration and spacing, peer rows, the picture)."""
import csv
import math

import numpy as np
import pytest

from parsw.studies.workprecision import gauge_scores, main, parse_config, read_peer, time_to_error
from tests.conftest import CASES


def test_time_to_error_is_loglog_between_the_nearest_points():
    pts = [(1e-2, 1.0), (1e-3, 100.0), (1e-4, 1e4)]          # time ~ error^-2
    assert time_to_error(pts, 3e-3) == pytest.approx(1.0 * (1e-2 / 3e-3) ** 2, rel=1e-12)
    assert time_to_error(pts, 1e-5) == pytest.approx(1e6, rel=1e-12)     # extrapolated
    assert math.isnan(time_to_error(pts[:1], 1e-3))


def test_gauge_scores_window_and_rms():
    # a measured pulse and the same pulse 0.2 m too high over the window [arrival - 2, arrival + 8]
    tm = np.arange(0.0, 30.0, 0.01)
    em = np.where((tm > 10) & (tm < 12), 1.0, 0.0)
    t = np.arange(0.0, 30.0, 0.05)
    eta = np.where((t > 10) & (t < 12), 1.0, 0.0) + 0.2
    rms, peak, arr = gauge_scores(t, eta, tm, em)
    assert rms == pytest.approx(0.2, rel=2e-2)
    assert peak == pytest.approx(0.2, rel=1e-12)
    assert arr == pytest.approx(0.0, abs=0.05)           # 0.2 < 25 % of the peak: same arrival


def test_config_parsing_keeps_brackets():
    name, sets = parse_config("wide=domain.x=[0, 100],numerics.cfl=0.5")
    assert name == "wide" and sets == ["domain.x=[0, 100]", "numerics.cfl=0.5"]


def test_workprecision_command_end_to_end(tmp_path):
    peer = tmp_path / "peer.csv"
    peer.write_text("# provenance line\nname,spacing,elements,run_s,error\n"
                    "fv,10,4000,0.3,0.01\nfv,5,16000,2.4,0.005\n")
    assert len(read_peer(peer)) == 2
    out = tmp_path / "wp"
    rc = main([str(CASES / "dambreak_2d.toml"), "--spacing", "25", "12.5", "--set", "run.t_end=5",
               "--config", "rk=numerics.integrator=rk4,numerics.cfl=0.5", "--peer", str(peer),
               "--target", "0.01", "--out", str(out)])
    assert rc == 0
    rows = list(csv.DictReader(open(out / "workprecision.csv")))
    assert [(r["config"], float(r["spacing"])) for r in rows] == [
        ("shipped", 25.0), ("shipped", 12.5), ("rk", 25.0), ("rk", 12.5), ("peer:fv", 10.0),
        ("peer:fv", 5.0)]
    for r in rows[:4]:
        assert 0 < float(r["error"]) < 0.1 and float(r["run_s"]) > 0
    # leapfrog (the default): one evaluation per step (+ the first); rk4: four
    lf, rk = rows[0], rows[2]
    assert int(lf["evaluations"]) == int(lf["steps"]) + 1
    assert int(rk["evaluations"]) == 4 * int(rk["steps"]) + 1
    assert (out / "workprecision.png").stat().st_size > 1000


def test_workprecision_refuses_a_case_without_an_error_measure(tmp_path, capsys):
    assert main([str(CASES / "lake_bump_1d.toml"), "--spacing", "0.05", "--out", str(tmp_path)]) == 2
    assert "no error measure" in capsys.readouterr().out


@pytest.mark.parametrize("name,spacing,sets,bound", [
    # measured: 12.6 mm (dx 0.5), 0.36 % (column at dx 0.05), 7.6 % crest loss (dx 0.5)
    ("conical_island.toml", 0.5, ["run.t_end=10.5"], 0.02),
    ("column_2d.toml", 0.05, ["run.t_end=0.3"], 0.01),
    ("solitary_1d.toml", 0.5, [], 0.15),
])
def test_every_error_measure_scores_its_case(tmp_path, name, spacing, sets, bound):
    out = tmp_path / "wp"
    args = [str(CASES / name), "--spacing", str(spacing), "--out", str(out)]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    (row,) = list(csv.DictReader(open(out / "workprecision.csv")))
    assert 0.0 < float(row["error"]) < bound
    if name == "conical_island.toml":
        assert 0.0 <= float(row["peak_error"]) < 1.0 and float(row["arrival_error_s"]) < 1.0
    if name == "solitary_1d.toml":
        assert abs(float(row["celerity_error"])) < 0.01
