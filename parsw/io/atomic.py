"""Whole-or-nothing files: write to a temporary name in the same folder, then rename. The
temporary name is unpredictable (a random suffix) and created exclusively (O_CREAT | O_EXCL |
O_NOFOLLOW), so a file or symbolic link planted in the folder is never written through; the
final os.replace renames onto the name itself (a symbolic link there is replaced, not followed).
The temporary names being written are registered, so that a run stopped hard (stop.py: a second
signal) removes them."""
import os
import secrets
from contextlib import contextmanager
from pathlib import Path

TEMPORARY = set()

# O_NOFOLLOW where the platform has it: opening a name that is a symbolic link fails (ELOOP)
NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)


class CollectiveOSError(OSError):
    """An I/O error raised on every rank together (a collective write that failed): each rank
    may return from it without the others waiting."""


def remove_temporaries():
    """Remove every registered temporary file (a run being stopped at once)."""
    for p in list(TEMPORARY):
        try:
            os.unlink(p)
        except OSError:
            pass
        TEMPORARY.discard(p)


def create_exclusive(folder, prefix, suffix="", mode=0o666):
    """Create a new empty file `folder/<prefix><random><suffix>` that did not exist (no symbolic
    link followed); returns (fd open for writing, path). The mode is reduced by the umask."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | NOFOLLOW | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):
        path = Path(folder) / f"{prefix}{secrets.token_hex(8)}{suffix}"
        try:
            return os.open(path, flags, mode), path
        except FileExistsError:
            continue
    raise FileExistsError(f"{folder}: no free temporary name for {prefix}*{suffix}")


def temporary_beside(path):
    """A new, empty temporary file beside `path` (created exclusively, registered in TEMPORARY);
    returns its path as a string."""
    path = Path(path)
    fd, tmp = create_exclusive(path.parent, f".{path.name}.", ".tmp")
    os.close(fd)
    TEMPORARY.add(str(tmp))
    return str(tmp)


def open_for_writing(path, binary=True):
    """Open an existing temporary file for writing (truncated), refusing a symbolic link there."""
    fd = os.open(path, os.O_WRONLY | os.O_TRUNC | NOFOLLOW | getattr(os, "O_CLOEXEC", 0))
    return os.fdopen(fd, "wb" if binary else "w")


@contextmanager
def atomic_path(path):
    """Yield a temporary path beside `path` (an empty file, created exclusively under a random
    name); on success it is renamed to `path`, on error removed."""
    path = Path(path)
    tmp = Path(temporary_beside(path))
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if os.path.lexists(tmp):
            tmp.unlink()
        TEMPORARY.discard(str(tmp))


def check_writable(folder):
    """Create `folder` if needed and prove a file can be written there; raise OSError if not."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    fd, probe = create_exclusive(folder, ".parsw-write-test.")
    try:
        os.write(fd, b"ok")
    finally:
        os.close(fd)
        probe.unlink()
