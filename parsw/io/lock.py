"""One run per output folder: `parsw run` holds `<out>/.parsw.lock` while it runs, created
atomically with the holder's pid, host and start time already in it (written to a private file
first, created exclusively under an unpredictable name with no symbolic link followed, then
hard-linked to the lock name, which fails if the name exists, a planted link included), so a
second run never reads a lock that exists but is still empty. A second run into a
held folder is refused, naming the holder; a lock left by a run that is gone (its pid no longer
alive on this host) is taken over with a notice."""
import json
import os
import socket
import stat
import sys
import time
from pathlib import Path

from parsw.io.atomic import NOFOLLOW, create_exclusive

NAME = ".parsw.lock"


class LockError(RuntimeError):
    """The output folder is in use by another run."""


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:          # alive, someone else's
        return True
    return True


class OutputLock:
    """The lock of one output folder (rank 0 takes it; `release` removes it)."""

    def __init__(self, folder):
        self.path = Path(folder) / NAME
        self.held = False

    def acquire(self):
        me = dict(pid=os.getpid(), host=socket.gethostname(),
                  start=time.strftime("%Y-%m-%d %H:%M:%S %Z"))
        fd, tmp = create_exclusive(self.path.parent, f"{NAME}.")
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(me))
        try:
            for _ in range(2):
                try:
                    self._create(tmp)
                except FileExistsError:
                    holder = self._holder()
                    if holder is not None and holder.get("host") == me["host"] \
                            and isinstance(holder.get("pid"), int) and not _alive(holder["pid"]):
                        print(f"parsw: {self.path.parent}: taking over the lock of run pid "
                              f"{holder['pid']} (started {holder.get('start')}), which is gone",
                              file=sys.stderr, flush=True)
                        self.path.unlink(missing_ok=True)
                        continue
                    who = (f"pid {holder.get('pid')} on {holder.get('host')} since "
                           f"{holder.get('start')}" if holder else "an unknown run (unreadable lock)")
                    raise LockError(f"{self.path.parent}: output folder in use by {who} (lock "
                                    f"{self.path}); wait for that run, choose another --out, or "
                                    "remove the lock file if that run is gone") from None
                self.held = True
                return self
        finally:
            tmp.unlink(missing_ok=True)
        raise LockError(f"{self.path}: could not take the output folder's lock")

    def _create(self, tmp):
        """Make the lock name point at the filled private file; where the file system has no
        hard links, create it exclusively and fill it (a reader may then briefly see it empty)."""
        try:
            os.link(tmp, self.path)
        except FileExistsError:
            raise
        except OSError:
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY | NOFOLLOW, 0o644)
            with os.fdopen(fd, "w") as f:
                f.write(tmp.read_text())

    def _holder(self):
        """The holder's record, or None where the lock cannot be read as one (a symbolic link, a
        FIFO or anything but a small regular file is not read)."""
        try:
            fd = os.open(self.path, os.O_RDONLY | NOFOLLOW | getattr(os, "O_NONBLOCK", 0))
            try:
                if not stat.S_ISREG(os.fstat(fd).st_mode):
                    return None
                return json.loads(os.read(fd, 65536).decode())
            finally:
                os.close(fd)
        except (OSError, ValueError):
            return None

    def release(self):
        if self.held:
            self.path.unlink(missing_ok=True)
            self.held = False
