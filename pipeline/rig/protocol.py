"""The serial protocol, version 3 (``firmware/PROTOCOL.md``): frames, messages, receiver.

A frame is ``A5 5A LEN TYPE SEQ PAYLOAD CRC``; the CRC is CRC-16/CCITT-FALSE
(poly 0x1021, init 0xFFFF) over ``LEN TYPE SEQ PAYLOAD``, stored little-endian.
:class:`Decoder` is the receiver of PROTOCOL.md: it hunts for the sync pair,
rejects a length above ``MAX_PAYLOAD``, a CRC failure or a known type with the
wrong length, and resumes hunting from the byte after the failed frame's
``SYNC0``. :class:`SeqTracker` turns sequence numbers into *lost* (gaps) and
*rejected* (duplicates) counts. Nothing here touches a port.
"""

from __future__ import annotations

import binascii
import math
import struct
from dataclasses import astuple, dataclass
from typing import Iterator

SYNC0, SYNC1 = 0xA5, 0x5A
MAX_PAYLOAD = 48
OVERHEAD = 7
PROTOCOL_VERSION = 3
FIRMWARE_VERSION = (0, 3, 1)   # the firmware this host was written against (rig_config.h RWP_FW_*)

# Host to rig.
HELLO, HEARTBEAT, STOP, DROP, STEP, TRIAL = 0x01, 0x02, 0x03, 0x10, 0x11, 0x12
CAL_SET, CAL_CLEAR = 0x20, 0x21                  # v3: the calibration record in EEPROM
# Virtual rig only (PROTOCOL.md appendix A; the firmware answers BAD_FRAME).
SIM_OPERATOR = 0x70
SIM_FREE = 0x71          # v3: the operator lets the rod hang free through the next STEP
# Rig to host.
ACK, HELLO_REPLY, TELEMETRY, EVENT = 0x80, 0x81, 0x82, 0x83

ACK_OK, ACK_BAD_FRAME, ACK_BAD_VALUE, ACK_LIMIT, ACK_BUSY = range(5)
ACK_NAMES = {0: "OK", 1: "BAD_FRAME", 2: "BAD_VALUE", 3: "LIMIT", 4: "BUSY"}

EV_RELEASED, EV_TRIAL_STARTED, EV_END, EV_ANGLE_LIMIT, EV_WATCHDOG, EV_RESET = range(1, 7)
EVENT_NAMES = {1: "RELEASED", 2: "TRIAL_STARTED", 3: "END", 4: "ANGLE_LIMIT", 5: "WATCHDOG", 6: "RESET"}

MODE_IDLE, MODE_DROP, MODE_STEP, MODE_ARMED, MODE_TRIAL = range(5)
MODE_NAMES = ("idle", "drop", "step", "armed", "trial")

FLAG_MOTORS, FLAG_RELEASED, FLAG_PULSE = 0x01, 0x02, 0x04

# HELLO_REPLY cal_source (v3): where the calibration in the reply comes from.
CAL_BUILD, CAL_EEPROM, CAL_BAD_RECORD = 0, 1, 2
CAL_SOURCES = {CAL_BUILD: "build", CAL_EEPROM: "eeprom", CAL_BAD_RECORD: "build (EEPROM record failed its CRC)"}

LAWS = ("pd", "smc", "pid", "lqr")               # TRIAL law codes 0, 1, 2, 3 (lqr: firmware 0.3.1 on)
LQR_FIRMWARE = (0, 3, 1)                         # the first firmware that knows law code 3
ALLOCATIONS = ("equal_torque", "equal_accel", "weighted", "wheel1", "wheel2")  # codes 0..4
ESTIMATORS = ("fd", "kalman", "kalman_model")    # TRIAL estimator codes 0, 1, 2 (v2)
THDD_SOURCES = ("model", "estimate", "zero")     # TRIAL est_flags bits 3-4 (v2)
# TRIAL est_flags bits (v2)
EST_DEADZONE, EST_LAW_THETA, EST_FRICTION, EST_THDD_SHIFT = 0x01, 0x02, 0x04, 3
EST_THDD_MASK = 0x18
EST_REST = 0x20          # rest inside the upright code (motors off where friction holds the rod)
EST_FLAGS_KNOWN = 0x3F

