"""Captures from the virtual rig over its default transport (a loopback socket): files, sidecars,
crashes, ingest. The pty carries the same bytes (tests/vrig/test_transport.py)."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.conftest import sigint_as_default

from pipeline.model.params import params_from_dict
from pipeline import recording
from pipeline.errors import UserError
from pipeline.rig import protocol as P
from pipeline.rig.capture import Request, capture
from pipeline.stages.rig_port import open_rig
from pipeline.rig.ingest import ingest
from pipeline.rig.link import RigLink
from pipeline.rig.rawfile import RAW_COLUMNS, RawWriter, meta_path, recover
from pipeline.vrig.bench import spec_of
from tests import inprocess

from tests.conftest import params_data
from tests.virtual_rig import capture_virtual
from tests.paths import ROOT
PARAMS = params_data()


def _capture(tmp_path: Path, req: Request, name: str = "rec.csv", data: dict | None = None):
    return capture_virtual(tmp_path / name, req, data or PARAMS)


def test_drop_capture_files_and_counts(tmp_path):
    out, server = _capture(tmp_path, Request("drop", 8.0))
    assert server.error is None
    assert out.complete and out.end_reason == "END"
    raw = pd.read_csv(out.path)
    meta = json.loads(meta_path(out.path).read_text())
    assert list(raw.columns) == list(RAW_COLUMNS)
    assert (raw["tick"].to_numpy() == np.arange(4000)).all()      # 8 s at 500 Hz, none lost
    assert (raw["mode"] == P.MODE_DROP).all() and (raw["pwm1"] == 0).all() and (raw["pwm2"] == 0).all()
    assert meta["frames_received"] == meta["rows"] == 4000
    assert meta["frames_lost"] == 0 and meta["frames_rejected"] == 0 and meta["complete"] is True
    assert meta["rig_id"] == "VRIG-01" and meta["firmware"] == "0.3.1" and meta["rate_hz"] == 500
    assert meta["calibration"]["source"] == "build"                # an erased EEPROM: the build's
    assert meta["source"]["kind"] == "virtual_rig"
    assert '"friction"' not in meta_path(out.path).read_text()    # the hidden truth stays hidden
    assert [e["event"] for e in meta["events"]] == ["RELEASED", "END"]
    assert not list(tmp_path.glob(".*partial*"))


def test_ingest_drop_rests_in_the_friction_dead_band(tmp_path):
    out, _ = _capture(tmp_path, Request("drop", 20.0))
    processed = ingest(out.path, tmp_path / "proc" / "drop.csv")
    series = recording.read(processed).frame()
    meta = json.loads(meta_path(processed).read_text())
    truth = spec_of(params_from_dict(PARAMS)).truth
    q = meta["calibration"]["rad_per_count"]
    assert list(series.columns[:5]) == ["t_s", "theta_rad", "v_alpha_V", "v_beta_V", "omega_rad_s"]
    assert np.allclose(np.diff(series["t_s"]), 1 / 500)
    # held at 90 deg (+- the operator's 0.5 deg jitter, 4 sigma) before release
    assert abs(series["theta_rad"].iloc[0] - math.pi / 2) < math.radians(2.0) + q
    # at rest inside |sin(theta - pi)| <= Cc / G of the true rig (docs/model.md section 3), one ADC step wide
    end = series["theta_rad"].to_numpy()[-500:]
    assert np.all(np.abs(np.sin(end - math.pi)) <= truth.friction.Cc / truth.plant.G + q)
    assert meta["released"] is True and 0.9 < meta["t_release"] < 1.1   # operator lets go at 1 s
    assert meta["source_sha256"] and meta["source"]["kind"] == "virtual_rig"


def test_ingest_step_and_trial(tmp_path):
    out, _ = _capture(tmp_path, Request("step", 10.0, motor=1, volts=-4.0, pre_s=0.5), "step.csv")
    processed = ingest(out.path, tmp_path / "p" / "step.csv")
    series = recording.read(processed).frame()
    assert json.loads(meta_path(processed).read_text())["wheel"] == 1
    assert np.all(series["v_beta_V"] == 0) and np.array_equal(series["voltage_V"], series["v_alpha_V"])
    # -4 V is -85 PWM counts: 12 * -85 / 255 V
    assert np.allclose(series["v_alpha_V"][series["t_s"] >= 0.5], 12 * -85 / 255)
    assert series["omega_rad_s"].iloc[-1] < -50          # the wheel spins backwards, sign from the command
    out, _ = _capture(tmp_path, Request("trial", 4.0, law="pd", gains=(15.0, 15.0), hold_deg=4.0), "tr.csv")
    assert out.complete
    series = recording.read(ingest(out.path, tmp_path / "p" / "trial.csv")).frame()
    assert series["t_s"].iloc[0] == 0 and len(series) == 2000
    assert abs(series["theta_rad"].iloc[-1]) < abs(series["theta_rad"].iloc[0])


def test_refused_command_writes_nothing(tmp_path):
    with pytest.raises(UserError, match="LIMIT"):
        _capture(tmp_path, Request("step", 5.0, volts=13.0))
    assert not list(tmp_path.iterdir())


def test_raw_files_are_never_overwritten(tmp_path):
    out, _ = _capture(tmp_path, Request("drop", 1.0))
    before = out.path.read_bytes()
    with pytest.raises(UserError, match="never overwritten"):
        _capture(tmp_path, Request("drop", 1.0))
    assert out.path.read_bytes() == before


def test_disconnect_keeps_every_good_frame_and_marks_incomplete(tmp_path):
    with open_rig("sim", params_from_dict(PARAMS), speed=4) as (ser, source, server):
        link = RigLink(ser)
        hello = link.handshake()
        threading.Timer(1.0, server.close).start()      # the rig goes away mid-capture
        out = capture(link, hello, Request("drop", 20.0), tmp_path / "cut.csv", source, progress=False,
                      say=lambda m: None)
    meta = json.loads(meta_path(out.path).read_text())
    raw = pd.read_csv(out.path)
    assert not out.complete and out.end_reason == "disconnected" and meta["complete"] is False
    assert len(raw) == meta["rows"] > 100
    assert (raw["tick"].to_numpy() == np.arange(len(raw))).all()


def test_watchdog_when_the_host_falls_silent(tmp_path):
    with open_rig("sim", params_from_dict(PARAMS), speed=1) as (ser, source, server):
        link = RigLink(ser)
        link.handshake()
        link.reset_counts()
        assert link.command(P.STEP, P.pack_step(2, 3.0, 0, 5000)) == P.ACK_OK
        time.sleep(0.8)                                  # silence longer than watchdog_ms = 500
        events = []
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            buf = ser.read(4096)
            events += [P.Event.unpack(f.payload).code for f in link.decoder.feed(buf) if f.msg_type == P.EVENT]
    assert P.EV_WATCHDOG in events


@pytest.mark.slow   # a real process: signals and a served pty need one
def test_crash_leaves_a_recoverable_partial_file(tmp_path):
    """kill -9 of a real capture process, then `rwp capture recover`."""
    out = tmp_path / "raw" / "crash.csv"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "pipeline", "capture", "drop", "--port", "sim", "--speed", "max",
           "--duration", "60", "--out", str(out), "--no-progress", "--params", str(ROOT / "params.yaml")]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    partial = out.with_name(f".{out.name}.partial")
    t_end = time.monotonic() + 60
    while time.monotonic() < t_end and (not partial.exists() or partial.stat().st_size < 20000):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert partial.exists() and not out.exists()
    with open(partial, "a") as fh:
        fh.write("17,12")                               # a half-written row, as a crash can leave
    done = recover(tmp_path / "raw")
    assert done == [out]
    raw = pd.read_csv(out)
    meta = json.loads(meta_path(out).read_text())
    assert meta["complete"] is False and meta["recovered"] is True and meta["rows"] == len(raw) > 500
    assert (raw["tick"].to_numpy() == np.arange(len(raw))).all() and raw.notna().all().all()
    assert meta["rig_id"] == "VRIG-01"                  # provenance survived from the partial sidecar


def test_writer_finish_incomplete_counts(tmp_path):
    w = RawWriter(tmp_path / "x.csv", {"kind": "drop"})
    w.write_rows([(0, 0, 600, 0, 0, 0, 1, 4, 0.0)], {})
    path = w.finish(False, {"end_reason": "interrupted"})
    meta = json.loads(meta_path(path).read_text())
    assert meta["rows"] == 1 and meta["complete"] is False and meta["end_reason"] == "interrupted"


def test_ingest_errors_name_the_file(tmp_path):
    (tmp_path / "a.csv").write_text("seq,tick\n1,2\n")
    with pytest.raises(UserError, match="a.meta.json: missing"):
        ingest(tmp_path / "a.csv")
    (tmp_path / "a.meta.json").write_text("{}")
    with pytest.raises(UserError, match="a.meta.json: missing field 'kind'"):
        ingest(tmp_path / "a.csv")
    (tmp_path / "a.meta.json").write_text(json.dumps(
        {"kind": "drop", "rate_hz": 500, "calibration": {"adc_bits": 10, "rad_per_count": 0.006,
                                                         "upright_counts": 512}, "limits": {"v_max": 12}}))
    with pytest.raises(UserError, match="a.csv: missing column 'adc'"):
        ingest(tmp_path / "a.csv")


def test_cli_capture_and_ingest_from_params(tmp_path):
    """The dvc stages' commands: seeded virtual captures are repeatable."""
    outs = []
    for i in range(2):
        raw = tmp_path / f"r{i}" / "drop.csv"
        r = inprocess.rwp("capture", "drop", "--from-params", "--duration", "3", "--out", raw, "--no-progress",
                          "--out-root", tmp_path / f"r{i}", "--params", ROOT / "params.yaml", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        proc = tmp_path / f"p{i}" / "drop.csv"
        r = inprocess.rwp("ingest", raw, "--out", proc, cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        outs.append(proc.read_bytes())
    assert outs[0] == outs[1]
    bad = inprocess.rwp("ingest", tmp_path / "nope.csv", cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "nope.csv: no such raw recording" in bad.stderr


def _partial_grows(partial: Path, min_bytes: int, timeout_s: float = 60) -> None:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end and (not partial.exists() or partial.stat().st_size < min_bytes):
        time.sleep(0.05)


@pytest.mark.slow   # a real process: signals and a served pty need one
@pytest.mark.parametrize("sig, code, reason", [(signal.SIGINT, 130, "interrupted"),
                                               (signal.SIGTERM, 143, "terminated")])
def test_ctrl_c_and_sigterm_finalise_as_incomplete(tmp_path, sig, code, reason):
    out = tmp_path / "int.csv"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "pipeline", "capture", "drop", "--port", "sim", "--speed", "max",
           "--duration", "60", "--out", str(out), "--no-progress", "--params", str(ROOT / "params.yaml")]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            preexec_fn=sigint_as_default)
    _partial_grows(out.with_name(f".{out.name}.partial"), 20000)
    proc.send_signal(sig)
    stdout, _ = proc.communicate(timeout=30)
    meta = json.loads(meta_path(out).read_text())
    assert proc.returncode == code and f"INCOMPLETE ({reason})" in stdout
    assert meta["complete"] is False and meta["end_reason"] == reason
    assert len(pd.read_csv(out)) == meta["rows"] == meta["frames_received"] > 500
    assert not list(tmp_path.glob(".*partial*"))


@pytest.mark.slow   # a real process: signals and a served port need one
@pytest.mark.parametrize("transport, prefix", [("socket", "socket://127.0.0.1:"), ("pty", "/dev/pts/")])
def test_rig_sim_command_serves_a_port(tmp_path, transport, prefix):
    from pipeline.rig.link import open_serial

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "pipeline", "rig", "sim", "--print-port", "--speed", "max", "--seed", "3",
           "--for", "60", "--transport", transport, "--params", str(ROOT / "params.yaml")]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        port = proc.stdout.readline().strip()
        assert port.startswith(prefix)

        with open_serial(port, 115200, 0.05) as ser:
            link = RigLink(ser)
            hello = link.handshake()
            assert hello.rig_id == "VRIG-01" and hello.protocol == P.PROTOCOL_VERSION == 3
            out = capture(link, hello, Request("step", 2.0, pre_s=0.2), tmp_path / "s.csv",
                          {"kind": "virtual_rig", "port": port}, progress=False, say=lambda m: None)
        assert out.complete and out.received == 1000 and out.lost == 0
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=20)
    assert proc.returncode == 0


