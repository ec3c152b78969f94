"""The operator's tools on the virtual rig: calibration into the rig's EEPROM, the rig check, the readout.

Named for pipeline/stages/operator.py (the commands); it also covers the rig modules they run:
pipeline/rig/calibrate.py, check.py, readout.py and liveplot.py.
"""

from __future__ import annotations

import copy
import io
import json
import math

import numpy as np
import pytest

from pipeline.errors import UserError
from pipeline.model.params import params_from_dict
from pipeline.rig import calibrate as C
from pipeline.rig import check as K
from pipeline.rig import protocol as P
from pipeline.rig.capture import Request, capture
from pipeline.stages.rig_port import open_rig
from pipeline.rig.link import RigLink
from pipeline.rig.rawfile import meta_path
from pipeline.rig.readout import Readout, Stillness, readout_text

from tests.conftest import params_data
from tests.paths import ROOT
PARAMS = params_data()
OFFSET = 7.3   # counts between the pot's true upright and the build's default (params sensor.upright_counts)


def _offset_rig(offset: float = OFFSET) -> dict:
    data = copy.deepcopy(PARAMS)
    data["virtual_rig"]["truth"]["sensor"]["upright_counts"] = PARAMS["sensor"]["upright_counts"] + offset
    return data


def _quiet(_msg: str) -> None:
    pass


# --------------------------------------------------------------------------- calibration

def test_code_centre_finds_a_dithered_input_to_a_fraction_of_a_count():
    rng = np.random.default_rng(3)
    x = 689.967
    codes = np.floor(x + 0.5 + 0.2 * rng.standard_normal(1000)).astype(int)
    c = C.code_centre(codes)
    # 1000 readings of 0.2-count noise: the centre to a few hundredths (3 stderr), noise recovered.
    assert abs(c.counts - x) < 3 * c.stderr < 0.1
    assert c.noise_counts == pytest.approx(0.2, rel=0.2)
    # Without noise one code is all there is: its centre, known to the uniform +-0.5.
    flat = C.code_centre([690] * 50)
    assert flat.counts == 690 and flat.stderr == pytest.approx(1 / math.sqrt(12))


def test_level_on_the_wrong_side_is_refused_as_a_reversed_pot():
    rpc = 2 * math.pi * 3 / 1024
    half, quarter = math.pi / rpc, math.pi / 2 / rpc
    hang = C.Centre(512 + half, 0.02, 0.2, 1000)
    ok = C.solve(hang, C.Centre(512 + quarter, 0.02, 0.2, 1000), rpc)
    assert ok.upright_counts == pytest.approx(512) and ok.side == 1
    assert ok.counts_per_turn_measured == pytest.approx(2 * math.pi / rpc)
    with pytest.raises(UserError, match="backwards"):
        C.solve(hang, C.Centre(512 - quarter, 0.02, 0.2, 1000), rpc)
    with pytest.raises(UserError, match="scale"):      # a 5-turn pot taken for a 3-turn one
        C.solve(hang, C.Centre(512 + quarter * 3 / 5, 0.02, 0.2, 1000), rpc)