# Payload layouts (little-endian).
_FMT = {
    HELLO: "<", HEARTBEAT: "<", STOP: "<",
    DROP: "<I",
    STEP: "<BfHI",
    TRIAL: "<BB5fIfBB4f",    # law, allocation, weight, g0..g3, duration_ms, window_deg,
                             # estimator, est_flags, k0..k2, lp_a (v2)
    CAL_SET: "<ff",          # rad_per_count, upright_counts (v3)
    CAL_CLEAR: "<",          # (v3)
    SIM_OPERATOR: "<ffH",    # theta_deg, jitter_deg, release_ms
    SIM_FREE: "<B",          # 1: also leave the rod free through the next STEP
    ACK: "<BBB",
    HELLO_REPLY: "<4B8sHB4fHB",  # ... watchdog_ms, cal_source (v3)
    TELEMETRY: "<HHhhhBB",
    EVENT: "<BH",
}
LENGTHS = {t: struct.calcsize(f) for t, f in _FMT.items()}
RIG_TO_HOST = {t: LENGTHS[t] for t in (ACK, HELLO_REPLY, TELEMETRY, EVENT)}
TELEMETRY_FRAME_BYTES = LENGTHS[TELEMETRY] + OVERHEAD


def laws_of(firmware: tuple[int, int, int]) -> tuple[str, ...]:
    """The TRIAL laws a rig's firmware knows: the LQR's code 3 from :data:`LQR_FIRMWARE` on."""
    return LAWS if tuple(firmware) >= LQR_FIRMWARE else LAWS[:3]


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (``crc16(b"123456789") == 0x29B1``)."""
    return binascii.crc_hqx(data, 0xFFFF)


def encode(msg_type: int, seq: int, payload: bytes = b"") -> bytes:
    """One frame: sync, header, payload and little-endian CRC."""
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f"payload of {len(payload)} bytes exceeds MAX_PAYLOAD = {MAX_PAYLOAD}")
    body = bytes((len(payload), msg_type & 0xFF, seq & 0xFF)) + payload
    return bytes((SYNC0, SYNC1)) + body + struct.pack("<H", crc16(body))


# --------------------------------------------------------------------------- messages

@dataclass(frozen=True)
class HelloReply:
    """The handshake: firmware and protocol versions, rig id, calibration and limits."""

    fw_major: int
    fw_minor: int
    fw_patch: int
    protocol: int
    rig_id: str
    rate_hz: int
    adc_bits: int
    rad_per_count: float
    upright_counts: float
    v_max: float
    window_max_deg: float
    watchdog_ms: int
    cal_source: int = CAL_BUILD

    @property
    def firmware(self) -> str:
        return f"{self.fw_major}.{self.fw_minor}.{self.fw_patch}"

    @property
    def is_virtual(self) -> bool:
        """A virtual rig (the Python engine or the firmware in simavr) announces an id starting VRIG."""
        return self.rig_id.startswith("VRIG")

    def pack(self) -> bytes:
        rid = self.rig_id.encode("ascii")[:8].ljust(8, b"\0")
        return struct.pack(_FMT[HELLO_REPLY], self.fw_major, self.fw_minor, self.fw_patch, self.protocol,
                           rid, self.rate_hz, self.adc_bits, self.rad_per_count, self.upright_counts,
                           self.v_max, self.window_max_deg, self.watchdog_ms, self.cal_source)

    @classmethod
    def unpack(cls, payload: bytes) -> "HelloReply":
        v = list(struct.unpack(_FMT[HELLO_REPLY], payload))
        v[4] = v[4].rstrip(b"\0").decode("ascii", errors="replace")
        return cls(*v)


@dataclass(frozen=True)
class Telemetry:
    """One control period: tick, raw ADC count, PWM written, aux channel, mode, flags."""

    tick: int
    adc: int
    pwm1: int
    pwm2: int
    aux: int
    mode: int
    flags: int

    def pack(self) -> bytes:
        return struct.pack(_FMT[TELEMETRY], *astuple(self))

    @classmethod
    def unpack(cls, payload: bytes) -> "Telemetry":
        return cls(*struct.unpack(_FMT[TELEMETRY], payload))


@dataclass(frozen=True)
class Ack:
    of_type: int
    of_seq: int
    status: int

    def pack(self) -> bytes:
        return struct.pack(_FMT[ACK], self.of_type, self.of_seq, self.status)

    @classmethod
    def unpack(cls, payload: bytes) -> "Ack":
        return cls(*struct.unpack(_FMT[ACK], payload))


@dataclass(frozen=True)
class Event:
    code: int
    tick: int

    def pack(self) -> bytes:
        return struct.pack(_FMT[EVENT], self.code, self.tick)

    @classmethod
    def unpack(cls, payload: bytes) -> "Event":
        return cls(*struct.unpack(_FMT[EVENT], payload))


def pack_drop(duration_ms: int) -> bytes:
    return struct.pack(_FMT[DROP], duration_ms)


def pack_step(motor: int, volts: float, pre_ms: int, duration_ms: int) -> bytes:
    return struct.pack(_FMT[STEP], motor, volts, pre_ms, duration_ms)


def est_flags(deadzone: bool, law_uses_estimate: bool, friction: bool, thdd: str = "model",
              rest: bool = False) -> int:
    """TRIAL ``est_flags`` (PROTOCOL.md v2)."""
    return ((EST_DEADZONE if deadzone else 0) | (EST_LAW_THETA if law_uses_estimate else 0)
            | (EST_FRICTION if friction else 0) | (THDD_SOURCES.index(thdd) << EST_THDD_SHIFT)
            | (EST_REST if rest else 0))


def pack_trial(law: str, allocation: str, weight: float, gains: tuple[float, ...],
               duration_ms: int, window_deg: float, estimator: str = "fd", flags: int = 0,
               k: tuple[float, float, float] = (0.0, 0.0, 0.0), lp_a: float = 1.0) -> bytes:
    """TRIAL payload; ``gains`` are the four slots of PROTOCOL.md (unused ones 0).

    ``estimator`` (``fd``, ``kalman``, ``kalman_model``), ``flags`` (:func:`est_flags`),
    the steady-state gain ``k`` and the fd low-pass coefficient ``lp_a`` are the v2 fields.
    """
    g = tuple(gains) + (0.0,) * (4 - len(gains))
    return struct.pack(_FMT[TRIAL], LAWS.index(law), ALLOCATIONS.index(allocation), weight, *g[:4],
                       duration_ms, window_deg, ESTIMATORS.index(estimator), flags, *tuple(k)[:3], lp_a)


def pack_cal_set(rad_per_count: float, upright_counts: float) -> bytes:
    return struct.pack(_FMT[CAL_SET], rad_per_count, upright_counts)


def pack_sim_operator(theta_deg: float, jitter_deg: float, release_ms: int) -> bytes:
    return struct.pack(_FMT[SIM_OPERATOR], theta_deg, jitter_deg, release_ms)


def unpack(msg_type: int, payload: bytes) -> tuple:
    """Fields of a command payload in the order of PROTOCOL.md (length already checked)."""
    return struct.unpack(_FMT[msg_type], payload)


def finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


# --------------------------------------------------------------------------- receiver

@dataclass(frozen=True)
class Frame:
    msg_type: int
    seq: int
    payload: bytes


class Decoder:
    """Byte-stream receiver of PROTOCOL.md with resynchronisation.

    ``feed(data)`` yields every good frame in order; ``rejected`` counts
    frames with a length above ``MAX_PAYLOAD`` or a bad CRC and, when
    ``known`` (type -> payload length) is given, frames of another type or
    of the wrong length. The host passes the rig-to-host types; the rig
    passes None and answers such frames itself with ACK ``BAD_FRAME``.

    Resynchronisation starts at the earliest possible sync: after a bad
    frame, from the byte after its ``SYNC0``; after a good one, from the
    byte after *its* ``SYNC0`` too, because a frame cut short is completed by
    the next frame's first bytes and can still pass its CRC (a frame cut by
    one byte whose CRC ends in ``0xA5`` does, 1 in 256). A frame found
    inside bytes that already made a frame is delivered only if it ends after
    that frame and its own CRC holds; a failed attempt there is not counted as
    rejected (those bytes were already accounted for).
    """

    def __init__(self, known: dict[int, int] | None = None) -> None:
        self.buf = bytearray()
        self.rejected = 0
        self.good = 0
        self.known = known
        self._owned = 0     # leading bytes of buf that belong to a frame already accepted

    def _drop(self, n: int) -> None:
        del self.buf[:n]
        self._owned = max(0, self._owned - n)

    def _reject(self) -> None:
        """A failed attempt at buf[0]: count it (unless inside an accepted frame), hunt on."""
        if self._owned == 0:
            self.rejected += 1
        self._drop(1)

    def feed(self, data: bytes) -> Iterator[Frame]:
        buf = self.buf
        buf += data
        while True:
            i = buf.find(SYNC0)
            if i < 0:
                self._drop(len(buf))
                return
            if i:
                self._drop(i)
            if len(buf) < 2:
                return
            if buf[1] != SYNC1:
                self._drop(1)
                continue
            if len(buf) < 3:
                return
            n = buf[2]
            if n > MAX_PAYLOAD:
                self._reject()
                continue
            total = n + OVERHEAD
            if 0 < self._owned and total <= self._owned:   # wholly inside an accepted frame: its content
                self._drop(1)
                continue
            if len(buf) < total:
                return
            body = bytes(buf[2:5 + n])
            if crc16(body) != buf[5 + n] | (buf[6 + n] << 8):
                self._reject()
                continue
            msg_type = body[1]
            inside = self._owned > 0
            # keep the frame's bytes after SYNC0: the next frame may start inside them
            self._drop(1)
            self._owned = total - 1
            if self.known is not None and self.known.get(msg_type) != n:
                if not inside:
                    self.rejected += 1
                continue
            self.good += 1
            yield Frame(msg_type, body[2], body[3:])


    def flush(self) -> Iterator[Frame]:
        """End of the stream: a frame still waiting for bytes is rejected, the rest searched.

        On a live link more bytes always come and complete (or fail) a frame
        whose ``LEN`` was corrupted upwards; when the stream ends, the good
        frames buffered behind it are found here.
        """
        while True:
            yield from self.feed(b"")
            if not self.buf:
                return
            if len(self.buf) >= 2 and self.buf[1] == SYNC1:
                self._reject()
            else:
                self._drop(1)


class SeqTracker:
    """Loss and duplicate counting from one direction's sequence numbers (mod 256)."""

    def __init__(self) -> None:
        self.last: int | None = None
        self.lost = 0
        self.duplicates = 0

    def reset(self) -> None:
        """After a handshake: the next frame sets the reference."""
        self.last = None

    def accept(self, seq: int) -> bool:
        """Count ``seq``; False for a duplicate (to be dropped)."""
        if self.last is None:
            self.last = seq
            return True
        gap = (seq - self.last) & 0xFF
        if gap == 0:
            self.duplicates += 1
            return False
        self.lost += gap - 1
        self.last = seq
        return True