def test_trial_that_falls_ends_with_angle_limit(tmp_path):
    # One wheel gives at most 0.071 N m at 12 V; gravity at 28.5 deg is G sin(28.5 deg) = 0.094 N m
    # (docs/model.md section 4): the rod must fall past the 30 deg limit and the rig must stop it.
    # Held at 28.5 deg the ADC reads 28.5 or 29.5 deg (1.05 deg steps): inside the 30 deg window.
    req = Request("trial", 10.0, law="smc", allocation="wheel1", gains=(10.0, 2.0, 0.1),
                  window_deg=30.0, hold_deg=28.5, jitter_deg=0.0)
    out, _ = _capture(tmp_path, req, "fall.csv")
    raw = pd.read_csv(out.path)
    assert not out.complete and out.end_reason == "ANGLE_LIMIT"
    assert [e["event"] for e in out.events] == ["TRIAL_STARTED", "ANGLE_LIMIT"]
    trial = raw[raw["mode"] == P.MODE_TRIAL]
    assert len(trial) > 0 and (trial["pwm2"] == 0).all() and (trial["pwm1"] != 0).any()


def test_trial_never_held_still_gives_up_in_rig_time(tmp_path):
    # Held at 29 deg the noisy ADC flickers between 28.5 and 29.5 deg: outside a 29.2 deg window
    # half the time, so the still timer keeps restarting and the trial never starts.
    req = Request("trial", 5.0, law="smc", gains=(10.0, 2.0, 0.1), window_deg=29.2, hold_deg=29.0,
                  jitter_deg=0.0, arm_timeout_s=2.0)
    out, _ = _capture(tmp_path, req, "never.csv")
    assert not out.complete and out.end_reason == "not_started"
    assert out.received == pytest.approx(2.0 * 500, abs=2)


