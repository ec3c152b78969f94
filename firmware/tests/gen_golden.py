#!/usr/bin/env python3
"""Generate golden_frames.json: protocol-v2 frames as hex bytes + decoded fields.

An implementation of PROTOCOL.md written independently of the C firmware,
using only the standard library. The firmware test (tests/test_golden.cpp)
and the host-side Python tests decode every frame and re-encode it
byte-identically, and run every byte stream through their receivers.

    python3 firmware/tests/gen_golden.py -o firmware/tests/golden_frames.json
"""

import argparse
import json
import struct
import sys

SYNC = b"\xA5\x5A"
MAX_PAYLOAD = 48

# type: (name, direction, struct format after '<', field names)
MESSAGES = {
    0x01: ("HELLO", "host_to_rig", "", []),
    0x02: ("HEARTBEAT", "host_to_rig", "", []),
    0x03: ("STOP", "host_to_rig", "", []),
    0x10: ("DROP", "host_to_rig", "I", ["duration_ms"]),
    0x11: ("STEP", "host_to_rig", "BfHI", ["motor", "volts", "pre_ms", "duration_ms"]),
    0x12: ("TRIAL", "host_to_rig", "BBfffffIfBBffff",
           ["law", "allocation", "weight", "g0", "g1", "g2", "g3", "duration_ms", "window_deg",
            "estimator", "est_flags", "k0", "k1", "k2", "lp_a"]),
    0x20: ("CAL_SET", "host_to_rig", "ff", ["rad_per_count", "upright_counts"]),
    0x21: ("CAL_CLEAR", "host_to_rig", "", []),
    0x80: ("ACK", "rig_to_host", "BBB", ["of_type", "of_seq", "status"]),
    0x81: ("HELLO_REPLY", "rig_to_host", "BBBB8sHBffffHB",
           ["fw_major", "fw_minor", "fw_patch", "protocol", "rig_id", "rate_hz", "adc_bits",
            "rad_per_count", "upright_counts", "v_max", "window_max_deg", "watchdog_ms", "cal_source"]),
    0x82: ("TELEMETRY", "rig_to_host", "HHhhhBB", ["tick", "adc", "pwm1", "pwm2", "aux", "mode", "flags"]),
    0x83: ("EVENT", "rig_to_host", "BH", ["code", "tick"]),
}
TYPE_OF = {v[0]: k for k, v in MESSAGES.items()}


def crc16_ccitt_false(data: bytes) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no xorout."""
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def f32(x: float) -> float:
    """Round to the nearest IEEE-754 single (the value the wire carries)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def encode_payload(name: str, fields: dict) -> bytes:
    _, _, fmt, names = MESSAGES[TYPE_OF[name]]
    values = []
    for n in names:
        v = fields[n]
        values.append(v.encode("ascii") if n == "rig_id" else v)
    return struct.pack("<" + fmt, *values)


def encode_frame(type_: int, seq: int, payload: bytes) -> bytes:
    assert len(payload) <= MAX_PAYLOAD
    body = bytes([len(payload), type_, seq & 0xFF]) + payload
    return SYNC + body + struct.pack("<H", crc16_ccitt_false(body))


def frame(name: str, seq: int, **fields) -> dict:
    type_ = TYPE_OF[name]
    for k, v in list(fields.items()):
        if isinstance(v, float):
            fields[k] = f32(v)
    payload = encode_payload(name, fields)
    return {
        "name": name,
        "direction": MESSAGES[type_][1],
        "type": type_,
        "seq": seq,
        "len": len(payload),
        "fields": fields,
        "hex": encode_frame(type_, seq, payload).hex(),
    }


