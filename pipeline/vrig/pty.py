"""The bench's pseudo-terminal transport (POSIX: Linux, macOS): a device any serial program opens.

:class:`PtyTransport` is a raw pseudo-terminal; the host opens ``url``, the slave
device (``/dev/pts/N``), with pyserial or a terminal program. It counts exactly
what the host has still to read (``FIONREAD`` on the slave). The interface is
:mod:`pipeline.vrig.transport`'s; this module is imported only when a pty is asked for
(``termios``, ``fcntl`` and ``os.openpty`` do not exist on Windows).
"""

from __future__ import annotations

import fcntl
import os
import select
import struct
import termios
import threading
import tty


class PtyTransport:
    """Raw pseudo-terminal: the bench writes the master, the host opens the slave (``url``)."""

    def __init__(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.url = os.ttyname(self.slave)
        self._hung_up = False

    def unread(self) -> int:
        return struct.unpack("i", fcntl.ioctl(self.slave, termios.FIONREAD, b"\0\0\0\0"))[0]

    def read(self) -> bytes:
        try:
            return os.read(self.master, 4096)
        except (BlockingIOError, OSError):
            return b""

    def wait(self, seconds: float) -> bytes:
        ready, _, _ = select.select([self.master], [], [], seconds)
        return self.read() if ready else b""

    def write_all(self, data: bytes, stop: threading.Event) -> bool:
        view = memoryview(data)
        while view:
            if stop.is_set():
                return False
            try:
                n = os.write(self.master, view)
                view = view[n:]
            except BlockingIOError:
                select.select([], [self.master], [], 0.05)
        return True

    def set_line_speed(self, baud: int) -> None:
        """The terminal's nominal speed (``termios.B<baud>``), as a serial port's."""
        attrs = termios.tcgetattr(self.slave)
        attrs[4] = attrs[5] = getattr(termios, f"B{baud}")
        termios.tcsetattr(self.slave, termios.TCSANOW, attrs)

    def hang_up(self) -> None:
        """Close the master side: the host's next read fails at once (a disconnect)."""
        if not self._hung_up:       # never close a descriptor twice: its number may be reused by then
            self._hung_up = True
            try:
                os.close(self.master)
            except OSError:
                pass

    def close(self) -> None:
        self.hang_up()
        try:
            os.close(self.slave)
        except OSError:
            pass