def test_pipeline_stage_on_hardware_reuses_a_recording(tmp_path):
    from pipeline.cli import main

    src = tmp_path / "raw" / "drop" / "20260101T000000Z_RWP-01.csv"
    src.parent.mkdir(parents=True)
    src.write_text(",".join(RAW_COLUMNS) + "\n0,0,600,0,0,0,1,4,0.0\n")
    meta_path(src).write_text(json.dumps({"kind": "drop"}))
    out = tmp_path / "stage" / "drop.csv"
    rc = main(["capture", "drop", "--from-params", "--params", str(ROOT / "params.yaml"),
               "--set", "rig.port=/dev/ttyRWP-nonexistent", "--set", f"rig.drop.file={src}",
               "--out", str(out)])
    assert rc == 0 and out.read_bytes() == src.read_bytes()
    assert meta_path(out).read_bytes() == meta_path(src).read_bytes()


# ---- how a capture ends when something other than the rig's END stops it

class _Waiting:
    """A live readout that always has the line (what an operator's terminal shows while arming)."""

    waiting = True

    def on_telemetry(self, t): pass

    def on_event(self, code): pass

    def stop(self): pass


def test_never_armed_gives_up_in_rig_time_with_a_live_readout(tmp_path):
    req = Request("trial", 5.0, law="smc", gains=(10.0, 2.0, 0.1), window_deg=29.2, hold_deg=29.0,
                  jitter_deg=0.0, arm_timeout_s=2.0)
    with open_rig("sim", params_from_dict(PARAMS), speed=0) as (ser, source, server):
        link = RigLink(ser)
        out = capture(link, link.handshake(), req, tmp_path / "never.csv", source, progress=False,
                      say=lambda m: None, live=_Waiting())
    assert not out.complete and out.end_reason == "not_started" and "never held still" in out.problem
    assert out.received == pytest.approx(2.0 * 500, abs=2)     # the arm timeout, in frames at 500 Hz


