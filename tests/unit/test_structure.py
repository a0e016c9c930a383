"""The package's structure: its module-level imports form no circle, and the imports made inside
functions are the ones listed here, each with its reason.

The import graph is read from the sources (ast), not by importing them: `import parsw.x`,
`from parsw.x import y` (y a module or a name in parsw.x) and `from parsw import x` are edges of
the module that holds them; an import inside a function (or a lambda) is not run when the module
is imported, so it is left out of the module-level graph and checked against ALLOWED instead."""
import ast
import os
import subprocess
import sys

from tests.conftest import ROOT

PACKAGE = ROOT / "parsw"

# Circles that imports inside functions still close (pairs of modules): none. Any circle, even
# one that only a function's import closes, fails.
KNOWN_CIRCLES = set()

# module -> the modules it imports inside functions, each with why it is not at module level.
# "start-up": `parsw --help` (cli.py) loads no numpy, numba, MPI nor h5py, and `parsw keys`,
# `--dry-run` and reading a case (parsw.config and what it imports) start no MPI (importing
# mpi4py starts it; the study drivers that launch mpirun read cases) and load no h5py
# (test_reading_a_case_starts_no_mpi_and_loads_no_h5py).
ALLOWED = {
    "parsw.cli": {
        "parsw.studies.workprecision",   # start-up: each command's module when it runs
        "parsw.studies.bench",           # start-up
        "parsw.runner",                  # start-up (numba, MPI, h5py)
        "parsw.dry_run",                 # start-up (numba, MPI)
        "parsw.plot",                    # start-up (numpy)
        "parsw.schema",                  # start-up: `parsw keys` only (numba, the forms' kernels)
        "parsw.checks",                  # with schema: `parsw keys` only
        "parsw.parallel.mpi",            # start-up: --help and workprecision start no MPI
        "h5py",                          # start-up: `parsw plot` only
    },
    "parsw.consistency": {
        "rasterio",                      # optional (parsw[geo]): probed for GeoTIFF flood maps
    },
    "parsw.io.raster": {
        "rasterio", "rasterio.crs", "rasterio.transform", "rasterio.windows",   # optional
    },
    "parsw.plot": {
        "matplotlib", "matplotlib.pyplot",   # optional (parsw[plot]), slow: to draw only
        "parsw.config", "parsw.bathymetry",  # a snapshot's bed only: `parsw plot` loads no numba
        "parsw.gauges",                      # plot-gauges reads a CSV: gauges.py loads numba
    },
    "parsw.scenes.lake": {"parsw.parallel.mpi"},      # reading a case starts no MPI
    "parsw.scenes.thacker": {"parsw.parallel.mpi"},   # reading a case starts no MPI
    "parsw.sampling": {"parsw.parallel.mpi"},         # reading a case starts no MPI
    "parsw.parallel.initial": {"parsw.parallel.mpi"},  # --dry-run counts without starting MPI
    "parsw.studies.cost_model": {
        "parsw.parallel.mpi", "parsw.simulation",   # the driver launches mpirun, starts no MPI
    },
}


def _module_name(path):
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))
           if "__pycache__" not in p.parts}


def _imports(module):
    """[(line, imported module, inside a function)] of one module of the package; for
    `from m import n` the module m.n where that is a module of the package, else m."""
    path = MODULES[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = []

    def visit(node, inside):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import):
                out.extend((child.lineno, a.name, inside) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    up = package.split(".")[:len(package.split(".")) - child.level + 1]
                    base = ".".join(up + ([child.module] if child.module else []))
                for a in child.names:
                    sub = f"{base}.{a.name}"
                    out.append((child.lineno, sub if sub in MODULES else base, inside))
            visit(child, inside or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                      ast.Lambda)))
    visit(ast.parse(path.read_text(), str(path)), False)
    return out


def _graph(with_functions):
    """module -> the package's modules it imports (at module level, or also in functions)."""
    graph = {m: set() for m in MODULES}
    for m in MODULES:
        for _, target, inside in _imports(m):
            if (with_functions or not inside) and target in MODULES and target != m:
                graph[m].add(target)
    return graph


def _circles(graph):
    """The strongly connected sets of more than one module (Tarjan), each as a sorted list."""
    index, low, stack, on, found = {}, {}, [], set(), []

    def connect(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                found.append(sorted(group))
    for v in sorted(graph):
        if v not in index:
            connect(v)
    return found


def _cycle_in(graph, group):
    """One cycle through the modules of a strongly connected set: 'a -> b -> ... -> a'."""
    start = group[0]
    path, seen = [start], {start}
    while True:
        nxt = sorted(w for w in graph[path[-1]] if w in group)
        step = next((w for w in nxt if w == start and len(path) > 1), None)
        if step is None:
            step = next((w for w in nxt if w not in seen), nxt[0])
        if step in seen:
            path = path[path.index(step):]
            return " -> ".join(path + [step])
        path.append(step)
        seen.add(step)


def test_the_module_level_import_graph_has_no_circle():
    graph = _graph(with_functions=False)
    assert "parsw.config" in graph and graph["parsw.config"], "the graph was read"
    circles = [_cycle_in(graph, g) for g in _circles(graph)]
    assert circles == [], "module-level import circles: " + "; ".join(circles)


def test_imports_inside_functions_close_no_circle_but_the_known_ones():
    graph = _graph(with_functions=True)
    found = _circles(graph)
    unknown = [_cycle_in(graph, g) for g in found
               if not any(frozenset(g) <= known for known in KNOWN_CIRCLES)]
    assert unknown == [], ("circles closed by imports inside functions (put the shared piece "
                           "where both modules import it at module level): " + "; ".join(unknown))


def test_imports_inside_functions_are_the_listed_ones():
    found = {}
    for m in MODULES:
        for line, target, inside in _imports(m):
            if inside:
                found.setdefault(m, {}).setdefault(target, line)
    listed = ALLOWED
    new = [f"{MODULES[m].relative_to(ROOT)}:{line}: {t}" for m, ts in sorted(found.items())
           for t, line in sorted(ts.items(), key=lambda kv: kv[1]) if t not in listed.get(m, ())]
    assert new == [], ("imports inside functions not in ALLOWED (move each to module level, or "
                       "list it with its reason): " + "; ".join(new))
    stale = [f"{m}: {t}" for m, ts in sorted(ALLOWED.items()) for t in sorted(ts)
             if t not in found.get(m, {})]
    assert stale == [], ("listed in ALLOWED but no longer imported inside a function there "
                         "(remove them): " + "; ".join(stale))


def _modules_loaded(code):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-c", code + "\nimport sys\nprint(' '.join(sys.modules))"],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return set(r.stdout.split())


def test_reading_a_case_starts_no_mpi_and_loads_no_h5py():
    """What the "start-up" and "reading a case" reasons of ALLOWED rest on."""
    loaded = _modules_loaded("from parsw import config\n"
                             "config.load('cases/merewether.toml')")
    for heavy in ("mpi4py", "h5py", "matplotlib"):
        assert heavy not in loaded, heavy


def test_the_command_line_loads_no_numpy_before_a_command_runs():
    loaded = _modules_loaded("import parsw.cli")
    for heavy in ("numpy", "numba", "mpi4py", "h5py"):
        assert heavy not in loaded, heavy
