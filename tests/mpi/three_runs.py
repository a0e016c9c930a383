"""The runs an output's N-ranks test compares: a case run at N ranks, restarted at N ranks from
its first checkpoint, and run on rank 0 alone (the 1-rank reference)."""
import tempfile
from pathlib import Path

from mpi4py import MPI

from parsw.cli import run_case


def three_runs(case_text, comm=MPI.COMM_WORLD):
    """Collective: a folder holding case.toml and the runs par/ (N ranks), res/ (N ranks, from
    par's first checkpoint) and ser/ (rank 0 alone)."""
    d = tempfile.mkdtemp(prefix="parsw-mpi-") if comm.rank == 0 else None
    d = Path(comm.bcast(d, root=0))
    if comm.rank == 0:
        (d / "case.toml").write_text(case_text)
    comm.Barrier()
    assert run_case(d / "case.toml", d / "par", comm=comm, quiet=True) == 0
    ckpt = sorted((d / "par" / "checkpoints").glob("ckpt_*.h5"))[0]
    assert run_case(d / "case.toml", d / "res", comm=comm, restart_path=ckpt, quiet=True) == 0
    if comm.rank == 0:
        assert run_case(d / "case.toml", d / "ser", comm=MPI.COMM_SELF, quiet=True) == 0
    comm.Barrier()
    return d
