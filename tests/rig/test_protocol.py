"""The protocol codec (firmware/PROTOCOL.md): CRC, framing, resynchronisation, sequence counts."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from pipeline.rig import protocol as P


def test_crc_check_value():
    # PROTOCOL.md: crc16(b"123456789") == 0x29B1 (CRC-16/CCITT-FALSE); empty input leaves the init
    assert P.crc16(b"123456789") == 0x29B1
    assert P.crc16(b"") == 0xFFFF


def test_frame_layout():
    frame = P.encode(P.ACK, 5, bytes((0x10, 0x07, 0x00)))
    assert frame[:5] == bytes((0xA5, 0x5A, 3, 0x80, 5))
    assert len(frame) == 3 + P.OVERHEAD
    assert struct.unpack("<H", frame[-2:])[0] == P.crc16(frame[2:-2])
    with pytest.raises(ValueError):
        P.encode(0x42, 0, bytes(P.MAX_PAYLOAD + 1))


def test_payload_lengths_follow_the_field_tables():
    # Sizes from the field lists of PROTOCOL.md (u8 = 1, u16/i16 = 2, u32/f32 = 4).
    assert P.LENGTHS[P.DROP] == 4
    assert P.LENGTHS[P.STEP] == 1 + 4 + 2 + 4
    assert P.LENGTHS[P.TRIAL] == 1 + 1 + 4 + 4 * 4 + 4 + 4 + 1 + 1 + 3 * 4 + 4  # v2: estimator fields
    assert P.LENGTHS[P.TRIAL] <= P.MAX_PAYLOAD
    assert P.LENGTHS[P.ACK] == 3 and P.LENGTHS[P.EVENT] == 3
    assert P.LENGTHS[P.HELLO_REPLY] == 4 + 8 + 2 + 1 + 4 * 4 + 2 + 1  # v3: cal_source
    assert P.LENGTHS[P.CAL_SET] == 2 * 4 and P.LENGTHS[P.CAL_CLEAR] == 0
    assert P.LENGTHS[P.TELEMETRY] == 2 * 5 + 1 + 1
    assert P.TELEMETRY_FRAME_BYTES == 19
    assert 0x70 <= P.SIM_OPERATOR <= 0x7F  # the appendix range for virtual-rig-only messages


@pytest.mark.parametrize("n", range(0, P.MAX_PAYLOAD + 1))
def test_roundtrip_every_length_with_sync_bytes_inside(n):
    payload = bytes((0xA5 ^ (k * 7)) & 0xFF for k in range(n))
    dec = P.Decoder()
    frames = list(dec.feed(P.encode(0x42, n, payload)))
    assert [(f.msg_type, f.seq, f.payload) for f in frames] == [(0x42, n, payload)]
    assert dec.rejected == 0


def test_byte_at_a_time_equals_one_chunk():
    rng = np.random.default_rng(3)
    stream = b"".join(P.encode(P.TELEMETRY, i, rng.bytes(12)) for i in range(50))
    one = [f.seq for f in P.Decoder().feed(stream)]
    dec = P.Decoder()
    bytewise = [f.seq for i in range(len(stream)) for f in dec.feed(stream[i:i + 1])]
    assert one == bytewise == list(range(50))


def test_garbage_then_frame():
    garbage = bytes(b for b in np.random.default_rng(1).bytes(200) if b != 0xA5)
    dec = P.Decoder()
    frames = list(dec.feed(garbage + P.encode(P.EVENT, 9, P.Event(3, 77).pack())))
    assert [f.seq for f in frames] == [9] and dec.rejected == 0


def test_bad_crc_costs_one_frame_and_resyncs_inside_it():
    good = [P.encode(P.TELEMETRY, i, bytes(range(12))) for i in range(3)]
    bad = bytearray(good[1])
    bad[7] ^= 0x10
    dec = P.Decoder(P.RIG_TO_HOST)
    frames = list(dec.feed(good[0] + bytes(bad) + good[2]))
    assert [f.seq for f in frames] == [0, 2]
    assert dec.rejected == 1


def test_oversize_length_is_rejected_and_hunting_resumes_after_sync0():
    dec = P.Decoder()
    bogus = bytes((0xA5, 0x5A, P.MAX_PAYLOAD + 1))
    frames = list(dec.feed(bogus + P.encode(P.ACK, 1, bytes(3))))
    assert [f.seq for f in frames] == [1] and dec.rejected == 1


def test_truncated_frame_then_good_frame():
    t = P.encode(P.TELEMETRY, 4, bytes(12))
    dec = P.Decoder(P.RIG_TO_HOST)
    frames = list(dec.feed(t[:9] + P.encode(P.TELEMETRY, 5, bytes(12))))
    assert [f.seq for f in frames] == [5] and dec.rejected == 1


def test_wrong_length_or_unknown_type_rejected_by_the_host():
    dec = P.Decoder(P.RIG_TO_HOST)
    stream = P.encode(P.TELEMETRY, 1, bytes(11)) + P.encode(0x7E, 2, b"") + P.encode(P.ACK, 3, bytes(3))
    assert [f.seq for f in dec.feed(stream)] == [3]
    assert dec.rejected == 2


def test_seq_tracker_gaps_duplicates_and_wrap():
    s = P.SeqTracker()
    accepted = [s.accept(q) for q in (250, 251, 251, 254, 255, 0, 3)]
    assert accepted == [True, True, False, True, True, True, True]
    assert s.duplicates == 1
    assert s.lost == 2 + 2  # 252, 253 and 1, 2 (mod 256)
    s.reset()
    assert s.accept(100) and s.lost == 4


def test_messages_roundtrip():
    h = P.HelloReply(0, 1, 0, 1, "RWP-01", 500, 10, 0.0184, 512.5, 12.0, 30.0, 500)
    back = P.HelloReply.unpack(h.pack())
    assert back.rig_id == "RWP-01" and back.rate_hz == 500 and back.watchdog_ms == 500
    assert back.rad_per_count == pytest.approx(0.0184, rel=1e-7)  # f32 on the wire
    t = P.Telemetry(65535, 1023, -255, 255, -32768, 4, 7)
    assert P.Telemetry.unpack(t.pack()) == t
    trial = P.unpack(P.TRIAL, P.pack_trial("pid", "wheel2", 0.3, (30.0, 1.0, 2.0, 1.0), 10000, 8.0))
    assert trial[:2] == (2, 4) and trial[7:9] == (10000, 8.0)
    assert trial[9:] == (0, 0, 0.0, 0.0, 0.0, 1.0)  # v2 defaults: raw finite differences
    flags = P.est_flags(True, True, True, "estimate")
    assert flags == 0x0F
    trial = P.unpack(P.TRIAL, P.pack_trial("smc", "equal_torque", 0.5, (10.0, 2.0, 0.1), 5000, 10.0,
                                           "kalman_model", flags, (0.125, 4.25, 24.5), 0.5))
    assert trial[9:] == (2, 0x0F, 0.125, 4.25, 24.5, 0.5)  # exact in f32
