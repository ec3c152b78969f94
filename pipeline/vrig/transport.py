"""How the virtual bench reaches the host: a TCP socket on this machine (any OS) or a pty (POSIX).

A transport is the bench's end of the serial line:

- ``url``: what the host opens with pyserial (``socket://127.0.0.1:PORT``, or the
  pseudo-terminal's path, ``/dev/pts/N``);
- ``read()``: the host's bytes that have arrived, ``b""`` if none;
- ``wait(seconds)``: up to ``seconds`` for the host's next bytes;
- ``write_all(data, stop)``: the rig's bytes, all of them (False once ``stop`` is set);
- ``unread()``: how many bytes the host has still to read, as far as the transport can
  tell: a pty counts them exactly; a socket counts those still queued on the rig's side
  once the system's buffers between the two ends (a few kB, :data:`SNDBUF_BYTES` and
  the host's ``RCVBUF_BYTES``) are full, so it reads 0 until the host is that far behind;
- ``set_line_speed(baud)``: the line's nominal rate (a pty's termios; a socket has none);
- ``hang_up()``: the line goes dead at once (the host's next read fails: a disconnect),
  what a dead rig looks like to a host in another process; ``close()``.

:class:`ServerThread` is the thread that serves one (the bench's server,
:class:`pipeline.vrig.bench.BenchServer`). :func:`open_transport` makes one by name.
The socket is the default: the standard library has it on Windows, macOS and Linux
alike, so ``--port sim`` (and ``dvc repro`` on the virtual rig) runs on any of them.
"""

from __future__ import annotations

import os
import select
import socket
import threading
import time
from typing import Any

from pipeline.errors import UserError

TRANSPORTS = ("socket", "pty")
DEFAULT_TRANSPORT = "socket"
SNDBUF_BYTES = 16384  # the rig's send buffer (the system may double it): with the host's receive buffer
                      # (pipeline.rig.link.RCVBUF_BYTES) it bounds how far the rig runs ahead of a slow host
ACCEPT_S = 0.2        # while a host is served, how often to look for (and turn away) a second one [s]


def open_transport(kind: str, *, tcp_port: int = 0) -> Any:
    """A new transport: ``socket`` (on 127.0.0.1, ``tcp_port`` 0 = any free one) or ``pty``."""
    if kind == "socket":
        return SocketTransport(port=tcp_port)
    if kind == "pty":
        try:
            from pipeline.vrig.pty import PtyTransport

            return PtyTransport()
        except (ImportError, AttributeError, OSError) as exc:   # no termios / os.openpty (Windows)
            raise UserError(f"--transport pty: this system has no pseudo-terminals ({exc}); "
                            f"use --transport socket") from None
    raise UserError(f"--transport {kind!r}: must be one of {', '.join(TRANSPORTS)}")


class SocketTransport:
    """A listening TCP socket on the loopback interface that serves one host at a time.

    The host opens ``url`` (``socket://127.0.0.1:PORT``) with pyserial. A second host
    that connects while one is served is disconnected (the port is taken); once the
    first closes, the next may connect. What the system's buffers do not take yet
    waits in ``_pending`` (what :meth:`unread` counts) and goes as soon as they have
    room. With no host connected the rig's bytes go nowhere, as on a serial line
    nobody listens to.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 0) -> None:
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            if os.name == "posix":   # a restarted server may take a fixed port again at once
                listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            listener.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SNDBUF_BYTES)   # inherited on accept
            listener.bind((host, port))
            listener.listen(2)
        except OSError as exc:
            listener.close()
            raise UserError(f"cannot serve the virtual rig on {host}:{port} ({exc.strerror or exc})") from None
        listener.setblocking(False)
        self._listener = listener
        self._client: socket.socket | None = None
        self._pending = bytearray()              # the rig's bytes the system's buffers have not taken yet
        self.refused = 0                         # hosts turned away because one was connected
        self._next_look = 0.0
        bound_host, bound_port = listener.getsockname()[:2]
        self.url = f"socket://{bound_host}:{bound_port}"

    @property
    def connected(self) -> bool:
        return self._client is not None

    def _accept(self) -> None:
        if self._client is not None:
            now = time.monotonic()
            if now < self._next_look:
                return                           # served: a second host is turned away within ACCEPT_S
            self._next_look = now + ACCEPT_S
        while True:
            try:
                conn, _ = self._listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return                           # closed under us
            if self._client is not None:
                conn.close()                     # one host at a time
                self.refused += 1
                continue
            conn.setblocking(False)
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)   # frames go as they are written
            self._client = conn

    def _drop(self) -> None:
        if self._client is not None:
            try:
                self._client.close()
            except OSError:
                pass
            self._client = None
        self._pending.clear()

    def _flush(self) -> None:
        """Hand the system as much of ``_pending`` as its buffers take now."""
        conn = self._client
        while self._pending and conn is not None:
            try:
                n = conn.send(self._pending)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                self._drop()                     # the host went away
                return
            del self._pending[:n]

    def read(self) -> bytes:
        self._accept()
        conn = self._client
        if conn is None:
            return b""
        self._flush()
        try:
            data = conn.recv(4096)
        except (BlockingIOError, InterruptedError):
            return b""
        except OSError:
            data = b""
        if not data:
            self._drop()                         # the host closed its end: wait for the next one
        return data

    def wait(self, seconds: float) -> bytes:
        watched = self._client or self._listener
        try:
            ready, _, _ = select.select([watched], [], [], seconds)
        except (OSError, ValueError):
            return b""
        return self.read() if ready else b""

    def unread(self) -> int:
        self._accept()                           # a rig waiting for its slow host still turns others away
        self._flush()
        return len(self._pending)

    def write_all(self, data: bytes, stop: threading.Event) -> bool:
        if stop.is_set():
            return False
        if self._client is not None:             # nobody listening: the bytes are lost on the line
            self._pending += data
            self._flush()
        return True

    def set_line_speed(self, baud: int) -> None:
        """A socket has no line speed (the firmware engine paces its UART itself)."""

    def hang_up(self) -> None:
        """Disconnect the host and stop listening: its next read fails, a new one is refused."""
        self._drop()
        try:
            self._listener.close()
        except OSError:
            pass

    def close(self) -> None:
        self.hang_up()


class ServerThread:
    """A transport plus the background thread that serves it (``_serve``, which watches ``self._stop``).

    ``path`` is the port the host opens (the transport's ``url``); ``close()`` stops the
    thread and closes the transport (the host then sees a disconnect), as :meth:`hang_up`
    does when the served device dies. A subclass provides ``_serve`` and may extend ``close``.
    """

    thread_name = "bench"

    def __init__(self, transport: str | Any = DEFAULT_TRANSPORT) -> None:
        self.transport = open_transport(transport) if isinstance(transport, str) else transport
        self.path: str = self.transport.url
        self.error: BaseException | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name=self.thread_name, daemon=True)

    def _serve(self) -> None:  # pragma: no cover - subclasses serve
        raise NotImplementedError

    def start(self) -> Any:
        if not self._thread.is_alive() and not self._stop.is_set():
            self._thread.start()
        return self

    def hang_up(self) -> None:
        """The line goes dead at once: a dead rig, to a host in another process (which cannot see
        ``error``)."""
        self.transport.hang_up()

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=5)
        self.transport.close()

    def __enter__(self) -> Any:
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.close()
