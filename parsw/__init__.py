"""parsw: MPI-parallel SPH for the shallow-water equations (flood and tsunami run-up)."""

__version__ = "0.1.0"
GRAVITY = 9.81
