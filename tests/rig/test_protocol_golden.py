"""The golden frames the firmware is tested against, decoded and re-encoded by the host codec.

The file is generated on the firmware side (``firmware/tests/gen_golden.py``);
without it (not generated yet) the test is skipped.
"""

from __future__ import annotations

import json

import pytest

from pipeline.rig import protocol as P

from tests.paths import ROOT
CANDIDATES = (ROOT / "firmware/tests/golden_frames.json",)


def golden() -> dict:
    for path in CANDIDATES:
        if path.exists():
            return json.loads(path.read_text())
    pytest.skip("firmware/tests/golden_frames.json not generated yet")


def _encode_fields(name: str, f: dict) -> bytes:
    if name in ("HELLO", "HEARTBEAT", "STOP", "CAL_CLEAR"):
        return b""
    if name == "CAL_SET":
        return P.pack_cal_set(f["rad_per_count"], f["upright_counts"])
    if name == "DROP":
        return P.pack_drop(f["duration_ms"])
    if name == "STEP":
        return P.pack_step(f["motor"], f["volts"], f["pre_ms"], f["duration_ms"])
    if name == "TRIAL":
        return P.pack_trial(P.LAWS[f["law"]], P.ALLOCATIONS[f["allocation"]], f["weight"],
                            (f["g0"], f["g1"], f["g2"], f["g3"]), f["duration_ms"], f["window_deg"],
                            P.ESTIMATORS[f["estimator"]], f["est_flags"], (f["k0"], f["k1"], f["k2"]),
                            f["lp_a"])
    cls = {"ACK": P.Ack, "HELLO_REPLY": P.HelloReply, "TELEMETRY": P.Telemetry, "EVENT": P.Event}[name]
    return cls(**f).pack()


def test_crc_check_value_matches():
    g = golden()
    assert P.crc16(g["crc_check"]["ascii"].encode()) == g["crc_check"]["crc"]
    assert g["protocol"] == P.PROTOCOL_VERSION


def test_every_golden_frame_decodes_and_reencodes_byte_identically():
    g = golden()
    assert g["frames"], "no frames in the golden file"
    for item in g["frames"]:
        raw = bytes.fromhex(item["hex"])
        dec = P.Decoder()
        frames = list(dec.feed(raw))
        assert len(frames) == 1 and dec.rejected == 0, item["name"]
        f = frames[0]
        assert (f.msg_type, f.seq, len(f.payload)) == (item["type"], item["seq"], item["len"]), item["name"]
        assert P.LENGTHS[f.msg_type] == item["len"], item["name"]
        payload = _encode_fields(item["name"], item["fields"])
        assert P.encode(item["type"], item["seq"], payload) == raw, item["name"]


def test_golden_streams_give_the_same_accepts_and_counts():
    """The receiver and sequence rules of PROTOCOL.md (a HELLO resets the reference, as on the rig)."""
    g = golden()
    for s in g["streams"]:
        dec, seq = P.Decoder(), P.SeqTracker()
        accepted = []
        for f in dec.feed(bytes.fromhex(s["hex"])):
            if f.msg_type == P.HELLO:
                seq.reset()
            if seq.accept(f.seq):
                accepted.append({"type": f.msg_type, "seq": f.seq})
        assert accepted == s["accepted"], s["name"]
        assert dec.rejected == s["crc_rejected"], s["name"]
        assert (seq.lost, seq.duplicates) == (s["lost"], s["duplicates"]), s["name"]


def test_virtual_firmware_answers_the_golden_commands():
    """Each golden host-to-rig command is accepted by the virtual rig's receiver (ACK, not BAD_FRAME)."""
    from pipeline.model.params import Params
    from pipeline.vrig.python_firmware import RigConfig, VirtualFirmware

    g = golden()
    out = []
    fw = VirtualFirmware(RigConfig(), Params(), lambda b, d: out.append(b))
    for item in g["frames"]:
        if item["direction"] != "host_to_rig":
            continue
        out.clear()
        fw.on_bytes(P.encode(P.STOP, (item["seq"] - 1) & 0xFF), 0)  # idle first, so no BUSY
        out.clear()
        fw.on_bytes(bytes.fromhex(item["hex"]), 0)
        replies = [f for b in out for f in P.Decoder().feed(b)]
        assert replies, item["name"]
        if item["name"] == "HELLO":
            assert replies[0].msg_type == P.HELLO_REPLY
        else:
            ack = P.Ack.unpack(replies[-1].payload)
            assert (ack.of_type, ack.of_seq) == (item["type"], item["seq"]), item["name"]
            assert ack.status != P.ACK_BAD_FRAME, item["name"]


def test_calibration_record_matches_the_golden_bytes():
    """The host's EEPROM record encoder gives the independent generator's bytes, and reads them back."""
    from pipeline.rig import calrecord

    g = golden()
    assert g["cal_records"]
    for rec in g["cal_records"]:
        raw = bytes.fromhex(rec["hex"])
        assert calrecord.encode(rec["rad_per_count"], rec["upright_counts"]) == raw
        assert calrecord.decode(raw) == (P.CAL_EEPROM, rec["rad_per_count"], rec["upright_counts"])
        for i in range(len(raw)):   # any flipped bit leaves the build's defaults in force
            bad = bytearray(raw)
            bad[i] ^= 0x01
            assert calrecord.decode(bytes(bad))[0] != P.CAL_EEPROM
