"""docs/api.md: its python code blocks run as they stand (from the repository root)."""
import os
import re
import subprocess
import sys
import tempfile

import pytest

from tests.conftest import ROOT

API = ROOT / "docs" / "api.md"


def python_blocks(text):
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_api_md_has_examples():
    blocks = python_blocks(API.read_text())
    assert len(blocks) >= 3
    joined = "\n".join(blocks)
    for used in ("config.from_dict", "Simulation(case)", "run_case(", "volume_ledger()",
                 "Gauges(", "config.load("):
        assert used in joined, used


@pytest.mark.parametrize("k", range(len(python_blocks(API.read_text()))))
def test_api_md_block_runs(k, monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))     # the examples' scratch folders
    code = python_blocks(API.read_text())[k]
    exec(compile(code, f"{API}:block{k}", "exec"), {"__name__": f"api_md_block{k}"})


def test_import_parsw_loads_neither_mpi_nor_numba_and_exports_lazily():
    code = ("import sys, parsw\n"
            "assert 'mpi4py' not in sys.modules and 'numba' not in sys.modules, sorted(sys.modules)\n"
            "from parsw.cli import run_case\n"
            "from parsw.simulation import Simulation\n"
            "assert parsw.run_case is run_case and parsw.Simulation is Simulation\n"
            "assert 'run_case' in dir(parsw)\n"
            "try:\n    parsw.nope\nexcept AttributeError:\n    pass\nelse:\n    raise SystemExit(1)\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr


PHYSICS = ROOT / "docs" / "physics.md"


def test_physics_md_has_the_sections_the_code_cites():
    text = PHYSICS.read_text()
    headings = re.findall(r"^## (\d+)\. ", text, flags=re.M)
    assert headings == [str(k) for k in range(1, 10)]
    for item in ("9a", "9b", "9e", "9f"):
        assert f"**{item} " in text, item
    for ref in ("De Leffe", "Vacondio", "Vila", "SWASHES", "Bonet"):
        assert ref in text, ref
    for form in ("variational", "vila", "eta_gradient", "vila_muscl", "eta_mean", "hybrid"):
        assert f"**{form}**" in text, form


def test_readme_and_keys_point_to_docs():
    readme = (ROOT / "README.md").read_text()
    assert re.findall(r"(?<![/\w])physics\.md", readme) == []      # always docs/physics.md
    assert "docs/physics.md" in readme and "docs/api.md" in readme
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-m", "parsw", "keys"], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "docs/physics.md" in r.stdout.splitlines()[0]
    assert "level_upstream" in r.stdout
