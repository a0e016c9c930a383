"""Pure @njit kernels over numpy arrays. They know nothing of MPI, I/O or case files.

Every kernel here is compiled with the flags in `JIT` (one place); set NUMBA_DISABLE_JIT=1 to run
them as plain Python (coverage, debugging).
"""
import numba

JIT = dict(cache=True, error_model="numpy", boundscheck=False)


def njit(fn):
    """Compile `fn` with the project's JIT flags."""
    return numba.njit(**JIT)(fn)
