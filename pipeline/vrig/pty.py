"""A pseudo-terminal served from a background thread: what the virtual bench serves on.

The bench's server (:class:`pipeline.vrig.bench.BenchServer`, for either
engine) and the link-fault proxy (:mod:`pipeline.vrig.link_faults`) look to
the host like a serial port: ``path`` is the slave device to open
with pyserial; ``close()`` stops the thread and closes the terminal (the host
then sees a disconnect), as :meth:`PtyThread.hang_up` does when the served device dies. A subclass provides ``_serve`` (the thread's loop,
which watches ``self._stop``) and may extend ``close``.
"""

from __future__ import annotations

import os
import threading
import tty
from typing import Any


class PtyThread:
    """Raw pseudo-terminal plus the thread that serves it."""

    thread_name = "pty"

    def __init__(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)
        self.error: BaseException | None = None
        self._hung_up = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name=self.thread_name, daemon=True)

    def _serve(self) -> None:  # pragma: no cover - subclasses serve
        raise NotImplementedError

    def start(self) -> Any:
        if not self._thread.is_alive() and not self._stop.is_set():
            self._thread.start()
        return self

    def hang_up(self) -> None:
        """Close the terminal's master side: the host's next read fails at once (a disconnect).

        What a dead rig looks like to a host in another process, which cannot see ``error``.
        """
        if not self._hung_up:       # never close a descriptor twice: its number may be reused by then
            self._hung_up = True
            try:
                os.close(self.master)
            except OSError:
                pass

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=5)
        self.hang_up()
        try:
            os.close(self.slave)
        except OSError:
            pass

    def __enter__(self) -> Any:
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.close()
