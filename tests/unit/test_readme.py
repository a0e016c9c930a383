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


def test_the_readme_opens_with_the_run_and_test_commands():
    """The README's first code block, before its first section, is the two commands: run the
    main job and run the tests; CI (.ci/run) runs that test command."""
    first = re.search(r"^```bash\n(.*?)^```", README, flags=re.S | re.M)
    assert first and first.start() < README.index("\n## "), "the commands come before any section"
    commands = [line.split("#")[0].strip() for line in first.group(1).splitlines()]
    assert commands == ["launch/run", "launch/test"]
    ci = ROOT / ".ci" / "run"
    if ci.is_file():
        assert re.search(r"\bexec launch/test\b", ci.read_text()), "CI runs the README's test command"


def layout_entries(text):
    """The parsw paths the README's Layout section lists: the first word of each line of its code
    block that starts with `parsw/` (continuation lines are indented), a package's `__init__.py`
    written as its folder."""
    section = re.search(r"^## Layout\n(.*?)(?=^## |\Z)", text, flags=re.S | re.M)
    assert section, "the README has a '## Layout' section"
    block = re.search(r"^```\n(.*?)^```", section.group(1), flags=re.S | re.M)
    assert block, "the Layout section lists the modules in a code block"
    entries = [line.split()[0] for line in block.group(1).splitlines() if line.startswith("parsw/")]
    return [e[:-len("__init__.py")] if e.endswith("/__init__.py") else e for e in entries]


def package_tree(root):
    """Every module of the package on disk now, relative to the root: each parsw/**/*.py, a
    package's __init__.py as its folder (parsw/__init__.py as parsw/)."""
    found = set()
    for path in (root / "parsw").rglob("*.py"):
        rel = path.relative_to(root)
        if any(part == "__pycache__" or part.startswith(".") for part in rel.parts):
            continue
        name = rel.as_posix()
        found.add(name[:-len("__init__.py")] if path.name == "__init__.py" else name)
    return found


def test_the_layout_lists_every_module_and_nothing_else():
    listed = layout_entries(README)
    on_disk = package_tree(ROOT)
    assert "parsw/cli.py" in on_disk and "parsw/kernels/" in on_disk
    repeated = sorted({e for e in listed if listed.count(e) > 1})
    missing = sorted(on_disk - set(listed))
    extra = sorted(set(listed) - on_disk)
    assert not (missing or extra or repeated), (
        "README.md's Layout section and parsw/ differ: "
        f"missing from the Layout {missing}; listed but not on disk {extra}; listed twice {repeated}")


def test_the_layout_check_reads_folders_modules_and_continuations(tmp_path):
    for name in ("parsw/__init__.py", "parsw/a.py", "parsw/sub/__init__.py", "parsw/sub/b.py",
                 "parsw/sub/__pycache__/b.cpython-312.py"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("")
    text = ("## Layout\n\n```\nparsw/__init__.py   the package\nparsw/a.py          a, with\n"
            "                    parsw/sub/c.py in a continuation line\nparsw/sub/          sub\n"
            "parsw/gone.py       gone\ntests/unit          tests\n```\n\n## Next\n\n```\nparsw/x.py\n```\n")
    listed = layout_entries(text)
    assert listed == ["parsw/", "parsw/a.py", "parsw/sub/", "parsw/gone.py"]
    tree = package_tree(tmp_path)
    assert tree == {"parsw/", "parsw/a.py", "parsw/sub/", "parsw/sub/b.py"}
    assert sorted(tree - set(listed)) == ["parsw/sub/b.py"]
    assert sorted(set(listed) - tree) == ["parsw/gone.py"]
