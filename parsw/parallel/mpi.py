"""The MPI module parsw uses: mpi4py's where it is installed, else the 1-rank stand-in of
parallel/serial.py (a plain `pip install parsw` runs serially, the same code path).
`HAVE_MPI` says which."""
try:
    from mpi4py import MPI
    HAVE_MPI = True
except ImportError:                  # pragma: no cover - tested in a venv without mpi4py
    from parsw.parallel import serial as MPI
    HAVE_MPI = False

__all__ = ["MPI", "HAVE_MPI"]
