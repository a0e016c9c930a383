"""Inputs checked before any work (the hostile user's table): each bad input is refused with exit
2 and a message naming the file, the key and what was expected; nothing is computed, nothing is
written outside the output folder, and no message quotes a file's content."""
import tomllib

import pytest

from parsw import config, output_budget
from parsw.case_toml import toml_value
from parsw.cli import run_case
from tests.conftest import CASES

LAKE_1D = """
[case]
dim = 1
scene = "lake"
[domain]
x = [0.0, 10.0]
[lake]
eta = 1.0
[bed]
dem = "bed.asc"
{extra}
[particles]
spacing = 0.5
[run]
t_end = 0.1
"""


def _dem(path, cells="0 0 0 0 0 0 0 0 0 0 0", cellsize=1.0, x0=0.0, n=11):
    path.write_text(f"ncols {n}\nnrows 1\nxllcorner {x0}\nyllcorner -0.5\ncellsize {cellsize}\n"
                    f"NODATA_value -9999\n{cells}\n")


def _refused(tmp_path, capsys, text, *words, name="case.toml"):
    path = tmp_path / name
    path.write_text(text)
    out = tmp_path / "out"
    assert run_case(path, out, quiet=True) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "Traceback" not in err, err
    for w in words:
        assert w in err, err
    assert not (out / "final.h5").exists()
    return err


def _raw_text(name, **sets):
    raw = tomllib.loads((CASES / name).read_text())
    for key, value in sets.items():
        section, k = key.split(".")
        raw.setdefault(section, {})[k] = value
    lines = []
    for section, table in raw.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("name,spacing", [("dambreak_1d.toml", 1e-6), ("dambreak_2d.toml", 0.01)])
def test_a_lattice_too_large_for_memory_is_refused_before_allocating(tmp_path, capsys, name,
                                                                    spacing):
    _refused(tmp_path, capsys, _raw_text(name, **{"particles.spacing": spacing}),
             "[particles] spacing", "nodes", "GB", "expected a spacing of at least")


@pytest.mark.parametrize("key,value", [("particles.hsml_factor", 1e6),
                                       ("particles.hsml_factor", 1e-6),
                                       ("viscosity.alpha", 1e3), ("viscosity.beta", -1.0)])
def test_out_of_range_numerics_are_refused(tmp_path, capsys, key, value):
    section, k = key.split(".")
    _refused(tmp_path, capsys, _raw_text("dambreak_1d.toml", **{key: value}),
             f"[{section}] {k}", "expected a number from")


@pytest.mark.parametrize("cells,cellsize,x0,words", [
    ("0 0 nan 0 0 0 0 0 0 0 0", 1.0, 0.0, "non-finite"),
    ("0 0 inf 0 0 0 0 0 0 0 0", 1.0, 0.0, "non-finite"),
    ("0 0 0 0 0 0 0 0 0 0 0", 0.0, 0.0, "expected a positive cell size"),
    ("0 0 0 0 0 0 0 0 0 0 0", -1.0, 0.0, "expected a positive cell size"),
    ("0 0 -9999 0 0 0 0 0 0 0 0", 1.0, 0.0, "NODATA"),
    ("0 0 0 0 0 0 0 0 0 0 0", 1.0, 3.0, "not the whole domain"),
])
def test_bad_dems_are_refused(tmp_path, capsys, cells, cellsize, x0, words):
    _dem(tmp_path / "bed.asc", cells, cellsize, x0)
    _refused(tmp_path, capsys, LAKE_1D.format(extra=""), "[bed] dem", words)


def test_a_dem_short_of_the_domain_runs_when_clamping_is_asked(tmp_path):
    _dem(tmp_path / "bed.asc", x0=3.0)
    path = tmp_path / "case.toml"
    path.write_text(LAKE_1D.format(extra='outside = "clamp"'))
    assert run_case(path, tmp_path / "out", quiet=True) == 0


def test_a_dem_error_never_quotes_the_file(tmp_path, capsys):
    secret = tmp_path / "secret.asc"
    secret.write_text("root:$6$very-secret-hash:19000:0:99999:7:::\nmore secret lines\n")
    text = LAKE_1D.format(extra="").replace('dem = "bed.asc"', f'dem = "{secret}"')
    err = _refused(tmp_path, capsys, text, "not an ESRI ASCII grid")
    assert "secret" not in err.replace(str(secret), ""), err


@pytest.mark.parametrize("polygon,words", [
    ([[10.0, 1.0], [13.0, 2.0], [12.0, 1.0], [10.0, 2.0]], "cross"),          # a bow tie
    ([[40.0, 1.0], [45.0, 1.0], [42.0, 2.0]], "entirely outside the domain"),
    ([[0.0, 0.0], [36.0, 0.0], [36.0, 3.6], [0.0, 3.6]], "cover the whole domain"),
])
def test_bad_obstacles_are_refused(tmp_path, capsys, polygon, words):
    raw = tomllib.loads((CASES / "building_2d.toml").read_text())
    raw["obstacles"] = {"bad": polygon}
    path = tmp_path / "case.toml"
    path.write_text(_raw_from(raw))
    assert run_case(path, tmp_path / "out", quiet=True) == 2
    err = capsys.readouterr().err
    assert "[obstacles]" in err and words in err, err


def _raw_from(raw):
    lines = []
    for section, table in raw.items():
        lines.append(f"[{section}]")
        lines += [f"{k if k.isidentifier() else toml_value(k)} = {toml_value(v)}"
                  for k, v in table.items()]
    return "\n".join(lines) + "\n"


def test_names_that_become_files_are_restricted(tmp_path, capsys):
    _refused(tmp_path, capsys, _raw_text("dambreak_1d.toml", **{"case.name": "../../x"}),
             "[case] name", "letters, digits")
    assert not (tmp_path.parent.parent / "x").exists()
    raw = tomllib.loads((CASES / "dambreak_1d.toml").read_text())
    raw["gauges"] = {"a,b": 100.0}
    _refused(tmp_path, capsys, _raw_from(raw), "[gauges] 'a,b'", "CSV column")


def test_the_memory_check_counts_this_nodes_share_of_a_job(monkeypatch):
    """Each rank sets up its own strip: a lattice far too large for one node is accepted in a
    job that spreads it over enough ranks (Open MPI's and SLURM's variables), and refused when
    this node would hold too much of it."""
    assert output_budget.launch_ranks({}) == (1, 1)
    assert output_budget.launch_ranks({"OMPI_COMM_WORLD_SIZE": "64", "OMPI_COMM_WORLD_LOCAL_SIZE": "16"}) == (64, 16)
    assert output_budget.launch_ranks({"SLURM_NTASKS": "256", "SLURM_NTASKS_PER_NODE": "32"}) == (256, 32)
    big = ["particles.spacing=0.01"]            # 1e9 nodes, about 550 GB in all
    for k in ("OMPI_COMM_WORLD_SIZE", "OMPI_COMM_WORLD_LOCAL_SIZE", "PMI_SIZE", "PMIX_SIZE",
              "SLURM_NTASKS", "SLURM_NTASKS_PER_NODE", "MPI_LOCALNRANKS"):
        monkeypatch.delenv(k, raising=False)
    with pytest.raises(config.CaseError, match="GB to set up on this node"):
        config.with_overrides(config.load(CASES / "dambreak_2d.toml"), big)
    monkeypatch.setenv("OMPI_COMM_WORLD_SIZE", "4096")
    monkeypatch.setenv("OMPI_COMM_WORLD_LOCAL_SIZE", "2")
    config.with_overrides(config.load(CASES / "dambreak_2d.toml"), big)       # 0.27 GB here