class Receiver:
    """Reference receiver: hunt SYNC0 SYNC1, LEN <= MAX, CRC; on a failure
    resume from the byte after the failed frame's SYNC0. SEQ: a gap of k =
    k lost, a repeat = duplicate (dropped); HELLO resets the reference."""

    def __init__(self):
        self.buf = bytearray()
        self.frames = []
        self.crc_rejected = 0
        self.lost = 0
        self.duplicates = 0
        self.last = None

    def push(self, data: bytes):
        self.buf += data
        while self.buf:
            if self.buf[0] != 0xA5:
                del self.buf[0]
                continue
            if len(self.buf) < 2:
                return
            if self.buf[1] != 0x5A:
                del self.buf[0]
                continue
            if len(self.buf) < 3:
                return
            n = self.buf[2]
            if n > MAX_PAYLOAD:
                self.crc_rejected += 1
                del self.buf[0]
                continue
            if len(self.buf) < n + 7:
                return
            body = bytes(self.buf[2:5 + n])
            (crc,) = struct.unpack("<H", self.buf[5 + n:7 + n])
            if crc != crc16_ccitt_false(body):
                self.crc_rejected += 1
                del self.buf[0]
                continue
            del self.buf[:n + 7]
            self._accept(body[1], body[2])

    def _accept(self, type_, seq):
        if type_ == 0x01:
            self.last = None
        if self.last is not None:
            gap = (seq - self.last) & 0xFF
            if gap == 0:
                self.duplicates += 1
                return
            self.lost += gap - 1
        self.last = seq
        self.frames.append({"type": type_, "seq": seq})


def stream(name: str, parts) -> dict:
    data = b"".join(parts)
    rx = Receiver()
    rx.push(data)
    return {
        "name": name,
        "hex": data.hex(),
        "accepted": rx.frames,
        "crc_rejected": rx.crc_rejected,
        "lost": rx.lost,
        "duplicates": rx.duplicates,
    }


def cal_record(rad_per_count: float, upright_counts: float) -> dict:
    """The EEPROM calibration record (PROTOCOL.md, Calibration): "RWC", version 1,
    rad_per_count f32, upright_counts f32, CRC-16/CCITT-FALSE of those 12 bytes."""
    body = b"RWC\x01" + struct.pack("<ff", rad_per_count, upright_counts)
    rec = body + struct.pack("<H", crc16_ccitt_false(body))
    return {"rad_per_count": f32(rad_per_count), "upright_counts": f32(upright_counts), "hex": rec.hex()}