@pytest.mark.slow   # real time: a capture at a quarter of the rig's pace (4 s of waiting)
def test_the_wall_clock_limit_follows_the_rigs_pace(tmp_path):
    """At a quarter of real time a 1 s drop takes 4 s of wall time: not a timeout of 1 + 0.5 s."""
    with open_rig("sim", params_from_dict(PARAMS), speed=0.25) as (ser, source, server):
        link = RigLink(ser)
        out = capture(link, link.handshake(), Request("drop", 1.0), tmp_path / "slow.csv", source,
                      progress=False, say=lambda m: None, timeout_margin_s=0.5, pace=0.25)
    assert out.complete and out.end_reason == "END" and out.received == 500


def test_sigterm_stops_the_rig_at_once_and_keeps_the_rows(tmp_path, monkeypatch):
    from pipeline.errors import Terminated

    real = RigLink.poll
    seen = []

    def poll(self):
        for r in real(self):
            seen.append(r)
            if len(seen) == 400:
                raise Terminated()
            yield r

    monkeypatch.setattr(RigLink, "poll", poll)
    with open_rig("sim", params_from_dict(PARAMS), speed=1.0) as (ser, source, server):
        link = RigLink(ser)
        out = capture(link, link.handshake(), Request("drop", 10.0), tmp_path / "term.csv", source,
                      progress=False, say=lambda m: None, pace=1.0, rig_error=lambda: server.error)
        t_end = time.monotonic() + 0.25       # half the rig's 500 ms watchdog: only STOP idles it this soon
        while server.rig.fw.mode != P.MODE_IDLE and time.monotonic() < t_end:
            time.sleep(0.01)
        assert server.rig.fw.mode == P.MODE_IDLE, "STOP was sent: the rig did not wait for its watchdog"
    meta = json.loads(meta_path(out.path).read_text())
    assert out.end_reason == "terminated" and isinstance(out.interrupt, Terminated)
    assert meta["end_reason"] == "terminated" and meta["complete"] is False
    assert meta["rows"] == len(pd.read_csv(out.path)) > 100


