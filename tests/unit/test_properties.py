"""Property-based input tests (hypothesis): any case built from a valid one by changing a few keys
to arbitrary values (of any type, including unknown keys and sections) either runs its few steps
(exit 0), is refused with exit 2 and a one-line message naming the file, or stops with exit 3
saying why (health.py: e.g. a dt_min above the first step); never a traceback,
never a file outside the output folder. Examples are derandomized: the same ones on every run and
every rank."""
import math
import os
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from parsw import config
from parsw.case_toml import toml_value
from parsw.cli import run_case
from tests.conftest import CASES

BASE = tomllib.loads((CASES / "dambreak_1d.toml").read_text())
BASE["particles"]["spacing"] = 20.0
BASE.setdefault("run", {})["max_steps"] = 3
BASE.setdefault("output", {})["progress_every"] = 1e9

VALUES = st.one_of(
    st.sampled_from([-1, 0, 1, 3, 10**12, -1.5, 0.0, 1e-9, 0.5, 2.5, 1e9, math.inf, -math.inf,
                     math.nan, True, False, "", "x", "wall", "periodic", "vila", "../../evil",
                     "a,b", [], [1.0], [0.0, 0.0], [1.0, 2.0], [2.0, 1.0], [[0, 0], [1, 0], [0, 1]],
                     {"type": "cone"}, [{"type": "plane"}]]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-10**15, max_value=10**15),
    st.text(max_size=8))
KEYS = [(s, k) for s, table in config.SCHEMA.items() for k in table] + \
    [("case", "nonsense"), ("nosuch", "key"), ("gauges", "g1"), ("obstacles", "house")]
CHANGES = st.lists(st.tuples(st.sampled_from(KEYS), VALUES), min_size=1, max_size=3)


def _toml(raw):
    lines = []
    for section, table in raw.items():
        lines.append(f"[{section}]")
        for k, v in table.items():
            key = k if k.isidentifier() else toml_value(k)
            lines.append(f"{key} = {_value(v)}")
    return "\n".join(lines) + "\n"


def _value(v):
    if isinstance(v, float) and not math.isfinite(v):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, list):
        return "[" + ", ".join(_value(t) for t in v) + "]"
    return toml_value(v)


def _files(folder):
    return {p for p in Path(folder).rglob("*")}


@settings(max_examples=int(os.environ.get("PARSW_PROPERTY_EXAMPLES", 80)), deadline=None,
          derandomize=not os.environ.get("PARSW_PROPERTY_EXAMPLES"),
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(changes=CHANGES)
def test_any_case_runs_or_is_refused_with_a_message(tmp_path_factory, changes, capsys):
    work = tmp_path_factory.mktemp("prop")
    raw = {s: dict(t) for s, t in BASE.items()}
    for (section, key), value in changes:
        raw.setdefault(section, {})[key] = value
    path = work / "case.toml"
    path.write_text(_toml(raw))
    before = _files(work.parent)
    cwd = os.getcwd()
    os.chdir(work)                       # the default output folder is out/<name> from here
    try:
        code = run_case(path, None, quiet=True)
    finally:
        os.chdir(cwd)
    err = capsys.readouterr().err
    assert code in (0, 2, 3), (changes, code, err)
    if code == 3:                        # a run that went wrong (e.g. dt_min above the CFL step)
        assert "Likely cause" in err and "Traceback" not in err, (changes, err)
    if code == 2:
        assert err.startswith("parsw: error: ") and "Traceback" not in err, (changes, err)
        assert str(path) in err or "--set" in err, (changes, err)
    new = _files(work.parent) - before
    outside = [p for p in new if not (p == work / "out" or (work / "out") in p.parents)]
    assert not outside, (changes, outside)