def build() -> dict:
    frames = [
        frame("HELLO", 0),
        frame("HEARTBEAT", 1),
        frame("STOP", 255),
        frame("DROP", 2, duration_ms=10000),
        frame("STEP", 3, motor=2, volts=-6.5, pre_ms=500, duration_ms=5000),
        frame("STEP", 4, motor=1, volts=12.0, pre_ms=0, duration_ms=60000),
        frame("TRIAL", 5, law=0, allocation=0, weight=0.5, g0=15.0, g1=15.0, g2=0.0, g3=0.0,
              duration_ms=10000, window_deg=5.0, estimator=0, est_flags=0, k0=0.0, k1=0.0, k2=0.0,
              lp_a=1.0),
        frame("TRIAL", 6, law=1, allocation=2, weight=0.3, g0=10.0, g1=2.0, g2=0.05, g3=0.0,
              duration_ms=20000, window_deg=2.5, estimator=2, est_flags=7, k0=0.1249667, k1=4.168012,
              k2=24.91598, lp_a=1.0),
        frame("TRIAL", 7, law=2, allocation=3, weight=0.0, g0=30.0, g1=1.0, g2=2.0, g3=1.0,
              duration_ms=1, window_deg=30.0, estimator=1, est_flags=11, k0=0.1530757, k1=6.354494,
              k2=131.8942, lp_a=0.3995),
        frame("CAL_SET", 8, rad_per_count=0.01840777, upright_counts=519.3),
        frame("CAL_CLEAR", 9),
        frame("ACK", 0, of_type=0x12, of_seq=7, status=0),
        frame("ACK", 1, of_type=0x10, of_seq=200, status=4),
        frame("HELLO_REPLY", 2, fw_major=0, fw_minor=3, fw_patch=0, protocol=3, rig_id="RWP-01",
              rate_hz=500, adc_bits=10, rad_per_count=0.01840777, upright_counts=511.5,
              v_max=12.0, window_max_deg=30.0, watchdog_ms=500, cal_source=1),
        frame("TELEMETRY", 3, tick=0, adc=512, pwm1=0, pwm2=0, aux=0, mode=0, flags=4),
        frame("TELEMETRY", 4, tick=65535, adc=1023, pwm1=-255, pwm2=255, aux=-32768, mode=4, flags=5),
        frame("TELEMETRY", 5, tick=1234, adc=37, pwm1=128, pwm2=-1, aux=32767, mode=2, flags=1),
        frame("EVENT", 6, code=6, tick=0),
        frame("EVENT", 7, code=3, tick=30000),
    ]

    def raw(name, seq, **f):
        return bytes.fromhex(frame(name, seq, **f)["hex"])

    good = [raw("HEARTBEAT", s) for s in range(4)]
    step = raw("STEP", 9, motor=1, volts=3.0, pre_ms=0, duration_ms=1000)
    flipped = bytearray(step)
    flipped[7] ^= 0x10
    streams = [
        stream("clean", good),
        stream("garbage_prefix", [b"\x00\xff\xa5\x13\xa5\xa5\x5a\x3c", *good]),
        stream("truncated_then_good", [step[:9], *good, raw("STOP", 4), raw("STOP", 5)]),
        stream("flipped_bit", [bytes(flipped), raw("STOP", 10)]),
        stream("len_too_big", [b"\xa5\x5a\x31", raw("STOP", 1)]),
        stream("seq_gap_and_duplicate", [raw("HEARTBEAT", 10), raw("HEARTBEAT", 11),
                                         raw("HEARTBEAT", 11), raw("HEARTBEAT", 15),
                                         raw("HEARTBEAT", 0)]),
        stream("hello_resets_reference", [raw("HEARTBEAT", 7), raw("HELLO", 7), raw("HEARTBEAT", 8)]),
        stream("sync_bytes_inside_payload", [raw("DROP", 1, duration_ms=0x5AA55AA5), raw("STOP", 2)]),
    ]
    # sanity checks of the reference itself
    by = {s["name"]: s for s in streams}
    assert [f["seq"] for f in by["garbage_prefix"]["accepted"]] == [0, 1, 2, 3]
    assert by["flipped_bit"]["crc_rejected"] >= 1 and len(by["flipped_bit"]["accepted"]) == 1
    assert by["seq_gap_and_duplicate"]["lost"] == 3 + 240 and by["seq_gap_and_duplicate"]["duplicates"] == 1
    assert by["hello_resets_reference"]["duplicates"] == 0
    assert len(by["sync_bytes_inside_payload"]["accepted"]) == 2
    return {
        "protocol": 3,
        "generator": "firmware/tests/gen_golden.py",
        "notes": "little-endian; f32 fields are given as the exact double value of the float32; "
                 "rig_id is ASCII, NUL padded to 8 bytes on the wire; crc_rejected counts CRC "
                 "failures and LEN > 48 headers; 'accepted' excludes duplicates",
        "crc_check": {"ascii": "123456789", "crc": crc16_ccitt_false(b"123456789")},
        "cal_records": [cal_record(0.01840777, 519.3), cal_record(0.006135923, 7.25)],
        "frames": frames,
        "streams": streams,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", required=True)
    args = ap.parse_args(argv)
    data = build()
    assert data["crc_check"]["crc"] == 0x29B1
    for f in data["frames"]:
        if f["name"] == "HELLO_REPLY":
            f["fields"]["rig_id"] = f["fields"]["rig_id"].rstrip("\0")
    with open(args.output, "w") as fh:
        json.dump(data, fh, indent=1)
        fh.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
