"""README facts: every case file, data path, module and option it names exists and agrees with
the case files."""
import importlib.util
import re

import pytest

from parsw import config
from tests.conftest import CASES, ROOT

README = (ROOT / "README.md").read_text()


def test_every_path_the_readme_names_exists():
    paths = set(re.findall(r"(?<![\w/.])((?:cases|launch|tests|parsw|docs)/[\w./-]*\w)", README))
    assert any(p.startswith("cases/") for p in paths)
    missing = sorted(p for p in paths if not any(ROOT.glob(p)))
    assert missing == []


def test_every_module_the_readme_runs_exists():
    modules = set(re.findall(r"python -m (parsw[\w.]*)", README))
    assert "parsw.studies.convergence" in modules
    assert [m for m in sorted(modules) if importlib.util.find_spec(m) is None] == []


def test_every_shipped_case_is_in_the_readme_table():
    listed = set(re.findall(r"^\| `([\w]+\.toml)`(?:, `([\w]+\.toml)`)?", README, flags=re.M))
    names = {n for pair in listed for n in pair if n}
    assert names == {p.name for p in CASES.glob("*.toml")}


def measured_records():
    """{record path relative to the root: shift} of the shipped cases with a measured record."""
    out = {}
    for path in CASES.glob("*.toml"):
        case = config.load(path)
        if case.measured.gauges:
            record = (path.parent / case.measured.gauges).resolve().relative_to(ROOT).as_posix()
            out[record] = case.measured.shift
    return out


def test_the_readme_time_shifts_are_the_cases_own():
    records = measured_records()
    assert records
    pairs = re.findall(r"--measured ([\w./-]+) --shift ([-\d.]+)", README)
    assert pairs, "the README shows how to plot against a measured record"
    for record, shift in pairs:
        assert record in records, record
        assert float(shift) == records[record], (record, shift, records[record])