def test_calibration_stored_in_the_rig_reaches_the_handshake_and_every_sidecar(tmp_path):
    """A pot 7.3 counts off the build's default: calibrated within a quarter count, kept by the rig."""
    data = _offset_rig()
    truth_up = data["virtual_rig"]["truth"]["sensor"]["upright_counts"]
    with open_rig("sim", params_from_dict(data), speed=0) as (ser, source, server):
        link = RigLink(ser)
        hello = link.handshake()
        assert hello.cal_source == P.CAL_BUILD and hello.upright_counts == PARAMS["sensor"]["upright_counts"]
        # the rod swung down from horizontal first: friction leaves it resting off true hanging
        assert link.command(P.SIM_OPERATOR, P.pack_sim_operator(90.0, 0.0, 0)) == P.ACK_OK
        assert link.command(P.SIM_FREE, bytes((0,))) == P.ACK_OK          # let go
        cal = C.calibrate(link, hello, virtual=True, say=_quiet)
        # The quarter count: the swing's centre is good to about 0.1 count (its turning points'
        # quantisation), where the build's default is 7.3 counts (7.7 deg) off and the rest
        # code, held by Coulomb friction (up to Cc/G = 2.3 counts here), is off by more than half;
        # 4 of the calibration's own stated standard errors where those are larger (which swing is
        # measured follows the host's wall-clock waits, so the result varies from run to run)
        assert abs(cal.upright_counts - truth_up) < max(0.25, 4 * cal.upright_stderr)
        assert cal.rest is not None and abs(cal.rest.counts - cal.hanging.counts) > 0.5
        stored = C.store(link, cal)
        assert stored.cal_source == P.CAL_EEPROM
        assert stored.upright_counts == pytest.approx(cal.upright_counts, abs=1e-4)   # float32
        server.reset()                                 # the EEPROM outlives a reset
        again = link.handshake()
        assert (again.cal_source, again.upright_counts) == (P.CAL_EEPROM, stored.upright_counts)
        out = capture(link, again, Request("drop", 2.0), tmp_path / "drop.csv", source, progress=False,
                      say=_quiet)
        assert out.complete
        meta = json.loads(meta_path(out.path).read_text())
        assert meta["calibration"]["source"] == "eeprom"
        assert meta["calibration"]["upright_counts"] == stored.upright_counts
        erased = C.clear(link)
        assert (erased.cal_source, erased.upright_counts) == (P.CAL_BUILD, PARAMS["sensor"]["upright_counts"])


def test_calibration_refused_while_a_mode_runs_and_for_impossible_values():
    from pipeline.model.params import Params
    from pipeline.vrig.python_firmware import RigConfig, VirtualFirmware

    out: list[bytes] = []
    fw = VirtualFirmware(RigConfig(), Params(), lambda b, d: out.append(b))

    def status(msg_type: int, payload: bytes, seq: int) -> int:
        out.clear()
        fw.on_bytes(P.encode(msg_type, seq, payload), 0)
        acks = [f for b in out for f in P.Decoder().feed(b) if f.msg_type == P.ACK]
        return P.Ack.unpack(acks[-1].payload).status

    assert status(P.CAL_SET, P.pack_cal_set(math.nan, 512.0), 1) == P.ACK_BAD_VALUE
    assert status(P.CAL_SET, P.pack_cal_set(0.0184, 1024.0), 2) == P.ACK_BAD_VALUE   # above the 10-bit ADC
    assert status(P.CAL_SET, P.pack_cal_set(-0.0184, 512.0), 3) == P.ACK_BAD_VALUE
    assert status(P.DROP, P.pack_drop(1000), 4) == P.ACK_OK
    assert status(P.CAL_SET, P.pack_cal_set(0.0184, 500.0), 5) == P.ACK_BUSY
    assert fw.cal[0] == P.CAL_BUILD and bytes(fw.eeprom[:3]) != b"RWC"                # nothing written


@pytest.mark.slow
def test_the_drop_fit_after_calibration_recovers_the_truth(tmp_path):
    """The next drop after calibrating an offset pot is ingested with the rig's calibration and fits."""
    from pipeline.model.params import params_from_dict
    from tests.virtual_rig import fit_captured_drop

    data = _offset_rig()
    with open_rig("sim", params_from_dict(data), speed=0) as (ser, source, _):
        link = RigLink(ser)
        hello = C.store(link, C.calibrate(link, link.handshake(), virtual=True, say=_quiet))
        out = capture(link, hello, Request("drop", 20.0), tmp_path / "drop.csv", source, progress=False,
                      say=_quiet)
    fit, truth = fit_captured_drop(out.path, data, tmp_path)
    # The tolerances of test_rig_identify's uncalibrated-but-matching rig: calibration restores them.
    assert fit["Cv"] == pytest.approx(truth.friction.Cv, rel=0.05)
    assert fit["Cc"] == pytest.approx(truth.friction.Cc, rel=0.02)


# --------------------------------------------------------------------------- rig check