def _dying_engine(monkeypatch, after_ticks: int, in_mode: bool = False) -> None:
    """The Python engine raises after ``after_ticks`` ticks, or ``in_mode``: ticks into a mode (counted
    from the command on, so a host slowed by a loaded machine before it starts the mode does not see
    the engine die first)."""
    from pipeline.rig import protocol as P
    from pipeline.vrig import bench

    real = bench.PythonEngine.exchange
    ticks = [0]

    def exchange(self, *a, **kw):
        ticks[0] += not in_mode or self.fw.mode != P.MODE_IDLE
        if ticks[0] > after_ticks:
            raise RuntimeError("rwp_sim stopped")
        return real(self, *a, **kw)

    monkeypatch.setattr(bench.PythonEngine, "exchange", exchange)


def test_a_dying_engine_ends_the_capture_at_once_as_rig_died(tmp_path, monkeypatch):
    _dying_engine(monkeypatch, 1500, in_mode=True)
    t0 = time.monotonic()
    with open_rig("sim", params_from_dict(PARAMS), speed=0) as (ser, source, server):
        link = RigLink(ser)
        out = capture(link, link.handshake(), Request("drop", 20.0), tmp_path / "dead.csv", source,
                      progress=False, say=lambda m: None, pace=0, rig_error=lambda: server.error)
    assert out.end_reason == "rig_died" and "rwp_sim stopped" in out.problem
    assert time.monotonic() - t0 < 5.0           # not the silence limit (10 s), let alone 20 s + margin
    meta = json.loads(meta_path(out.path).read_text())
    assert meta["end_reason"] == "rig_died" and 0 < meta["rows"] == len(pd.read_csv(out.path))


