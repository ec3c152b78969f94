"""The host's end of the serial link: opening a port, handshake, commands with ACKs, telemetry.

:func:`open_serial` opens what ``--port`` names: a serial device (``/dev/ttyACM0``,
``COM3``), or a pyserial URL (``socket://HOST:PORT``: the virtual rig of ``rwp rig
sim``, or a rig behind a serial-to-network bridge; ``rfc2217://``, ``loop://``).
:class:`RigLink` wraps any object with pyserial's ``read``/``write``
(``serial.Serial``, or a test double). It numbers what it sends, decodes what
it receives with :class:`~pipeline.rig.protocol.Decoder` and counts, from
:meth:`RigLink.reset_counts` on, frames *lost* (sequence gaps), *rejected*
(framing, CRC, type or length failures, and duplicates) and *received*.
"""

from __future__ import annotations

import functools
import socket
import time
from dataclasses import dataclass
from typing import Any, Iterator

from pipeline.errors import UserError
from pipeline.rig import protocol as P


def open_serial(port: str, baud: int, timeout_s: float) -> Any:
    """An open pyserial port for ``port``: a device path, or a URL (``socket://``, ``rfc2217://``, ...).

    A device is opened exclusively (pyserial's ``exclusive``: a second opener is refused); a
    ``socket://`` URL gets :func:`socket_port`'s class: pyserial's own, with ``in_waiting``
    that counts the bytes waiting (its server takes one host at a time). Raises pyserial's
    ``SerialException`` (or ``OSError``, ``ValueError``) when the port cannot be opened.
    """
    import serial

    if port.startswith("socket://"):
        return socket_port()(port, baud, timeout=timeout_s)
    if "://" in port:
        return serial.serial_for_url(port, baud, timeout=timeout_s)
    return serial.Serial(port, baud, timeout=timeout_s, exclusive=True)


READ_BYTES = 4096     # the most one read of the port takes: bytes the host holds before it handles them
RCVBUF_BYTES = 8192   # a socket:// port's receive buffer (the system may double it): a serial line's
                      # few kB of buffering, not TCP's megabytes, between the rig and a host that lags


@functools.cache
def socket_port() -> type:
    """pyserial's ``socket://`` port with a serial line's buffering (:data:`RCVBUF_BYTES`, set
    before connecting), ``in_waiting`` counting the bytes that have arrived (pyserial's says 0
    or 1, so a reader would take one byte per read) and no pause on close."""
    import serial
    from serial.urlhandler import protocol_socket

    class SocketPort(protocol_socket.Serial):
        def open(self) -> None:
            if self.is_open:
                raise serial.SerialException("Port is already open.")
            self.logger = None
            host, port = self.from_url(self.portstr)
            sock, error = None, None
            try:
                addresses = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
            except OSError as exc:
                raise serial.SerialException(f"could not open port {self.portstr}: {exc}") from None
            for family, kind, proto, _, address in addresses:   # as socket.create_connection
                sock = socket.socket(family, kind, proto)
                try:
                    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)
                    sock.settimeout(protocol_socket.POLL_TIMEOUT)
                    sock.connect(address)
                    break
                except OSError as exc:
                    sock.close()
                    sock, error = None, exc
            if sock is None:
                raise serial.SerialException(f"could not open port {self.portstr}: {error}")
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)   # commands go as written
            self._socket = sock
            self.is_open = True
            self.reset_input_buffer()

        @property
        def in_waiting(self) -> int:
            if not self.is_open:
                raise serial.PortNotOpenError()
            try:
                return len(self._socket.recv(READ_BYTES, socket.MSG_PEEK))   # b"": the far end closed
            except (BlockingIOError, InterruptedError):
                return 0
            except OSError as exc:
                raise serial.SerialException(f"read failed: {exc}") from None

        def close(self) -> None:
            if self.is_open and self._socket:
                try:
                    self._socket.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                self._socket.close()
                self._socket = None
            self.is_open = False

    return SocketPort


class LinkClosed(Exception):
    """The port went away (unplugged, or the virtual rig stopped)."""


@dataclass
class Received:
    """One accepted frame and when the host read it (``time.monotonic()`` [s])."""

    frame: P.Frame
    t_host: float


ACK_TIMEOUT_S = 1.0            # a rig answers a command within a control period; 1 s covers the Uno's worst
VIRTUAL_ACK_TIMEOUT_S = 10.0   # a virtual rig shares the host's CPU: on a loaded machine its engine can wait
                               # seconds for a core (a drop then a step at --speed 0 timed out at 1 s)


