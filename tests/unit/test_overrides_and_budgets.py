"""--set equals writing the key in the file (checked together, whatever the order); the memory
check and --dry-run count the flood map; bounds on physical constants; output intervals that
would write a file per step, or more files than the disk takes, refused before the run."""
import math

import pytest

from parsw import config, output_budget
from parsw.cli import main
from tests.conftest import CASES

DB1 = CASES / "dambreak_1d.toml"


def test_a_set_key_acts_as_written_in_the_file(tmp_path):
    text = DB1.read_text().replace("[friction]", "").replace(
        "[run]", "[friction]\ndry_depth = 0.05\n\n[run]")
    assert "dry_depth = 0.05" in text
    p = tmp_path / "dambreak_1d.toml"
    p.write_text(text)
    in_file = config.load(p)
    by_set = config.with_overrides(config.load(DB1), ["friction.dry_depth=0.05"])
    assert in_file.particles.wet_depth == by_set.particles.wet_depth == 0.05
    assert by_set.friction.depth_floor == 0.05
    assert config.to_toml(in_file) == config.to_toml(by_set)
    # after Case.replace too: the replaced keys count as written
    later = config.with_overrides(config.load(DB1).replace("particles", spacing=4.0),
                                  ["friction.dry_depth=0.05"])
    assert (later.particles.spacing, later.particles.wet_depth) == (4.0, 0.05)


def test_set_values_are_checked_together_not_in_order():
    # each alone leaves the dam outside the domain; together they are a valid case
    a, b = "domain.x=[0.0, 4000.0]", "dam_break.dam_x=3000.0"
    base = config.load(DB1)
    with pytest.raises(config.CaseError):
        config.with_overrides(base, ["dam_break.dam_x=3000.0"])
    one = config.with_overrides(base, [a, b])
    two = config.with_overrides(base, [b, a])
    assert one == two and one.dam_break.dam_x == 3000.0


def test_set_reaches_a_table_inside_a_section():
    case = config.with_overrides(config.load(CASES / "valley_2d.toml"),
                                 ["boundary.y_lo.discharge=[[0.0, 0.0], [100.0, 1.0]]"])
    assert case.boundary["y_lo"]["discharge"] == [[0.0, 0.0], [100.0, 1.0]]


@pytest.mark.parametrize("kv, words", [
    ("numerics.gravity=1e300", ["[numerics] gravity", "from 0.01 to 1000"]),
    ("numerics.gravity=0", ["[numerics] gravity"]),
    ("friction.manning=5", ["[friction] manning", "from 0 to 1"]),
    ("numerics.depth_tol=nan", ["[numerics] depth_tol"]),
    ("output.snapshot_every=1e-9", ["[output] snapshot_every", "at most 100000"]),
    ("output.checkpoint_every=1e-9", ["[output] checkpoint_every", "at most 100000"]),
])
def test_physical_constants_and_output_counts_are_bounded(kv, words):
    with pytest.raises(config.CaseError) as e:
        config.with_overrides(config.load(DB1), [kv])
    assert all(w in str(e.value) for w in words), str(e.value)


def test_an_output_interval_shorter_than_the_first_step_is_refused(tmp_path, capsys):
    rc = main(["run", str(DB1), "--out", str(tmp_path / "o"), "--quiet",
               "--set", "output.snapshot_every=0.001"])
    err = capsys.readouterr().err
    assert rc == 2 and "[output] snapshot_every" in err and "first time step" in err
    assert not (tmp_path / "o" / "snapshots").exists()


def test_output_that_does_not_fit_on_the_disk_is_refused(tmp_path, monkeypatch):
    case = config.with_overrides(config.load(DB1), ["output.snapshot_every=0.5"])
    need = output_budget.disk_need(case, 500)
    assert need["snapshots"] == 61 * 500 * output_budget.SNAPSHOT_BYTES
    assert output_budget.disk_problem(case, 500, tmp_path) is None

    class Small:
        f_bavail, f_frsize = 10, 4096              # 40 kB free
    monkeypatch.setattr(output_budget.os, "statvfs", lambda folder: Small)
    msg = output_budget.disk_problem(case, 500, tmp_path)
    assert "snapshot_every" in msg and "GB are free" in msg


def test_the_memory_check_and_dry_run_count_the_flood_map(tmp_path, monkeypatch, capsys):
    fine = ["output.flood_cell=0.0005"]           # 1.5e9 cells of 0.5 mm over monai's basin
    case = config.with_overrides(config.load(CASES / "monai.toml"), fine)
    total, parts = output_budget.memory_need(case)
    cells = output_budget.flood_cells(case)
    assert cells == pytest.approx(5.488 * 3.402 / 0.0005 ** 2, rel=1e-3)
    assert parts["flood map"] == cells * output_budget.flood_bytes_per_cell()
    assert main(["run", str(CASES / "monai.toml"), "--dry-run", "--set", fine[0]]) == 0
    out = capsys.readouterr().out
    mb = float(out.split("memory: about ")[1].split(" MB")[0])
    assert mb == pytest.approx(total / 1e6, rel=0.05)
    # a node with 1 GB: refused before anything is allocated, naming the flood map's key
    monkeypatch.setattr(output_budget, "available_memory", lambda: 1e9)
    with pytest.raises(config.CaseError) as e:
        config.with_overrides(config.load(CASES / "monai.toml"), fine)
    assert "[output] flood_cell" in str(e.value) and "flood map" in str(e.value)
    assert math.isfinite(total)


def test_a_clamped_fine_dem_is_refused_by_the_memory_check_before_allocating(tmp_path):
    """A 1 mm-cell DEM of 20 x 20 cells clamped over a 60 x 40 m domain: the flood map on the
    DEM's grid would be 2.4e9 cells (about 110 GB): refused at load, naming output.flood_cell."""
    dem = tmp_path / "tiny.asc"
    dem.write_text("ncols 20\nnrows 20\nxllcorner 0.0\nyllcorner 0.0\ncellsize 0.001\n"
                   + "\n".join(" ".join(["0.0"] * 20) for _ in range(20)) + "\n")
    case = tmp_path / "clamp.toml"
    case.write_text('[case]\ndim = 2\nscene = "lake"\n[domain]\nx = [0.0, 60.0]\ny = [0.0, 40.0]\n'
                    'y_sides = "wall"\n[lake]\neta = 1.0\n[bed]\ndem = "tiny.asc"\n'
                    'outside = "clamp"\n[particles]\nspacing = 1.0\n[run]\nt_end = 1.0\n')
    with pytest.raises(config.CaseError) as e:
        config.load(case)
    assert "[output] flood_cell" in str(e.value) and "2.4e+09 cells" in str(e.value)
    case.write_text(case.read_text().replace("[run]", "[output]\nflood_cell = 1.0\n[run]"))
    assert output_budget.flood_cells(config.load(case)) == 60 * 40
