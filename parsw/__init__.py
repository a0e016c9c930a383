"""parsw: MPI-parallel SPH for the shallow-water equations (flood and tsunami run-up).

`parsw.run_case(path, out)` (what `parsw run` does) and `parsw.Simulation(case)` (a run in
memory) are imported on first use, so that `import parsw` loads neither numba nor MPI; see
docs/api.md."""
import importlib

__version__ = "0.1.0"
GRAVITY = 9.81

_LAZY = {"run_case": ("parsw.cli", "run_case"), "Simulation": ("parsw.simulation", "Simulation")}


def __getattr__(name):
    if name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'parsw' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + list(_LAZY))


__all__ = ["run_case", "Simulation", "GRAVITY", "__version__"]