def test_cli_capture_on_a_dying_engine_exits_1_with_one_line(tmp_path, monkeypatch):
    _dying_engine(monkeypatch, 1500, in_mode=True)
    res = inprocess.rwp("capture", "drop", "--port", "sim", "--speed", "max", "--duration", "20", "--yes",
                        "--no-progress", "--out", tmp_path / "d.csv", "--params", ROOT / "params.yaml")
    assert res.returncode == 1 and "Traceback" not in res.stderr
    assert res.stderr.splitlines()[-1] == ("rwp: the rig stopped working mid-capture (rwp_sim stopped); "
                                           "the recording is kept, marked incomplete")
    assert "INCOMPLETE (rig_died)" in res.stdout


def test_an_unknown_firmware_version_is_warned_and_marked(tmp_path):
    import dataclasses

    said = []
    with open_rig("sim", params_from_dict(PARAMS), speed=0) as (ser, source, server):
        link = RigLink(ser)
        hello = dataclasses.replace(link.handshake(), fw_major=P.FIRMWARE_VERSION[0] + 9)
        out = capture(link, hello, Request("drop", 0.5), tmp_path / "fw.csv", source, progress=False,
                      say=said.append)
    warn = [m for m in said if m.startswith("warning:") and "firmware" in m]
    assert len(warn) == 1 and "flash firmware/build/rwp.hex" in warn[0]
    assert json.loads(meta_path(out.path).read_text())["firmware_warning"] == warn[0][len("warning: "):]


def test_a_full_disk_mid_capture_stops_the_rig_and_keeps_the_rows(tmp_path, monkeypatch):
    import errno

    real = RawWriter.write_rows
    calls = [0]

    def write_rows(self, rows, counts):
        calls[0] += 1
        if calls[0] == 50:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(self, rows, counts)

    monkeypatch.setattr(RawWriter, "write_rows", write_rows)
    with open_rig("sim", params_from_dict(PARAMS), speed=1.0) as (ser, source, server):
        link = RigLink(ser)
        out = capture(link, link.handshake(), Request("drop", 10.0), tmp_path / "full.csv", source,
                      progress=False, say=lambda m: None)
        t_end = time.monotonic() + 0.25
        while server.rig.fw.mode != P.MODE_IDLE and time.monotonic() < t_end:
            time.sleep(0.01)
        assert server.rig.fw.mode == P.MODE_IDLE
    assert out.end_reason == "disk_full" and "the disk is full" in out.problem and "rows kept" in out.problem
    assert json.loads(meta_path(out.path).read_text())["rows"] == len(pd.read_csv(out.path)) > 0


def test_a_full_disk_when_finalising_keeps_a_recoverable_partial_pair(tmp_path, monkeypatch):
    import errno

    from pipeline.rig import rawfile

    real = rawfile.write_json

    def write_json(path, obj, **kwargs):
        if Path(path).name.endswith(".meta.json") and not Path(path).name.startswith("."):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(path, obj, **kwargs)

    monkeypatch.setattr(rawfile, "write_json", write_json)
    out, _ = _capture(tmp_path, Request("drop", 1.0), "fin.csv")
    assert "the disk is full" in out.problem and f"rwp capture recover {tmp_path}" in out.problem
    monkeypatch.setattr(rawfile, "write_json", real)
    assert recover(tmp_path) == [out.path]
    assert json.loads(meta_path(out.path).read_text())["rows"] == len(pd.read_csv(out.path)) == 500