def _check(faults: dict, link_s: float = 2.0) -> dict[str, K.Item]:
    data = copy.deepcopy(PARAMS)
    data["virtual_rig"]["faults"] = {**(data["virtual_rig"].get("faults") or {}), **faults}
    noise = data["sensor"]["noise_counts"]
    with open_rig("sim", params_from_dict(data), speed=0) as (ser, _source, _server):
        items = K.run_check(RigLink(ser), noise_counts=noise, virtual=True, say=_quiet, link_s=link_s)
    return {i.name: i for i in items}


def _failed(items: dict[str, K.Item]) -> set[str]:
    return {n for n, i in items.items() if not i.ok}


def test_healthy_virtual_rig_passes_every_item():
    items = _check({})
    assert not _failed(items), [i.line() for i in items.values()]
    assert set(items) == {"firmware", "protocol", "link", "adc noise", "motor 1 direction", "motor 1 relay",
                          "motor 2 direction", "motor 2 relay"}


def test_old_firmware_and_protocol_are_named():
    assert _failed(_check({"firmware": "0.2.0"})) == {"firmware"}
    items = _check({"protocol": 2})
    assert {"protocol", "link", "motor 1 relay"} <= _failed(items) and items["firmware"].ok
    assert items["link"].value == "not run"


# Each fault alone fails exactly the items it should (and no other).
FAULTS = [
    ({"motor1_reversed": True}, {"motor 1 direction"}),
    ({"motor2_reversed": True}, {"motor 2 direction"}),
    ({"relay1_stuck": True}, {"motor 1 relay"}),
    ({"relay2_stuck": True}, {"motor 2 relay"}),
    ({"pot_reversed": True}, {"motor 1 direction", "motor 2 direction"}),
    ({"adc_noise_counts": 2.0}, {"adc noise", "motor 1 direction", "motor 1 relay", "motor 2 direction",
                                 "motor 2 relay"}),   # not run: a swing of a few counts is lost in it
    ({"link_loss": 0.01}, {"link"}),
    ({"link_corrupt": 0.01}, {"link"}),
]


@pytest.mark.slow
@pytest.mark.parametrize("faults,expect", FAULTS, ids=[next(iter(f)) for f, _ in FAULTS])
def test_each_injected_fault_is_caught_by_the_check(faults, expect):
    assert _failed(_check(faults)) == expect


def test_wiring_faults_are_caught_together():
    """Independent faults on one rig (the default tier's version of the per-fault test)."""
    failed = _check({"motor1_reversed": True, "relay2_stuck": True, "link_loss": 0.01})
    assert _failed(failed) == {"motor 1 direction", "motor 2 relay", "link"}
    assert "backwards" in failed["motor 1 direction"].hint and "relay" in failed["motor 2 relay"].hint


def test_unknown_fault_is_a_one_line_error():
    from pipeline.vrig.bench import spec_of

    data = copy.deepcopy(PARAMS)
    data["virtual_rig"]["faults"] = {"motor3_reversed": True}
    with pytest.raises(UserError, match="virtual_rig.faults.motor3_reversed"):
        spec_of(params_from_dict(data))


# --------------------------------------------------------------------------- readout

@pytest.mark.parametrize("state,kw,words", [
    ("enter", {}, "waiting for: Enter"),
    ("release", {}, "waiting for: the release (let go of the rod)"),
    ("window", {"window_deg": 10.0}, "waiting for: the rod still inside +-10 deg"),
    ("hang", {}, "waiting for: the rod hanging still"),
    ("hold", {"target_deg": 90.0}, "waiting for: the rod held still at +90 deg"),
    ("step", {}, "waiting for: the step to finish"),
])
def test_readout_line_for_each_wait_state(state, kw, words):
    text = readout_text(math.radians(3.25), 0.2, 0.5, state, **kw)
    assert text.startswith("angle   +3.2 deg  still 0.2/0.5 s  ") and words in text
    assert "(outside)" not in text
    assert "  still  " in readout_text(0.0, 0.5, 0.5, state, **kw)
    assert "  moving  " in readout_text(0.0, 0.0, 0.5, state, **kw)


