"""The receiver against faulty byte streams: a fault costs only the frames it touches.

PROTOCOL.md: "garbage, a truncated frame or a flipped bit costs at most that
frame: the next good frame is always found". Streams of valid frames get random
cuts (bytes removed inside a frame), bit flips and inserted garbage (rich in the
sync bytes), are fed in random chunks, and every frame no fault touched must come
out, in order, by the end of the stream.
"""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeline.rig import protocol as P

TYPES = sorted(P.RIG_TO_HOST)


@st.composite
def faulty_stream(draw):
    n = draw(st.integers(1, 25))
    frames, stream, touched = [], bytearray(), []
    for i in range(n):
        t = draw(st.sampled_from(TYPES))
        payload = draw(st.binary(min_size=P.RIG_TO_HOST[t], max_size=P.RIG_TO_HOST[t]))
        raw = bytearray(P.encode(t, i, payload))
        fault = draw(st.sampled_from(("none", "none", "none", "cut", "tail", "flip", "garbage")))
        hit = False
        if fault == "cut":
            at = draw(st.integers(0, len(raw) - 1))
            k = draw(st.integers(1, len(raw) - at))
            del raw[at:at + k]
            hit = True
        elif fault == "tail":   # the end of a frame lost: the next frame completes it
            del raw[len(raw) - draw(st.integers(1, 3)):]
            hit = True
        elif fault == "flip":
            at = draw(st.integers(0, len(raw) - 1))
            raw[at] ^= 1 << draw(st.integers(0, 7))
            hit = True
        elif fault == "garbage":   # before the frame; the frame itself is intact
            g = draw(st.lists(st.sampled_from((P.SYNC0, P.SYNC1, 0, 3, 12, 48, 49, 0x80, 0x82, 0xFF)),
                              max_size=60))
            stream += bytes(g)
        frames.append((t, i, bytes(payload)))
        touched.append(hit)
        stream += raw
    cuts = sorted(draw(st.lists(st.integers(0, len(stream)), max_size=8)))
    return frames, touched, bytes(stream), cuts


def _is_subsequence(wanted, got):
    it = iter(got)
    return all(any(w == g for g in it) for w in wanted)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(faulty_stream())
def test_every_frame_no_fault_touched_is_delivered_in_order(case):
    frames, touched, stream, cuts = case
    dec = P.Decoder(P.RIG_TO_HOST)
    got = []
    for a, b in zip([0, *cuts], [*cuts, len(stream)]):
        got += [(f.msg_type, f.seq, f.payload) for f in dec.feed(stream[a:b])]
    got += [(f.msg_type, f.seq, f.payload) for f in dec.flush()]   # the stream ends
    wanted = [f for f, hit in zip(frames, touched) if not hit]
    assert _is_subsequence(wanted, got), (wanted, got)


def test_frame_cut_by_one_byte_costs_only_itself():
    # a frame missing its last byte is completed by the next frame's SYNC0; when its CRC's
    # high byte is 0xA5 it passes (1 frame in 256) and used to swallow the next frame's sync
    seq = next(s for s in range(256)
               if P.encode(P.TELEMETRY, s, bytes(range(12)))[-1] == P.SYNC0)
    cut = P.encode(P.TELEMETRY, seq, bytes(range(12)))[:-1]
    nxt = P.encode(P.TELEMETRY, (seq + 1) & 0xFF, bytes(12))
    dec = P.Decoder(P.RIG_TO_HOST)
    frames = list(dec.feed(cut + nxt))
    assert [f.seq for f in frames][-1] == (seq + 1) & 0xFF


def test_frame_encoded_inside_a_payload_is_not_delivered():
    inner = P.encode(P.EVENT, 7, P.Event(3, 1).pack())          # 10 bytes, fits a 12-byte payload
    outer = P.encode(P.TELEMETRY, 1, inner + b"\0\0")
    dec = P.Decoder(P.RIG_TO_HOST)
    assert [f.seq for f in dec.feed(outer + P.encode(P.ACK, 2, bytes(3)))] == [1, 2]
    assert dec.rejected == 0
