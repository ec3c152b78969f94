"""Minimal framing of protocol v1 (``firmware/PROTOCOL.md``) for the firmware engine.

TEMPORARY: a small stand-in until the host's ``pipeline/rig/protocol.py``
(branch ``rig``) is on main; then import that instead. Only what the engine
and its tests need: constants, :func:`encode`, and a resynchronising
:class:`Decoder` that also hands back each frame's raw bytes.
"""

from __future__ import annotations

import binascii
import struct
from dataclasses import dataclass
from typing import Iterator

SYNC0, SYNC1, MAX_PAYLOAD, OVERHEAD = 0xA5, 0x5A, 48, 7
HELLO, HEARTBEAT, STOP, DROP, STEP, TRIAL = 0x01, 0x02, 0x03, 0x10, 0x11, 0x12
SIM_OPERATOR = 0x70                      # virtual rigs only (rig branch, PROTOCOL.md appendix A)
ACK, HELLO_REPLY, TELEMETRY, EVENT = 0x80, 0x81, 0x82, 0x83
ACK_OK, ACK_BAD_FRAME, ACK_BAD_VALUE, ACK_LIMIT, ACK_BUSY = range(5)
EV_RELEASED, EV_TRIAL_STARTED, EV_END, EV_ANGLE_LIMIT, EV_WATCHDOG, EV_RESET = range(1, 7)
MODE_IDLE, MODE_DROP, MODE_STEP, MODE_ARMED, MODE_TRIAL = range(5)
FLAG_MOTORS, FLAG_RELEASED, FLAG_PULSE = 0x01, 0x02, 0x04

TELEMETRY_FMT = "<HHhhhBB"               # tick, adc, pwm1, pwm2, aux, mode, flags
HELLO_REPLY_FMT = "<4B8sHB4fH"
SIM_OPERATOR_FMT = "<ffH"                # theta_deg, jitter_deg, release_ms
TRIAL_FMT = "<BB5fIf"                    # law, allocation, weight, g0..g3, duration_ms, window_deg
STEP_FMT = "<BfHI"                       # motor, volts, pre_ms, duration_ms


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (``crc16(b"123456789") == 0x29B1``)."""
    return binascii.crc_hqx(data, 0xFFFF)


def encode(msg_type: int, seq: int, payload: bytes = b"") -> bytes:
    """One frame: sync, LEN TYPE SEQ, payload, little-endian CRC."""
    body = bytes((len(payload), msg_type & 0xFF, seq & 0xFF)) + payload
    return bytes((SYNC0, SYNC1)) + body + struct.pack("<H", crc16(body))


@dataclass(frozen=True)
class Frame:
    msg_type: int
    seq: int
    payload: bytes


class Decoder:
    """The receiver of PROTOCOL.md: hunt, check length and CRC, resume after a failed SYNC0."""

    def __init__(self) -> None:
        self.buf = bytearray()
        self.rejected = 0

    def feed(self, data: bytes) -> Iterator[Frame]:
        buf = self.buf
        buf += data
        while True:
            i = buf.find(SYNC0)
            if i < 0:
                buf.clear()
                return
            del buf[:i]
            if len(buf) < 3:
                return
            if buf[1] != SYNC1 or buf[2] > MAX_PAYLOAD:
                self.rejected += buf[1] == SYNC1
                del buf[0]
                continue
            n = buf[2]
            if len(buf) < n + OVERHEAD:
                return
            body = bytes(buf[2:5 + n])
            if crc16(body) != buf[5 + n] | (buf[6 + n] << 8):
                self.rejected += 1
                del buf[0]
                continue
            del buf[:n + OVERHEAD]
            yield Frame(body[1], body[2], body[3:])