def test_readout_names_the_hold_angle_while_waiting_for_enter():
    assert readout_text(math.radians(88.0), 0.0, 0.5, "enter", target_deg=90.0).endswith(
        "waiting for: Enter (the rod held still at +90 deg)")


def test_readout_says_when_the_rod_is_outside_the_start_window_and_wraps_hanging():
    assert readout_text(math.radians(12.0), 0.0, 0.5, "window", window_deg=10.0).endswith("(outside)")
    assert readout_text(math.radians(-181.0), 0.5, 0.5, "hang").startswith("angle +179.0 deg")


def test_stillness_follows_the_firmware_rule():
    st = Stillness(500)                       # RIG_STILL_MS 500 at 500 Hz: 250 periods within 1 count
    for _ in range(250):
        st.push(600)
    assert not st.still
    st.push(601)
    assert st.still
    st.push(602)                              # two counts from the reference: starts again
    assert not st.still and st.still_s == 0


class Terminal(io.StringIO):
    """A stream that says it is a terminal (the readout draws only on one)."""

    def isatty(self) -> bool:
        return True


def test_readout_is_quiet_without_progress_and_rate_limited():
    buf = Terminal()
    Readout(enabled=False, stream=buf).show("x")
    assert buf.getvalue() == ""
    r = Readout(enabled=True, stream=buf)
    for _ in range(50):                       # 50 updates in far less than 0.1 s: one line drawn
        r.show("angle")
    r.clear()
    assert buf.getvalue().count("angle") == 1 and buf.getvalue().endswith("\r\x1b[2K")


def test_readout_writes_nothing_into_a_stream_that_is_not_a_terminal():
    """A redirected log (a file, a pipe) gets no line rewrites and no ANSI codes, even when asked."""
    log = io.StringIO()
    r = Readout(enabled=True, stream=log)
    r.show("angle", force=True)
    r.clear()
    assert log.getvalue() == "" and not r.enabled and r.last == "angle"


def test_capture_readout_shows_the_armed_wait_then_stops():
    from pipeline.rig.readout import CaptureReadout

    buf = Terminal()
    live = CaptureReadout(Readout(stream=buf), 2 * math.pi * 3 / 1024, 512.0, 500, "trial", window_deg=10.0)
    live.on_telemetry(P.Telemetry(0, 512 + 20, 0, 0, 0, P.MODE_ARMED, 0))   # 20 counts = 21 deg: outside
    assert "inside +-10 deg (outside)" in buf.getvalue()
    live.on_event(P.EV_TRIAL_STARTED)
    n = len(buf.getvalue())
    live.readout._t_last = -math.inf
    live.on_telemetry(P.Telemetry(1, 512, 0, 0, 0, P.MODE_TRIAL, 0))
    assert len(buf.getvalue()) == n and not live.waiting


def test_ports_marks_unos_and_clones():
    from pipeline.stages.operator import UNO_USB_IDS, uno_name

    assert uno_name(0x2341, 0x0043) == "Arduino Uno R3"
    assert "CH340" in uno_name(0x1A86, 0x7523)
    assert uno_name(0x046D, 0xC52B) is None and uno_name(None, None) is None   # a mouse receiver
    assert len(UNO_USB_IDS) == 6


# --------------------------------------------------------------------------- rwp trial --plot

