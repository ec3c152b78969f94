"""Fault injection between the virtual rig and the host, over real pseudo-terminals.

The proxy (pipeline.vrig.link_faults) applies a seeded schedule of faults to the
mode's TELEMETRY frames and logs each one; the host's lost and rejected
counts must equal what the faults imply, exactly, and every row must be a
frame the rig sent, unaltered.
"""

from __future__ import annotations

import copy
import os
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import serial

from pipeline.model.params import params_from_dict
from pipeline.rig import protocol as P
from pipeline.rig.capture import Request, capture
from pipeline.vrig.link_faults import FaultProxy, Schedule
from pipeline.rig.ingest import ingest
from pipeline.rig.link import RigLink
from pipeline.rig.rawfile import meta_path
from pipeline.vrig.bench import PtyServer, PythonEngine, spec_of

from tests.conftest import params_data
PARAMS = params_data()
SOURCE = {"kind": "virtual_rig", "note": "fault-injection test"}


def _run(tmp_path: Path, schedule: Schedule | None, duration_s: float, speed: float = 0.0):
    """Capture a drop through the proxy (or directly); returns (outcome, rows, rig, proxy)."""
    rig = PythonEngine(spec_of(params_from_dict(copy.deepcopy(PARAMS))), keep_sent=True)
    server = PtyServer(rig, speed=speed).start()
    proxy = FaultProxy(server.path, schedule).start() if schedule is not None else None
    try:
        with serial.Serial(proxy.path if proxy else server.path, 115200, timeout=0.05) as ser:
            link = RigLink(ser)
            hello = link.handshake()
            out = capture(link, hello, Request("drop", duration_s), tmp_path / "rec.csv", SOURCE,
                          progress=False, say=lambda m: None)
    finally:
        if proxy is not None:
            proxy.close()
        server.close()
    assert server.error is None and server.dropped == 0
    rows = pd.read_csv(out.path)
    return out, rows, rig, proxy


def _sent_mode_frames(rig: PythonEngine) -> pd.DataFrame:
    frames = [f for b in rig.sent for f in P.Decoder().feed(b)]
    tel = [(f.seq, *dataclass_tuple(P.Telemetry.unpack(f.payload))) for f in frames]
    df = pd.DataFrame(tel, columns=["seq", "tick", "adc", "pwm1", "pwm2", "aux", "mode", "flags"])
    return df[df["mode"] == P.MODE_DROP].reset_index(drop=True)


def dataclass_tuple(t: P.Telemetry) -> tuple:
    return (t.tick, t.adc, t.pwm1, t.pwm2, t.aux, t.mode, t.flags)


COLS = ["seq", "tick", "adc", "pwm1", "pwm2", "aux", "mode", "flags"]


@pytest.mark.parametrize("seed", [11, 12])
def test_fault_counts_are_exact_and_no_bad_frame_becomes_a_row(tmp_path, seed):
    n = 10000                                                    # 20 s at 500 Hz
    kinds = {"drop": 12, "dup": 12, "flip": 25, "truncate": 12, "drop_byte": 12, "dup_byte": 12,
             "garbage": 15, "fake_header": 10}
    schedule = Schedule.random(seed, n, kinds)
    out, rows, rig, proxy = _run(tmp_path, schedule, 20.0)
    applied = [a.kind for a in proxy.applied]
    assert sorted(applied) == sorted(k for k, c in kinds.items() for _ in range(c))  # all applied
    lost, rejected = proxy.expected()
    assert (out.lost, out.rejected) == (lost, rejected)
    meta = json.loads(meta_path(out.path).read_text())
    assert (meta["frames_lost"], meta["frames_rejected"]) == (lost, rejected)
    assert out.complete and meta["frames_received"] == len(rows) == n - lost
    sent = _sent_mode_frames(rig)
    assert len(sent) == n
    gone = {a.tick for a in proxy.applied if a.kind in ("drop", "flip", "truncate", "drop_byte", "dup_byte")}
    expect = sent[~sent["tick"].isin(gone)].reset_index(drop=True)
    # every row is a frame the rig sent, unaltered, once, in order
    assert rows[COLS].equals(expect[COLS])
    # ingest leaves the lost frames as gaps in t, never filled in
    series = pd.read_csv(ingest(out.path, tmp_path / "processed.csv"))
    dt = np.diff(series["t_s"].to_numpy()) * 500
    assert len(series) == n - lost and round(float(np.sum(dt - 1))) == lost


