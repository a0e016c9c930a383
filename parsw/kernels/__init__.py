"""Pure @njit kernels over numpy arrays. They know nothing of MPI, I/O or case files.

Every kernel here is compiled with the flags in `JIT` (one place); set NUMBA_DISABLE_JIT=1 to run
them as plain Python (coverage, debugging).
"""
import os
from pathlib import Path


def _cache_dir():
    """Where Numba keeps compiled kernels: NUMBA_CACHE_DIR when set, else a folder beside the
    sources when they can be written (a checkout), else the user's cache
    ($XDG_CACHE_HOME or ~/.cache)/parsw/numba (an installed package in a read-only
    site-packages, where Numba would otherwise recompile on every run)."""
    here = Path(__file__).resolve().parent
    if os.access(here, os.W_OK):
        return None                       # Numba's default: __pycache__ beside the sources
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return str(base / "parsw" / "numba")


if "NUMBA_CACHE_DIR" not in os.environ and (_dir := _cache_dir()) is not None:
    os.environ["NUMBA_CACHE_DIR"] = _dir

import numba  # noqa: E402  (after the cache directory is chosen)

JIT = dict(cache=True, error_model="numpy", boundscheck=False)


def njit(fn=None, **options):
    """Compile `fn` with the project's JIT flags: @njit, or @njit(inline="always") and the like
    for a small helper that Numba is to inline at every call (its extra `options`)."""
    if fn is None:
        return lambda f: numba.njit(**JIT, **options)(f)
    return numba.njit(**JIT, **options)(fn)
