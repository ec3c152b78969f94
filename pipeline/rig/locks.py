"""Exclusive locks: one process per serial port, one writer per partial recording.

A port is held twice over. The port itself is opened exclusively
(:func:`pipeline.rig.capture.open_port`: pyserial's ``exclusive``, an ``flock`` on
the device on POSIX; Windows opens a port for one process only). Before that, a
lock file keyed to the device (its real path, symlinks resolved) is taken with
``filelock``, in one folder every process finds whatever its environment
(:func:`lock_dir`: ``/tmp`` on POSIX, ``%ProgramData%\\rwp`` on Windows; never
``TMPDIR``), and the holder's PID and command are written beside it so that a
second opener is told who has the port. Both are released by the operating
system when the holder exits, however it exits: a lock that can be taken means
its holder is gone. A partial recording's writer holds its file with
:func:`pipeline.atomic_files.try_lock`.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from pipeline.errors import RigError, UserError
from pipeline.atomic_files import try_lock

__all__ = ["PortLock", "lock_dir", "port_lock_path", "try_lock"]


def lock_dir() -> Path:
    """Where every process looks for the port locks: one fixed folder, never ``TMPDIR``."""
    if os.name == "nt":
        return Path(os.environ.get("ProgramData") or "C:/ProgramData") / "rwp"
    return Path("/tmp")


def port_lock_path(port: str) -> Path:
    """The lock file of ``port``: named after the device's real path (a symlink is its target), or
    after the URL itself for a pyserial URL (``socket://127.0.0.1:5000``: no file to resolve, and
    every process must find the same name whatever its working folder)."""
    real = port if "://" in port else os.path.realpath(port)
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in real.strip("/\\"))
    return lock_dir() / f"rwp-port-{safe}.lock"


def _file_lock(path: Path):
    from filelock import FileLock

    try:       # a flock only (a stale marker file would outlive a killed holder); the file kept
        return FileLock(str(path), timeout=0, mode=0o666, thread_local=False, fallback_to_soft=False,
                        preserve_lock_file=True)
    except TypeError:          # filelock 3: flock on POSIX, the file kept
        return FileLock(str(path), timeout=0, mode=0o666, thread_local=False)


class PortLock:
    """Hold ``port`` for this process; a second holder gets a one-line error naming the first."""

    def __init__(self, port: str) -> None:
        self.port = port
        self.path = port_lock_path(port)
        self.holder_path = self.path.with_name(self.path.name + ".holder")
        self._lock = None

    def acquire(self) -> "PortLock":
        from filelock import Timeout

        lock = _file_lock(self.path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            lock.acquire()
        except Timeout:
            try:
                holder = self.holder_path.read_text(encoding="utf-8").strip() or "another process"
            except (OSError, UnicodeDecodeError):
                holder = "another process"
            raise RigError(f"--port {self.port}: in use by {holder}; wait for it to finish or stop it") from None
        except OSError as exc:
            raise UserError(f"{self.path}: cannot create the lock of port {self.port} ({exc.strerror})") from None
        self._lock = lock
        try:
            self.holder_path.write_text(f"PID {os.getpid()} ({' '.join(['rwp', *sys.argv[1:3]])})\n",
                                        encoding="utf-8")
        except OSError:
            pass                 # the lock holds without the name; a second opener reads "another process"
        return self

    def release(self) -> None:
        if self._lock is not None:
            self._lock.release()     # the file stays (no unlink race); the next holder rewrites the name
            self._lock = None

    def __enter__(self) -> "PortLock":
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()