def test_plot_without_a_display_says_so_and_goes_on(monkeypatch):
    from types import SimpleNamespace

    from pipeline.rig.liveplot import live_for_trial
    from pipeline.rig.readout import CaptureReadout

    monkeypatch.setattr("sys.platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    said: list[str] = []
    hello = SimpleNamespace(rad_per_count=0.0184, upright_counts=512.0, rate_hz=500, v_max=12.0)
    req = Request("trial", 1.0, law="smc")
    live = live_for_trial(None, hello, req, progress=False, plot=True, say=said.append)
    assert isinstance(live, CaptureReadout)
    assert said == ["rwp: --plot: no display (DISPLAY is not set); continuing without the live plot"]


def test_live_plot_draws_angle_and_volts_from_telemetry(monkeypatch):
    import types

    import matplotlib

    matplotlib.use("Agg")
    from pipeline.rig import liveplot
    from pipeline.rig.liveplot import LivePlot
    from pipeline.rig.readout import CaptureReadout

    # the redraw throttle reads a clock that advances one 500 Hz period per frame, as on a rig: on a
    # loaded machine a wall clock let every frame's draw outlast the 0.1 s throttle (600 full draws)
    ticks = iter(range(10**6))
    monkeypatch.setattr(liveplot, "time", types.SimpleNamespace(monotonic=lambda: next(ticks) / 500))
    inner = CaptureReadout(Readout(enabled=False), 2 * math.pi * 3 / 1024, 512.0, 500, "trial")
    plot = LivePlot(inner, 500, 12.0)
    for k in range(600):
        plot.on_telemetry(P.Telemetry(k, 512 + (k // 100), 255, -128, 0, P.MODE_TRIAL, 1))
    plot.redraw()
    # 10 s window at 500 Hz holds all 600; the angle is the rig's calibration, volts PWM * 12/255
    assert len(plot.l_th.get_xdata()) == 600
    assert plot.l_th.get_ydata()[-1] == pytest.approx(math.degrees(5 * 2 * math.pi * 3 / 1024))
    assert plot.l_v1.get_ydata()[0] == pytest.approx(12.0) and plot.l_v2.get_ydata()[0] == pytest.approx(-128 * 12 / 255)
    plot.plt.close(plot.fig)


def test_estimator_reads_raw_codes_with_the_calibration_the_rig_reported(tmp_path):
    """Counts with a sidecar are turned into angles with the rig's calibration, not params' copy."""
    from pipeline.estimate.samples import read_csv
    from pipeline.model.params import Params

    csv = tmp_path / "hold.csv"
    csv.write_text("t_s,adc\n0.000,520\n0.002,520\n0.004,521\n")
    rpc = 2 * math.pi * 3 / 1024
    meta_path(csv).write_text(json.dumps({"calibration": {"rad_per_count": rpc, "upright_counts": 519.3}}))
    rec = read_csv(csv, Params(), rate_hz=500)
    assert rec.theta_meas == pytest.approx((np.array([520, 520, 521]) - 519.3) * rpc)
    meta_path(csv).write_text("{not json")
    with pytest.raises(UserError, match="hold.meta.json"):
        read_csv(csv, Params(), rate_hz=500)


@pytest.mark.slow
def test_rig_check_command_exits_non_zero_on_an_injected_fault(capsys):
    """`rwp rig check --set virtual_rig.faults...`: one line per item, exit 1 on the fault."""
    from pipeline.cli import main

    rc = main(["rig", "check", "--port", "sim", "--no-progress", "--params", str(ROOT / "params.yaml"),
               "--set", "virtual_rig.faults.motor2_reversed=true"])
    out = capsys.readouterr().out.splitlines()
    assert rc == 1
    assert sum(line.startswith(("PASS", "FAIL")) for line in out) == 8
    assert out[-1] == "7 of 8 passed; FAILED: motor 2 direction"


def test_faults_need_the_python_engine():
    from pipeline.vrig.simavr_firmware import serve_firmware

    data = copy.deepcopy(PARAMS)
    data["virtual_rig"]["faults"]["relay1_stuck"] = True
    with pytest.raises(UserError, match="Python virtual rig only"):
        serve_firmware(params_from_dict(data))


def test_enter_is_read_from_the_windows_console_without_select(monkeypatch):
    """On Windows ``select`` takes sockets only: the console's key buffer (msvcrt) says Enter."""
    import sys
    import types

    from pipeline.rig import readout

    keys = list("ok\r")
    console = types.SimpleNamespace(kbhit=lambda: bool(keys), getwch=lambda: keys.pop(0))
    monkeypatch.setitem(sys.modules, "msvcrt", console)
    monkeypatch.setattr(readout.os, "name", "nt")

    def no_select(*_):
        raise OSError("select() takes sockets only")                  # as Windows answers for stdin

    monkeypatch.setattr("select.select", no_select)
    assert readout.enter_pressed(sys.stdin) is True and keys == []
    assert readout.enter_pressed(sys.stdin) is False                  # nothing pressed since
