"""Whole-or-nothing files: write to a temporary name in the same folder (unique per process),
then rename. The temporary names being written are registered, so that a run stopped hard
(stop.py: a second signal) removes them."""
import os
from contextlib import contextmanager
from pathlib import Path

TEMPORARY = set()


def remove_temporaries():
    """Remove every registered temporary file (a run being stopped at once)."""
    for p in list(TEMPORARY):
        try:
            os.unlink(p)
        except OSError:
            pass
        TEMPORARY.discard(p)


@contextmanager
def atomic_path(path):
    """Yield a temporary path beside `path`; on success it is renamed to `path`, on error removed."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    TEMPORARY.add(str(tmp))
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
        TEMPORARY.discard(str(tmp))


def check_writable(folder):
    """Create `folder` if needed and prove a file can be written there; raise OSError if not."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    probe = folder / f".parsw-write-test{os.getpid()}"
    probe.write_text("ok")
    probe.unlink()