def test_disconnect_mid_capture(tmp_path):
    out, rows, rig, proxy = _run(tmp_path, Schedule({3000: "disconnect"}), 20.0)
    meta = json.loads(meta_path(out.path).read_text())
    assert not out.complete and out.end_reason == "disconnected" and meta["complete"] is False
    sent = _sent_mode_frames(rig)
    assert 0 < len(rows) <= 3000
    assert rows[COLS].equals(sent[COLS].iloc[:len(rows)])    # a clean prefix: nothing invented
    assert out.lost == 0 and out.rejected == 0


def test_sixty_seconds_at_500_hz_without_loss(tmp_path):
    """The firmware's longest mode on a clean link, as fast as the host reads: 30 000 frames,
    every tick once (through the tick counter's first 30 000 of 65 536 and 117 SEQ wraps)."""
    out, rows, rig, _ = _run(tmp_path, None, 60.0, speed=0.0)
    assert out.complete and out.lost == 0 and out.rejected == 0
    assert len(rows) == 30000 and (rows["tick"].to_numpy() == np.arange(30000)).all()


@pytest.mark.slow
def test_sixty_seconds_in_real_time_without_loss(tmp_path):
    """Paced by the wall clock the rig drops telemetry when the host falls behind (as the
    firmware does on a full link); in real time none may be dropped or lost."""
    out, rows, rig, _ = _run(tmp_path, None, 60.0, speed=1.0)
    assert out.complete and out.lost == 0 and out.rejected == 0
    assert len(rows) == 30000 and (rows["tick"].to_numpy() == np.arange(30000)).all()


def _telemetry(seq: int, tick: int) -> bytes:
    return P.encode(P.TELEMETRY, seq, P.Telemetry(tick, 512, 0, 0, 0, P.MODE_TRIAL, 5).pack())


def _cut_last_bytes(schedule: Schedule, n_frames: int, clean_at: int) -> tuple[FaultProxy, list[int], P.SeqTracker,
                                                                                  P.Decoder]:
    """``n_frames`` trial frames through a proxy whose every cut is the last byte; frame 1 ends in 0xA5
    (a cut there is undone by the next SYNC0) and frame ``clean_at`` does not. Returns the proxy, the
    sequence numbers a host keeps, its sequence tracker and its decoder."""
    master, slave = os.openpty()
    proxy = FaultProxy(os.ttyname(slave), schedule)
    proxy._corrupt = lambda kind, frame: frame[:-1]
    try:
        start = next(k for k in range(1 << 16) if _telemetry(1, k)[-1] == P.SYNC0
                     and _telemetry(clean_at, k + clean_at - 1)[-1] != P.SYNC0)
        frames = [_telemetry(s, start - 1 + s) for s in range(n_frames)]
        sent = b"".join(proxy._process(b, next(P.Decoder().feed(b))) for b in frames)
    finally:
        proxy.close()
        os.close(master)
        os.close(slave)
    host, seqs = P.Decoder({P.TELEMETRY: P.LENGTHS[P.TELEMETRY]}), P.SeqTracker()
    return proxy, [f.seq for f in host.feed(sent) if seqs.accept(f.seq)], seqs, host


def test_a_corruption_the_next_frame_would_undo_is_deferred():
    """A frame cut by its last byte, 0xA5, is whole again with the next frame's SYNC0: the receiver
    loses nothing, so the proxy must not count it harmed; it sends it intact and harms the next."""
    proxy, got, seqs, host = _cut_last_bytes(Schedule({1: "truncate"}), 6, clean_at=2)
    assert [(a.kind, a.seq) for a in proxy.applied] == [("truncate", 2)]     # moved to the frame after
    assert got == [0, 1, 3, 4, 5] and (seqs.lost, host.rejected) == proxy.expected() == (1, 1)


def test_a_deferred_fault_never_displaces_a_scheduled_one():
    """A fault deferred into a frame that has its own scheduled fault: both are applied, in turn."""
    proxy, got, seqs, host = _cut_last_bytes(Schedule({1: "truncate", 2: "drop"}), 7, clean_at=3)
    # the cut of frame 1 would be undone: it moves to frame 2, whose drop waits for frame 3
    assert [(a.kind, a.seq) for a in proxy.applied] == [("truncate", 2), ("drop", 3)]
    assert got == [0, 1, 4, 5, 6] and (seqs.lost, host.rejected) == proxy.expected() == (2, 1)
