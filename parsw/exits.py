"""How a command ends: its exit status and the one line that says why, on every rank together.
An error in the input ends with 2 (`fail`), a closed output pipe quietly with 141 as a process
ended by SIGPIPE (`closed_pipe`), a file-system error with one line and 2 (`io_error`), a bug
with 1 and one line naming the file its traceback went to (`internal_error`); where one rank
alone meets the error it ends the others (MPI Abort)."""
import os
import sys
import tempfile
import traceback
from pathlib import Path

from parsw.io.atomic import CollectiveOSError, atomic_path


def fail(comm, msg, code=2):
    if comm.Get_rank() == 0:
        print(f"parsw: error: {msg}", file=sys.stderr, flush=True)
    return code


class SelfComm:
    """The communicator of one process before MPI is set up (rank 0 of 1)."""

    def Get_rank(self):
        return 0

    def Get_size(self):
        return 1


CLOSED_PIPE = 141               # 128 + SIGPIPE: what a process ended by a closed pipe returns


def closed_pipe(comm):
    """Quiet end on a closed stdout: later writes (the interpreter's flush at exit included) go
    to /dev/null instead of raising again; the other ranks are ended with this one."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass
    if comm.Get_size() > 1:
        comm.Abort(CLOSED_PIPE)
    return CLOSED_PIPE


def io_message(e):
    """One line for an OSError: its own text where it has no errno (parsw's write errors name
    the file and the cause), else the file and the system's reason."""
    if e.strerror is None:
        return str(e)
    return f"{e.filename}: {e.strerror}" if e.filename else e.strerror


def io_error(comm, e, lock=None):
    """Exit 2 on an OSError, one line: from rank 0 where every rank raised it together
    (io/atomic.CollectiveOSError), else from the rank that raised it, which ends the others."""
    msg = (f"{io_message(e)} (the run stopped; the files already written are whole)")
    if isinstance(e, CollectiveOSError):
        return fail(comm, msg, 2)
    print_err(f"parsw: error: {msg}" if comm.Get_size() == 1 else
               f"parsw: rank {comm.Get_rank()}: error: {msg}")
    if comm.Get_size() > 1:
        if lock is not None:
            lock.release()
        comm.Abort(2)
    return 2


def print_err(line):
    try:
        print(line, file=sys.stderr, flush=True)
    except OSError:
        pass


def internal_error(comm, e, out=None, lock=None):
    """Exit 1 on an unexpected exception (a bug): its traceback written to
    <out>/error-rank<r>.txt (the system's temporary folder where there is no output folder or it
    cannot be written) and one line naming that file; the other ranks are ended with this one."""
    rank = comm.Get_rank()
    text = "".join(traceback.format_exception(type(e), e, e.__traceback__))
    where = None
    if out is not None:
        try:
            where = Path(out) / f"error-rank{rank}.txt"
            with atomic_path(where) as tmp:
                Path(tmp).write_text(text)
        except OSError:
            where = None
    if where is None:
        try:
            fd, name = tempfile.mkstemp(prefix=f"parsw-error-rank{rank}-", suffix=".txt")
            with os.fdopen(fd, "w") as f:
                f.write(text)
            where = Path(name)
        except OSError:
            where = None
    line = f"parsw: rank {rank}: internal error: {type(e).__name__}: {e}"
    print_err(f"{line} (a bug in parsw; traceback in {where.resolve()}: please report it with "
               "that file)" if where is not None else f"{line}\n{text}")
    if comm.Get_size() > 1:
        if lock is not None:
            lock.release()
        comm.Abort(1)
    return 1

