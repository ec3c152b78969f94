"""A scripted host for the firmware engine, in lock-step (no pty, no wall clock).

Tests and the firmware benchmark drive :class:`~pipeline.vrig.simavr_firmware.FirmwareRig`
with it: frames are queued, every simulated millisecond carries them to the
firmware's UART, and each frame the rig sends is kept with the millisecond it
arrived. Heartbeats go out every ``heartbeat_ms`` of *simulated* time (the
host's link sends one every 25 telemetry frames, 50 ms at 500 Hz).
"""

from __future__ import annotations

import struct
from typing import Callable

from pipeline.rig import protocol as P
from pipeline.vrig.simavr_firmware import FirmwareRig


class ScriptedHost:
    """Frames to and from a :class:`FirmwareRig`, with the millisecond of each."""

    def __init__(self, rig: FirmwareRig, heartbeat_ms: int | None = 50) -> None:
        self.rig, self.dec, self.seq = rig, P.Decoder(), 0
        self.out = bytearray()
        self.frames: list[tuple[int, P.Frame]] = []
        self.heartbeat_ms = heartbeat_ms
        self.sent: list[tuple[int, int]] = []          # (type, seq) of every frame sent
        self.last_sent_ms = 0
        self.bytes_in = 0                              # bytes the rig sent

    def send(self, msg_type: int, payload: bytes = b"") -> int:
        seq = self.seq
        self.out += P.encode(msg_type, seq, payload)
        self.sent.append((msg_type, seq))
        self.seq = (self.seq + 1) & 0xFF
        self.last_sent_ms = self.rig.ms
        return seq

    def run(self, ms: int, until: Callable[[P.Frame], bool] | None = None) -> P.Frame | None:
        """Run up to ``ms`` milliseconds; stop at the first frame for which ``until`` is true."""
        for _ in range(ms):
            if self.heartbeat_ms and self.rig.ms - self.last_sent_ms >= self.heartbeat_ms:
                self.send(P.HEARTBEAT)
            data, self.out = bytes(self.out), bytearray()
            raw = self.rig.exchange(data)
            self.bytes_in += len(raw)
            for f in self.dec.feed(raw):
                self.frames.append((self.rig.ms, f))
                if until is not None and until(f):
                    return f
        return None

    def events(self) -> list[tuple[int, int, int]]:
        """(ms, code, tick) of every EVENT so far."""
        return [(ms, *struct.unpack("<BH", f.payload)) for ms, f in self.frames if f.msg_type == P.EVENT]

    def telemetry(self) -> list[tuple[int, tuple]]:
        """(ms, (tick, adc, pwm1, pwm2, aux, mode, flags)) of every TELEMETRY so far."""
        return [(ms, P.unpack(P.TELEMETRY, f.payload)) for ms, f in self.frames
                if f.msg_type == P.TELEMETRY]

    def command(self, msg_type: int, payload: bytes = b"", timeout_ms: int = 200) -> int:
        """Send a command and wait for its ACK; the ACK's status."""
        seq = self.send(msg_type, payload)
        f = self.run(timeout_ms, lambda f: f.msg_type == P.ACK and f.payload[:2] == bytes((msg_type, seq)))
        if f is None:
            raise AssertionError(f"no ACK for command 0x{msg_type:02X} within {timeout_ms} ms")
        return f.payload[2]


def event(code: int) -> Callable[[P.Frame], bool]:
    """A predicate: an EVENT with ``code``."""
    return lambda f: f.msg_type == P.EVENT and f.payload[0] == code


def ended(f: P.Frame) -> bool:
    """A mode's end: EVENT END, ANGLE_LIMIT or WATCHDOG."""
    return f.msg_type == P.EVENT and f.payload[0] in (P.EV_END, P.EV_ANGLE_LIMIT, P.EV_WATCHDOG)
