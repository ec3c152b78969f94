"""Exclusive locks: one process per serial port, one writer per partial recording.

Both are ``flock`` locks, held for as long as the holder has the file open and
released by the kernel when it exits, however it exits: a lock that can be
taken means its holder is gone. The port lock is a small file named after the
port in ``RWP_LOCK_DIR`` (default the system's temporary folder) that holds the
holder's PID and command, so a second opener is told who has the port.
"""

from __future__ import annotations

import fcntl
import os
import sys
import tempfile
from pathlib import Path
from typing import IO

from pipeline.errors import UserError


def try_lock(fh: IO) -> bool:
    """Take an exclusive lock on an open file without waiting; False if another holds it."""
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def lock_dir() -> Path:
    return Path(os.environ.get("RWP_LOCK_DIR") or tempfile.gettempdir())


def port_lock_path(port: str) -> Path:
    real = os.path.realpath(port)
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in real.strip("/"))
    return lock_dir() / f"rwp-port-{safe}.lock"


class PortLock:
    """Hold ``port`` for this process; a second holder gets a one-line error naming the first."""

    def __init__(self, port: str) -> None:
        self.port = port
        self.path = port_lock_path(port)
        self._fh: IO | None = None

    def acquire(self) -> "PortLock":
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fh = open(self.path, "a+", encoding="utf-8")
        except OSError as exc:
            raise UserError(f"{self.path}: cannot create the lock of port {self.port} ({exc.strerror})") from None
        if not try_lock(fh):
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            fh.close()
            raise UserError(f"--port {self.port}: in use by {holder}; wait for it to finish or stop it")
        fh.seek(0)
        fh.truncate()
        fh.write(f"PID {os.getpid()} ({' '.join(['rwp', *sys.argv[1:3]])})\n")
        fh.flush()
        self._fh = fh
        return self

    def release(self) -> None:
        if self._fh is not None:
            self._fh.close()       # closing releases the flock; the file stays (no unlink race)
            self._fh = None

    def __enter__(self) -> "PortLock":
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()
