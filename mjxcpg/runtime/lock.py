"""One writer per run directory: an advisory `fcntl` lock that names its holder.

The lock is a file `.lock` in the directory, held with `flock` for as long as the writer runs,
and holding the writer's pid and host, so a second writer is told who has it. The kernel
releases a `flock` when its process dies, however it dies, so a killed run never leaves a
stale lock behind: the file may remain, the lock does not.
"""

from __future__ import annotations

import fcntl
import os
import socket
from pathlib import Path

from mjxcpg.errors import RunLocked

LOCK_FILE = ".lock"


class DirLock:
    """An exclusive advisory lock on a directory; `with DirLock(path):` or acquire/release."""

    def __init__(self, directory: str | os.PathLike):
        self.path = Path(directory) / LOCK_FILE
        self._fd: int | None = None

    def acquire(self) -> DirLock:
        """Take the lock, or raise RunLocked naming the process (pid, host) that holds it."""
        if self._fd is not None:
            return self
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode(errors="replace").strip() or "another process"
            os.close(fd)
            raise RunLocked(
                f"{self.path.parent} is being written by {holder}; wait for it to finish"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on host {socket.gethostname()}\n".encode(), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        """Let the lock go (the file stays; it is only a place to hold the lock on)."""
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor releases the flock
            self._fd = None

    def __enter__(self) -> DirLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