class RigLink:
    """Framing, sequence numbers and counts over a serial port."""

    def __init__(self, port: Any, heartbeat_every: int = 25, heartbeat_s: float = 0.1) -> None:
        self.port = port
        self.decoder = P.Decoder(P.RIG_TO_HOST)
        self.seq = P.SeqTracker()
        self.tx_seq = 0
        self.heartbeat_every = heartbeat_every
        self.heartbeat_s = heartbeat_s
        self._since_hb = 0
        self._t_hb = time.monotonic()
        self._rejected0 = self._lost0 = self._dup0 = 0
        self.received = 0
        self.acks: list[tuple[P.Ack, float]] = []
        self.ack_timeout_s = ACK_TIMEOUT_S

    # ------------------------------------------------------------------ counts
    def reset_counts(self) -> None:
        """Start counting lost, rejected and received frames from here."""
        self._rejected0, self._lost0, self._dup0 = self.decoder.rejected, self.seq.lost, self.seq.duplicates
        self.received = 0

    @property
    def lost(self) -> int:
        return self.seq.lost - self._lost0

    @property
    def duplicates(self) -> int:
        return self.seq.duplicates - self._dup0

    @property
    def rejected(self) -> int:
        """Frames refused by the receiver, duplicates included (PROTOCOL.md, Loss)."""
        return self.decoder.rejected - self._rejected0 + self.duplicates

    # ------------------------------------------------------------------ I/O
    def send(self, msg_type: int, payload: bytes = b"") -> int:
        seq = self.tx_seq
        self.tx_seq = (self.tx_seq + 1) & 0xFF
        try:
            self.port.write(P.encode(msg_type, seq, payload))
        except Exception as exc:  # pyserial raises SerialException / OSError
            raise LinkClosed(str(exc)) from exc
        self._since_hb = 0
        self._t_hb = time.monotonic()
        return seq

    def _read(self) -> bytes:
        """What has arrived; with nothing waiting, up to the port's timeout for a byte and then
        whatever came with it (the rest of its frame: one read per frame, not two)."""
        try:
            n = getattr(self.port, "in_waiting", 0)
            if n:
                return self.port.read(min(n, READ_BYTES))
            data = self.port.read(1)
            more = getattr(self.port, "in_waiting", 0) if data else 0
            return data + self.port.read(min(more, READ_BYTES)) if more else data
        except Exception as exc:
            raise LinkClosed(str(exc)) from exc

    def poll(self) -> Iterator[Received]:
        """Frames from one read of the port (sequence-checked; duplicates dropped)."""
        data = self._read()
        t = time.monotonic()
        for f in self.decoder.feed(data):
            if not self.seq.accept(f.seq):
                continue
            if f.msg_type == P.TELEMETRY:
                self.received += 1
                self._since_hb += 1
                if self._since_hb >= self.heartbeat_every:  # in step with the rig's clock
                    self.send(P.HEARTBEAT)
            yield Received(f, t)
        if time.monotonic() - self._t_hb >= self.heartbeat_s:
            self.send(P.HEARTBEAT)

    def handshake(self, attempts: int = 5, timeout_s: float = 1.0) -> P.HelloReply:
        """HELLO until a HELLO_REPLY; the reply sets the sequence reference.

        Opening the Uno's port resets it (DTR); its bootloader takes a second or
        two before the firmware answers, hence several attempts.
        """
        try:
            return self._handshake(attempts, timeout_s)
        except LinkClosed as exc:
            raise UserError(f"the rig's port closed during the handshake ({exc or 'disconnected'}): "
                            f"is another program using it?") from None

    def _handshake(self, attempts: int, timeout_s: float) -> P.HelloReply:
        try:
            self.port.reset_input_buffer()
        except Exception:
            pass
        for _ in range(attempts):
            self.send(P.HELLO)
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline:
                data = self._read()
                for f in self.decoder.feed(data):
                    if f.msg_type == P.HELLO_REPLY:
                        reply = P.HelloReply.unpack(f.payload)
                        if reply.protocol != P.PROTOCOL_VERSION:
                            raise UserError(f"rig speaks protocol {reply.protocol}, "
                                            f"this host protocol {P.PROTOCOL_VERSION}")
                        self.seq.reset()
                        self.seq.accept(f.seq)
                        if reply.is_virtual:
                            self.ack_timeout_s = VIRTUAL_ACK_TIMEOUT_S
                        return reply
        raise UserError("no HELLO_REPLY from the rig: is it the rig's port, and is the firmware loaded?")

    def command(self, msg_type: int, payload: bytes = b"", timeout_s: float | None = None,
                sink: list[Received] | None = None) -> int:
        """Send a command and return its ACK status; frames read meanwhile go to ``sink``.

        ``timeout_s`` defaults to :attr:`ack_timeout_s` (:data:`ACK_TIMEOUT_S`, or
        :data:`VIRTUAL_ACK_TIMEOUT_S` once the handshake says the rig is virtual).

        A command is sent once: a repeated mode command would be answered BUSY,
        and the firmware stops on any rejected command.
        """
        if timeout_s is None:
            timeout_s = self.ack_timeout_s
        seq = self.send(msg_type, payload)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for r in self.poll():
                if r.frame.msg_type == P.ACK:
                    ack = P.Ack.unpack(r.frame.payload)
                    if ack.of_type == msg_type and ack.of_seq == seq:
                        return ack.status
                if sink is not None:
                    sink.append(r)
        raise UserError(f"no ACK from the rig for command 0x{msg_type:02X} within {timeout_s:g} s")