@pytest.mark.parametrize("cut, first_kept", [(30, 0), (len(",".join(RAW_COLUMNS)) + 6, 1)])
def test_recover_keeps_every_whole_row_when_the_header_was_lost(tmp_path, cut, first_kept):
    """The file's first bytes lost (into the header, or into the first row): every whole row stays."""
    src, _ = _capture(tmp_path, Request("drop", 1.0), "src.csv")
    partial = tmp_path / "lost" / ".h.csv.partial"
    partial.parent.mkdir()
    partial.write_bytes(src.path.read_bytes()[cut:] + b"12,34")   # and the last row cut by the crash
    (tmp_path / "lost" / ".h.csv.partial.json").write_text(meta_path(src.path).read_text())
    (csv,) = recover(tmp_path / "lost")
    got, want = pd.read_csv(csv), pd.read_csv(src.path)
    assert got.equals(want.iloc[first_kept:].reset_index(drop=True))
    rec = json.loads(meta_path(csv).read_text())["recovery"]
    assert rec["header_restored"] is True and rec["lines_dropped"] == 0


def test_a_lost_sidecar_is_recovered_as_flagged_and_ingest_says_what_to_do(tmp_path):
    src, _ = _capture(tmp_path, Request("drop", 1.0), "src.csv")
    partial = tmp_path / "lost" / ".s.csv.partial"
    partial.parent.mkdir()
    partial.write_bytes(src.path.read_bytes())
    (csv,) = recover(tmp_path / "lost")
    meta = json.loads(meta_path(csv).read_text())
    assert meta["sidecar_lost"] is True and meta["kind"] == "drop" and meta["rows"] == 500
    res = inprocess.rwp("ingest", csv, "--out", tmp_path / "p.csv")
    line = res.stderr.strip().splitlines()[-1]
    assert res.returncode == 2 and "sidecar was lost in a crash" in line and "copy 'rate_hz'" in line


@pytest.mark.parametrize("transport", ["socket", "pty"])
def test_a_dying_engine_hangs_up_its_port_for_a_host_in_another_process(monkeypatch, transport):
    """A host that cannot see the bench's error (another process) sees a disconnect at once."""
    from pipeline.rig.link import open_serial
    from pipeline.vrig.bench import BenchServer, PythonEngine

    _dying_engine(monkeypatch, 200)
    with BenchServer(PythonEngine(spec_of(params_from_dict(PARAMS))), speed=1.0, transport=transport) as server:
        with open_serial(server.path, 250000, 0.05) as ser:
            link = RigLink(ser)
            t0 = time.monotonic()
            with pytest.raises(Exception) as err:      # pyserial's error for a hung-up terminal
                while time.monotonic() - t0 < 5:
                    list(link.poll())
            assert time.monotonic() - t0 < 2.0 and "LinkClosed" in type(err.value).__name__
        assert isinstance(server.error, RuntimeError)


def test_rig_sim_says_in_one_line_that_its_engine_stopped(monkeypatch):
    _dying_engine(monkeypatch, 200)
    res = inprocess.rwp("rig", "sim", "--speed", "1", "--for", "5", "--params", ROOT / "params.yaml")
    assert res.returncode == 1 and "Traceback" not in res.stderr
    assert "the virtual rig's engine stopped (RuntimeError('rwp_sim stopped'))" in res.stderr.splitlines()[-1]


def test_a_request_without_its_options_is_the_schemas_capture():
    # the defaults are read from the schema, never written again (a drifted literal fails here)
    from pipeline.model.params import Params

    p = Params()
    step, trial, drop = Request("step", 1.0), Request("trial", 1.0), Request("drop", 1.0)
    assert (step.motor, step.volts, step.pre_s) == (p.rig.step.motor, p.rig.step.volts, p.rig.step.pre_s)
    assert (trial.law, trial.window_deg, trial.allocation, trial.weight, trial.estimator, trial.lp_a) == (
        p.rig.trial.controller, p.rig.trial.window_deg, p.control.allocation, p.control.weight,
        p.control.estimator, p.control.fd_lowpass_a)
    op = p.virtual_rig.operator
    assert (drop.hold_deg, drop.jitter_deg, drop.release_ms) == (p.rig.drop.hold_deg, op.jitter_deg, op.release_ms)
