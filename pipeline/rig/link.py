"""The host's end of the serial link: handshake, commands with ACKs, telemetry with loss counts.

:class:`RigLink` wraps any object with pyserial's ``read``/``write``
(``serial.Serial``, or a test double). It numbers what it sends, decodes what
it receives with :class:`~pipeline.rig.protocol.Decoder` and counts, from
:meth:`RigLink.reset_counts` on, frames *lost* (sequence gaps), *rejected*
(framing, CRC, type or length failures, and duplicates) and *received*.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Iterator

from pipeline.errors import UserError
from pipeline.rig import protocol as P


class LinkClosed(Exception):
    """The port went away (unplugged, or the virtual rig stopped)."""


@dataclass
class Received:
    """One accepted frame and when the host read it (``time.monotonic()`` [s])."""

    frame: P.Frame
    t_host: float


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
        try:
            n = getattr(self.port, "in_waiting", 0) or 1
            return self.port.read(min(max(n, 1), 4096))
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
                        return reply
        raise UserError("no HELLO_REPLY from the rig: is it the rig's port, and is the firmware loaded?")

    def command(self, msg_type: int, payload: bytes = b"", timeout_s: float = 1.0,
                sink: list[Received] | None = None) -> int:
        """Send a command and return its ACK status; frames read meanwhile go to ``sink``.

        A command is sent once: a repeated mode command would be answered BUSY,
        and the firmware stops on any rejected command.
        """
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
