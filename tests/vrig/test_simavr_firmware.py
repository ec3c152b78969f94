"""The compiled firmware (``firmware/build/rwp.elf``) in simavr, driven from outside.

Everything here talks to the real program a user flashes, through its UART,
with the plant in Python (:mod:`pipeline.vrig.simavr_firmware`). Marked
``firmware``: needs ``firmware/install-deps.sh`` (gcc-avr, simavr); the
session fixture runs ``make -C firmware sim``. Simulated time is counted in
milliseconds (one exchange with the simulator each).
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import time

import numpy as np
import pytest

from pipeline.model.params import params_from_dict
from pipeline.control.controller import gains_of
from pipeline.model.params import load_params
from pipeline.model.sensor import quantise
from pipeline.rig import protocol as P
from pipeline.rig.ingest import read_raw
from pipeline.vrig.python_firmware import RigConfig, VirtualFirmware
from pipeline.vrig.simavr_firmware import FirmwareRig, Simulator, serve_firmware
from pipeline.vrig.bench import Operator
from pipeline.vrig.scripted_host import ScriptedHost, ended, event
from pipeline.sim.runner import drop as sim_drop

from tests.paths import ROOT
from tests import inprocess

PERIOD_MS = 2                     # 500 Hz (params.yaml control.rate_hz, compiled in)


@pytest.fixture(scope="module")
def built() -> None:
    r = subprocess.run(["make", "-C", str(ROOT / "firmware"), "sim"], capture_output=True, text=True)
    assert r.returncode == 0, f"make -C firmware sim failed (firmware/install-deps.sh?):\n{r.stdout}{r.stderr}"


@pytest.fixture
def truth():
    return load_params(ROOT / "params.yaml")


@pytest.fixture
def rig(built, truth):
    r = FirmwareRig(truth, Operator(jitter_deg=0.0), seed=3, record=True)
    yield r
    r.close()


def booted(rig: FirmwareRig, heartbeat_ms: int | None = 50) -> ScriptedHost:
    host = ScriptedHost(rig, heartbeat_ms)
    assert host.run(300, event(P.EV_RESET)) is not None, "no EVENT RESET after power-up"
    return host


# --------------------------------------------------------------------------- handshake, reset
@pytest.mark.firmware
def test_power_up_and_handshake(rig):
    host = booted(rig)
    assert rig.trace[-1][5:7] == (0.0, 0.0), "motors driven at power-up"
    host.send(P.HELLO)
    f = host.run(100, lambda f: f.msg_type == P.HELLO_REPLY)
    assert f is not None
    h = P.HelloReply.unpack(f.payload)
    assert h.protocol == P.PROTOCOL_VERSION == 3 and h.rig_id == "VRIG-FW"
    assert h.cal_source == P.CAL_BUILD                        # a fresh AVR: EEPROM erased
    assert h.rate_hz == 500 and h.adc_bits == 10              # compiled in
    assert (h.v_max, h.window_max_deg, h.watchdog_ms) == (12.0, 30.0, 500)
    # 3-turn pot on 10 bits: 6 pi / 1024 rad per count, as float32
    assert h.rad_per_count == pytest.approx(6 * math.pi / 1024, rel=1e-7)
    host.run(20)  # the reply can beat the first period's frame: watch the idle stream a while
    tel = host.telemetry()
    assert tel and all(t[5] == P.MODE_IDLE and t[2] == t[3] == 0 for _, t in tel)
    # a TELEMETRY frame may be skipped while the 40-byte reply fills the TX buffer (README,
    # "Interpretations"); after it the idle stream has every period
    reply_ms = next(ms for ms, fr in host.frames if fr.msg_type == P.HELLO_REPLY)
    ticks = [t[0] for ms, t in tel if ms > reply_ms + 2 * PERIOD_MS]
    assert len(ticks) > 5 and np.all(np.diff(ticks) == 1), "idle telemetry lost a period"


@pytest.mark.firmware
def test_reset_stops_the_motors_and_announces_itself(rig):
    host = booted(rig)
    assert host.command(P.STEP, P.pack_step(2, 6.0, 0, 5000)) == P.ACK_OK
    host.run(100)
    assert rig.trace[-1][6] > 5.0, "step not applied"
    rig.reset()
    assert rig.trace[-1][5:7] == (0.0, 0.0), "motors still driven after reset"
    host.dec = P.Decoder()
    assert host.run(300, event(P.EV_RESET)) is not None
    host.run(20)
    assert host.telemetry()[-1][1][5] == P.MODE_IDLE


# --------------------------------------------------------------------------- the ADC
def _sampled_codes(shift_us: int) -> tuple[np.ndarray, np.ndarray]:
    """Codes conversions sampled, and TELEMETRY's, with the input ramping 100 -> 900 every ms."""
    sim, dec = Simulator(), P.Decoder()
    try:
        for _ in range(300):
            sim.run(512)
        if shift_us:
            sim.run(512, us=shift_us)        # moves the firmware's periods against the slices
        sampled, tel = [], []
        for _ in range(60):
            r = sim.run(100.0, adc_end=900.0)
            sampled += [] if r.adc is None else [r.adc]
            tel += [P.unpack(P.TELEMETRY, f.payload)[1] for f in dec.feed(r.out) if f.msg_type == P.TELEMETRY]
    finally:
        sim.close()
    return np.array(sampled), np.array(tel)


@pytest.mark.firmware
def test_adc_samples_the_angle_when_the_conversion_starts(built):
    """The AVR's sample-and-hold: the code is the input at the conversion's start, not at the slice's.

    With the input ramping 800 counts a millisecond, starting the firmware 250 us later against
    the slices lowers every code by 200; a harness that set the code once per slice would not.
    """
    base, base_tel = _sampled_codes(0)
    late, late_tel = _sampled_codes(250)
    assert len(base) >= 25 and len(late) >= 25
    for tel, sampled in ((base_tel, base), (late_tel, late)):
        # the last frame or two are still on the wire
        assert any(np.array_equal(tel[-20:], sampled[len(sampled) - 20 - k:len(sampled) - k]) for k in range(3)), \
            "the firmware read other codes than the harness sampled"
    # 800 counts/ms: 0.8 a us; the idle loop polls micros() (4 us steps) every few us: 8 counts
    assert abs(np.median(late) - np.median(base) + 200) <= 8, (np.median(base), np.median(late))


@pytest.mark.firmware
def test_firmware_reads_the_code_the_sensor_gave_it(built, truth):
    """In a closed-loop trial with sensor noise, TELEMETRY's ADC is, period by period, the code sampled."""
    noisy = truth.replace(sensor=dataclasses.replace(truth.sensor, noise_counts=0.5))
    # the check is the ADC parity; at 0.5 counts of noise about 1 hold in 3 does not pass the
    # firmware's 1-count still test within 2 s, so take the first seed whose hold does
    for seed in range(1, 9):
        rig = FirmwareRig(noisy, Operator(trial_hold_deg=3.0, jitter_deg=0.0), seed=seed, record=True)
        try:
            host = booted(rig)
            assert host.command(P.TRIAL, P.pack_trial("pd", "equal_torque", 0.5, gains_of(truth, "pd"),
                                                      1000, 10.0)) == P.ACK_OK
            if host.run(2000, event(P.EV_TRIAL_STARTED)) is None:
                continue
            assert host.run(1500, ended) is not None
            break
        finally:
            rig.close()
    else:
        pytest.fail("no noisy hold of 8 passed the still test within 2 s")
    tel = np.array([t[1] for _, t in host.telemetry()])
    sampled = np.array([c for _, c in rig.adc_sampled])
    n = len(tel)
    # one conversion a period from power-up (0.5 s held still, 1 s trial), the last frames on the wire
    assert n >= (500 + 1000) // PERIOD_MS - 5 and 0 <= len(sampled) - n <= 2
    assert np.array_equal(tel, sampled[:n]), f"{np.sum(tel != sampled[:n])} of {n} periods read another code"
    assert len(np.unique(np.diff(tel))) >= 3, "no noise reached the firmware"


# --------------------------------------------------------------------------- drop, step
@pytest.mark.firmware
def test_drop_follows_the_physics(rig, truth):
    host = booted(rig)
    rig.operator = Operator(drop_hold_deg=60.0, jitter_deg=0.0, release_ms=400)
    assert host.command(P.DROP, P.pack_drop(3000)) == P.ACK_OK
    assert host.run(4000, event(P.EV_END)) is not None
    ev = {code: (ms, tick) for ms, code, tick in host.events()}
    assert P.EV_RELEASED in ev and ev[P.EV_END][1] == 3000 // PERIOD_MS
    tel = [t for _, t in host.telemetry() if t[5] == P.MODE_DROP]
    codes = np.array([t[1] for t in tel], dtype=float)
    assert np.all(np.array([t[2:4] for t in tel]) == 0), "motors driven in a drop"
    # The Python simulator's drop from the same release, sampled every period.
    se = truth.sensor
    sim = sim_drop(truth, 60.0, duration=3.0)
    sim_codes = quantise(sim.theta, se.rad_per_count, se.upright_counts)
    release_tick = next(i for i, c in enumerate(codes) if abs(c - codes[0]) > 2)
    # detected when the simulated rod has moved more than 2 counts (RIG_RELEASE_COUNTS)
    moved_ms = int(np.argmax(np.abs(sim_codes - sim_codes[0]) > 2))
    assert abs(release_tick * PERIOD_MS - (400 + moved_ms)) <= 2 * PERIOD_MS + 2
    assert ev[P.EV_RELEASED][1] == release_tick
    ks = np.arange(release_tick, len(codes))

    def mismatch(lag_ms: int) -> float:
        idx = ks * PERIOD_MS - 400 + lag_ms
        ok = (idx >= 0) & (idx < len(sim_codes))
        return float(np.max(np.abs(codes[ks[ok]] - sim_codes[idx[ok]])))

    best = min(mismatch(lag) for lag in range(-4, 5))
    # one count: quantisation of the same trajectory sampled up to 1 ms apart
    assert best <= 1, f"firmware's ADC trace departs from the simulated drop by {best} counts"


@pytest.mark.firmware
def test_motor_step_and_pulse_speed(rig, truth):
    host = booted(rig)
    assert host.command(P.STEP, P.pack_step(1, 6.0, 200, 1500)) == P.ACK_OK
    assert host.run(2000, event(P.EV_END)) is not None
    tel = [t for _, t in host.telemetry() if t[5] == P.MODE_STEP]
    tel_ms = [ms for ms, t in host.telemetry() if t[5] == P.MODE_STEP]
    pwm = np.array([t[2] for t in tel])
    pre = 200 // PERIOD_MS
    assert np.all(pwm[:pre] == 0) and np.all(pwm[pre + 1:] == round(6.0 * 255 / 12.0))
    assert np.all(np.array([t[3] for t in tel]) == 0), "the other motor was driven"
    # The pulse input (pin 2, one pulse a revolution) as the plant turned wheel 1: the
    # firmware's speed is 2 pi over the time between the last two pulses.
    tr = np.array(rig.trace)
    turned = np.concatenate(([0.0], np.cumsum(np.abs(tr[:-1, 3]) * 1e-3)))   # rad, at each ms
    t_ms = np.arange(len(tr)) + 1.0
    revs = np.arange(1, int(turned[-1] / (2 * math.pi)) + 1) * 2 * math.pi
    pulse_ms = np.interp(revs, turned, t_ms)
    last_ms = tel_ms[-1]
    done = pulse_ms[pulse_ms < last_ms - 1]
    expected = 2 * math.pi / ((done[-1] - done[-2]) * 1e-3)
    # speed quantised to 0.1 rad/s; pulse times to 1 us over a 0.1-0.2 s period: < 0.1 %
    assert tel[-1][4] * 0.1 == pytest.approx(expected, rel=2e-3, abs=0.1)
    # and the wheel itself: first-order motor K v (1 - exp(-t/tau)) at 128/255 of 12 V
    mo, J = truth.motor, truth.plant.J1
    drag = mo.Kt * mo.Kv / mo.Ra + mo.b
    t_on = (len(tel) - pre) * PERIOD_MS * 1e-3
    w_model = mo.Kt / mo.Ra * (128 / 255 * 12.0) / drag * (1 - math.exp(-t_on * drag / J))
    assert tr[-1, 3] == pytest.approx(w_model, rel=0.01)
    host.run(2)  # END is on the wire while the period that sent it writes the outputs
    assert rig.trace[-1][5:7] == (0.0, 0.0)


@pytest.mark.firmware
@pytest.mark.parametrize("motor", [1, 2])
def test_direction_relay_follows_the_sign_through_zero(rig, motor):
    """-3 V, motors off (PWM 0), then +3 V: the second step must drive the wheel forwards.

    The relay keeps its position while the PWM is 0; a sketch that compares the new sign
    with the last PWM written (0, "not negative") leaves it negative and drives the
    wheel backwards (it made model-aided trials fall: the two wheels fought each other).
    """
    host = booted(rig)
    col = 4 + motor                       # trace: (t, theta, thd, ad, bd, v1, v2, mode)
    for volts in (-3.0, 3.0, -3.0):
        assert host.command(P.STEP, P.pack_step(motor, volts, 0, 100)) == P.ACK_OK
        assert host.run(500, event(P.EV_END)) is not None
        tr = np.array(rig.trace)
        driven = tr[(tr[:, 7] == P.MODE_STEP) & (tr[:, col] != 0.0), col]
        assert np.all(np.sign(driven) == np.sign(volts)), \
            f"step at {volts} V applied {np.unique(np.round(driven, 3))} V"
        # whole PWM counts: 3 V is round(3 * 255 / 12) = 64 counts of 12/255 V, over every whole
        # millisecond of the 100-ms step (the first and last are driven in part)
        assert np.sum(np.isclose(driven, volts * 64 / 63.75, rtol=0, atol=1e-4)) >= 98
        host.run(5)
        rig.trace.clear()


# --------------------------------------------------------------------------- trials
@pytest.mark.firmware
@pytest.mark.parametrize("law", ["pd", "smc", "pid", "lqr"])
def test_closed_loop_trial(rig, truth, law):
    host = booted(rig)
    rig.operator = Operator(trial_hold_deg=3.0, jitter_deg=0.0)
    g = gains_of(truth, law)
    payload = P.pack_trial(law, "equal_torque", 0.5, g, 3000, 10.0)
    assert host.command(P.TRIAL, payload) == P.ACK_OK
    armed_ms = rig.ms
    assert host.run(2000, event(P.EV_TRIAL_STARTED)) is not None
    # held still: 0.5 s (RIG_STILL_MS) of periods, then one more to decide; counted from
    # the ACK's arrival, which trails the command's acceptance by the ACK's wire time (1 ms)
    # and a telemetry frame ahead of it (2 ms)
    assert 500 - 3 <= rig.ms - armed_ms <= 500 + 4 * PERIOD_MS + 10
    assert host.run(4000, ended) is not None
    codes = [c for _, c, _ in host.events()]
    assert codes[-1] == P.EV_END, f"trial ended by event {codes[-1]}"
    tr = np.array(rig.trace)
    in_trial = tr[:, 7] == P.MODE_TRIAL
    assert in_trial.sum() >= 2900, "the rod was not under control for the trial's 3 s"
    theta_deg = np.degrees(tr[in_trial, 1])
    # stabilised: never near the 30-deg limit, and the late half within the start window
    assert np.max(np.abs(theta_deg)) < 15.0
    assert np.mean(np.abs(theta_deg[len(theta_deg) // 2:])) < 5.0
    tel = [t for _, t in host.telemetry() if t[5] == P.MODE_TRIAL]
    assert any(t[2] != 0 for t in tel) and all(abs(t[2]) <= 255 and abs(t[3]) <= 255 for t in tel)
    host.run(10)
    assert rig.trace[-1][5:7] == (0.0, 0.0), "motors on after END"


@pytest.mark.firmware
def test_angle_limit_stops_the_trial(rig, truth):
    host = booted(rig)
    rig.operator = Operator(trial_hold_deg=3.0, jitter_deg=0.0)
    payload = P.pack_trial("smc", "equal_torque", 0.5, gains_of(truth, "smc"), 10000, 10.0)
    assert host.command(P.TRIAL, payload) == P.ACK_OK
    assert host.run(2000, event(P.EV_TRIAL_STARTED)) is not None
    host.run(100)
    rig.x[0], rig.x[1] = math.radians(31.0), 0.0     # knocked beyond WINDOW_MAX_DEG
    rig.held = math.radians(31.0)
    t_knock = rig.ms
    assert host.run(50, event(P.EV_ANGLE_LIMIT)) is not None
    assert rig.ms - t_knock <= 2 * PERIOD_MS + 3       # the next period sees it (+ the frame's wire time)
    host.run(2)
    assert rig.trace[-1][5:7] == (0.0, 0.0)


@pytest.mark.firmware
def test_watchdog_on_host_silence(rig):
    host = booted(rig, heartbeat_ms=None)
    assert host.command(P.STEP, P.pack_step(2, 3.0, 0, 10000)) == P.ACK_OK
    last_frame_ms = host.last_sent_ms
    assert host.run(1500, event(P.EV_WATCHDOG)) is not None
    silent = rig.ms - last_frame_ms
    # 500 ms (RIG_WATCHDOG_MS) after the frame's last byte, noticed at the next period
    assert 500 <= silent <= 500 + 2 * PERIOD_MS + 4, silent
    host.run(2)
    assert rig.trace[-1][5:7] == (0.0, 0.0)
    assert host.telemetry()[-1][1][5] == P.MODE_IDLE


@pytest.mark.firmware
def test_rx_keeps_up_with_a_fast_host(rig, truth):
    """Heartbeats every 5 ms (20 x the host's rate) through a trial: every byte read, every frame ACKed."""
    host = booted(rig, heartbeat_ms=5)
    rig.operator = Operator(trial_hold_deg=3.0, jitter_deg=0.0)
    payload = P.pack_trial("smc", "equal_torque", 0.5, gains_of(truth, "smc"), 1500, 10.0)
    assert host.command(P.TRIAL, payload) == P.ACK_OK
    assert host.run(4000, event(P.EV_END)) is not None
    host.heartbeat_ms = None
    host.run(50)
    delivered, consumed = rig.rx
    assert delivered == consumed, f"{delivered - consumed} received bytes never read (RX overflow)"
    acked = {(f.payload[0], f.payload[1]) for _, f in host.frames if f.msg_type == P.ACK}
    sent = [(t, s) for t, s in host.sent]
    missing = [x for x in sent[-256:] if x not in acked]   # SEQ wraps at 256
    assert not missing, f"{len(missing)} commands unanswered"


@pytest.mark.firmware
def test_control_period_holds_under_a_command_flood(rig, truth):
    """A HEARTBEAT every 1 ms: its ACKs alone fill 85 % of the link. The trial still ends on time.

    Time in a mode is counted in control periods, so a loop stalled by blocking
    writes (215 Hz before the fix) would end a 1-s trial about 1.3 s late.
    """
    host = booted(rig)
    rig.operator = Operator(trial_hold_deg=3.0, jitter_deg=0.0)
    payload = P.pack_trial("smc", "equal_torque", 0.5, gains_of(truth, "smc"), 1000, 10.0)
    assert host.command(P.TRIAL, payload) == P.ACK_OK
    assert host.run(2000, event(P.EV_TRIAL_STARTED)) is not None
    started = rig.ms
    host.heartbeat_ms = 1
    assert host.run(3000, ended) is not None
    assert host.events()[-1][1] == P.EV_END
    # 500 periods of 2 ms; the EVENT frame's wire time and one late period of slack
    assert 1000 <= rig.ms - started <= 1000 + 2 * PERIOD_MS + 4, rig.ms - started
    host.heartbeat_ms = None
    host.run(50)
    delivered, consumed = rig.rx
    assert delivered == consumed, f"{delivered - consumed} received bytes never read (RX overflow)"


# --------------------------------------------------------------------------- the port
class PtyHost:
    """A host on the engine's port (its socket, pyserial), heartbeating every 25 telemetry frames."""

    def __init__(self, path: str) -> None:
        from pipeline.rig.link import open_serial

        self.ser = open_serial(path, 115200, 0.05)
        self.dec, self.seq, self.frames = P.Decoder(), 0, []

    def send(self, msg_type: int, payload: bytes = b"") -> None:
        self.ser.write(P.encode(msg_type, self.seq, payload))
        self.seq = (self.seq + 1) & 0xFF

    def wait(self, pred, timeout_s: float = 30.0, resend: int | None = None) -> P.Frame:
        t0 = t_sent = time.monotonic()
        n_tel = 0
        while time.monotonic() - t0 < timeout_s:
            for f in self.dec.feed(self.ser.read(4096)):
                self.frames.append(f)
                n_tel += f.msg_type == P.TELEMETRY
                if pred(f):
                    return f
            if n_tel >= 25:
                self.send(P.HEARTBEAT)
                n_tel = 0
            if resend is not None and time.monotonic() - t_sent > 0.5:
                self.send(resend)
                t_sent = time.monotonic()
        raise AssertionError("timed out")

    def start(self, hold_deg: float, release_ms: int = 300) -> None:
        """Handshake (pyserial's open flushed what the rig sent: HELLO until it answers), operator."""
        self.send(P.HELLO)
        self.wait(lambda f: f.msg_type == P.HELLO_REPLY, resend=P.HELLO)
        self.send(P.SIM_OPERATOR, P.pack_sim_operator(hold_deg, 0.0, release_ms))
        ack = self.wait(lambda f: f.msg_type == P.ACK and f.payload[0] == P.SIM_OPERATOR)
        assert ack.payload[2] == P.ACK_OK
        self.frames.clear()

    def lost(self) -> list[int]:
        """SEQ gaps, except behind a 41-byte HELLO_REPLY (telemetry skipped by design)."""
        gaps = (np.diff([f.seq for f in self.frames]) - 1) % 256
        return [i for i in np.nonzero(gaps)[0] if self.frames[i].msg_type != P.HELLO_REPLY]

    def telemetry(self, mode: int) -> list[tuple]:
        tel = [P.unpack(P.TELEMETRY, f.payload) for f in self.frames if f.msg_type == P.TELEMETRY]
        return [t for t in tel if t[5] == mode]


@pytest.fixture
def params_data():
    from pipeline import yamlio

    return yamlio.load((ROOT / "params.yaml").read_text())


@pytest.mark.firmware
def test_pty_serves_a_drop_capture(built, params_data):
    """Through the pseudo-terminal with pyserial: handshake, operator, drop, no frame lost."""
    with serve_firmware(params_from_dict(params_data), speed=0) as srv:
        host = PtyHost(srv.path)
        host.start(45.0)
        host.send(P.DROP, P.pack_drop(1000))
        host.wait(event(P.EV_END))
        host.ser.close()
        assert srv.error is None
    assert not host.lost(), "frames lost on the link"
    drop = host.telemetry(P.MODE_DROP)
    assert len(drop) == 500 and any(t[6] & P.FLAG_RELEASED for t in drop)
    # held at 45 deg: (pi/4) / (6 pi / 1024) = 42.7 counts from upright (512); the virtual
    # rig's truth has 0.2 counts of ADC noise (virtual_rig.truth.sensor): one count either way
    assert abs(drop[0][1] - math.floor(512 + 1024 / 24 + 0.5)) <= 1


@pytest.mark.firmware
@pytest.mark.parametrize("law", ["pd", "smc", "pid", "lqr"])
def test_pty_serves_a_trial(built, params_data, truth, law):
    """A 3-s trial of each law over the pseudo-terminal, as a capture runs it: started, ended, complete."""
    with serve_firmware(params_from_dict(params_data), speed=0) as srv:
        host = PtyHost(srv.path)
        host.start(3.0)
        host.send(P.TRIAL, P.pack_trial(law, "equal_torque", 0.5, gains_of(truth, law), 3000, 10.0))
        host.wait(ended)
        host.ser.close()
        assert srv.error is None
    codes = [f.payload[0] for f in host.frames if f.msg_type == P.EVENT]
    assert codes == [P.EV_TRIAL_STARTED, P.EV_END]
    assert not host.lost(), "frames lost on the link"
    trial = host.telemetry(P.MODE_TRIAL)
    assert [t[0] for t in trial] == list(range(3000 // PERIOD_MS))   # every period, in order
    upright, q = 512.0, 6 * math.pi / 1024
    assert max(abs(t[1] - upright) * q for t in trial) < math.radians(15.0)


@pytest.mark.firmware
@pytest.mark.parametrize("kind", ["drop", "step", "trial pd", "trial smc", "trial pid"])
def test_cli_capture_with_the_firmware_engine(built, tmp_path, monkeypatch, kind):
    """`rwp capture ... --port sim --engine firmware`: complete, provenance names the .elf.

    Frames lost are only those the firmware itself skipped (a TELEMETRY that
    would leave no room for an ACK when the host's writes bunch up); the
    engine and the pseudo-terminal lose none.
    """
    from pipeline.cli import main
    from pipeline.atomic_files import sha256

    rigs = []
    init = FirmwareRig.__init__

    def keep(self, *a, **k):
        init(self, *a, **k)
        rigs.append(self)

    monkeypatch.setattr(FirmwareRig, "__init__", keep)

    words = kind.split()
    extra = ["--controller", words[1]] if len(words) > 1 else []
    out = tmp_path / "rec.csv"
    rc = main(["capture", words[0], *extra, "--port", "sim", "--engine", "firmware", "--speed", "max",
               "--duration", "2", "--no-progress", "--out", str(out), "--params", str(ROOT / "params.yaml")])
    assert rc == 0
    meta = json.loads(out.with_suffix(".meta.json").read_text())
    assert meta["complete"] and meta["rig_id"] == "VRIG-FW"
    assert meta["frames_lost"] <= rigs[0].fw_skipped, "frames lost between the firmware and the host"
    assert meta["frames_lost"] <= 2
    assert meta["source"]["engine"] == "firmware"
    assert meta["source"]["firmware_sha256"] == sha256(ROOT / "firmware" / "build" / "rwp.elf")
    rows = out.read_text().splitlines()
    mode = {"drop": P.MODE_DROP, "step": P.MODE_STEP, "trial": P.MODE_TRIAL}[words[0]]
    header = rows[0].split(",")
    in_mode = [r for r in rows[1:] if int(r.split(",")[header.index("mode")]) == mode]
    assert len(in_mode) == 2000 // PERIOD_MS                      # every period of the mode


# --------------------------------------------------------------------------- the report's section
def _timing(worst: int) -> dict:
    law = {"period_work_cycles_mean": 20000.0, "period_work_cycles_worst": worst,
           "worst_fraction_at_500hz": worst / 32000, "worst_fraction_at_1khz": worst / 16000,
           "rig_tick_cycles_mean": 18000.0, "analogread_cycles_mean": 1700.0, "telemetry_bytes_s": 9500.0,
           "link_bytes_s": 9700.0, "link_fraction": 9700 / 25000, "frames_lost": 0, "rx_bytes_unread": 0}
    return {"source": "compiled firmware in simavr, Python plant", "mcu": "ATmega328P", "elf": "x.elf",
            "elf_sha256": "ab" * 32, "trial_s": 5.0, "allocation": "equal_torque", "link_limit_bytes_s": 25000,
            "rate_500hz": {"pd": law}, "pass": worst < 32000}


def test_report_section_states_cycles_and_fractions():
    from pipeline.report.firmware import markdown

    md = markdown(_timing(24000))
    assert "| PD | 20000 | 24000 | 75% | 150% | 18000 | 1700 |" in md
    assert "fits its default 500 Hz" in md and "does NOT" not in md
    assert "does NOT fit" in markdown(_timing(33000))
    # protocol v2's benchmark times each estimator the host can choose
    t = _timing(24000)
    t["rate_500hz"] = {"kalman_model": t["rate_500hz"]}
    assert "| PD (kalman_model) | 20000 | 24000 | 75% | 150% | 18000 | 1700 |" in markdown(t)


def test_report_refuses_a_bad_timing_file(tmp_path):
    sim = tmp_path / "sim"
    r = inprocess.rwp("simulate", "--controller", "pd", "--out-dir", sim, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    (tmp_path / "t.json").write_text("{}")
    r = inprocess.rwp("report", "--sim-dir", sim, "--out", tmp_path / "rep",
                      "--firmware-timing", tmp_path / "t.json", cwd=ROOT)
    assert r.returncode == 2 and "not a firmware timing result" in r.stderr
    assert not (tmp_path / "rep").exists(), "partial report written"


# --------------------------------------------------------------------------- engines agree
def _rwp_trial(tmp_path, law: str, estimator: str, engine: str, noise_counts: float | None) -> dict:
    """``rwp trial`` (3 repeats, seeds 1-3) on the virtual rig with ``engine``; its summary.

    ``noise_counts`` overrides the hidden truth's ADC noise; ``None`` keeps params.yaml's.
    """
    from pipeline.cli import main

    out = tmp_path / f"{engine}_{estimator}_{law}.json"
    noise = [] if noise_counts is None else ["--set", f"virtual_rig.truth.sensor.noise_counts={noise_counts}"]
    kind, _, rest = estimator.partition("+")   # "+rest": the retuned PD with its rest, counted from 3 s
    processed = ROOT / "data/processed"
    # the tuned gains and estimator travel in the TRIAL frame; an identified friction or motor would
    # not reach the compiled firmware (its engine refuses it), so both engines run params.yaml's model
    rest_args = ["--gains", str(processed / "tune/pd_tuned.yaml"), "--overrides", str(processed / "estimator.json"),
                 "--set", "control.rest.enabled=true", "--set", f"sim.recovery_s={REST_RECOVERY_S}"] if rest else []
    argv = ["trial", "--controller", law, "--repeats", "3", "--duration", "5", "--no-progress",
            "--set", f"control.estimator={kind}", "--set", f"rig.engine={engine}", *noise, *rest_args,
            "--raw-dir", str(tmp_path / "raw" / engine), "--processed-dir", str(tmp_path / "proc" / engine),
            "--label", f"{engine}_{estimator}", "--out", str(out), "--params", str(ROOT / "params.yaml")]
    assert main(argv) == 0
    return json.loads(out.read_text())


REST_RECOVERY_S = 3                # the rest case's after-recovery metrics count from here [s]


def _python_firmware_replay(raw) -> tuple[np.ndarray, np.ndarray]:
    """The recorded TELEMETRY of a compiled-firmware trial and the Python firmware's for the same input.

    The Python model (:class:`~pipeline.vrig.python_firmware.VirtualFirmware`, built from params.yaml
    as the compiled firmware is) gets the recording's TRIAL and then, one per control period, the ADC
    codes the compiled firmware read. Returns two arrays of ``(pwm1, pwm2, aux, mode)`` rows, ARMED
    and TRIAL periods: the firmware's, and the model's.
    """
    frame, meta = read_raw(raw)
    assert meta["frames_lost"] == 0, f"{raw}: frames lost, so the ADC of some periods is unknown"
    rq = meta["request"]
    design = load_params(ROOT / "params.yaml")
    frames = []
    fw = VirtualFirmware(RigConfig.from_params(design, meta["rig_id"]), design, lambda b, _: frames.append(b))
    fw.on_bytes(P.encode(P.TRIAL, 0, P.pack_trial(
        rq["law"], rq["allocation"], rq["weight"], tuple(rq["gains"]), int(round(rq["duration_s"] * 1000)),
        rq["window_deg"], rq["estimator"], rq["est_flags"], tuple(rq["est_gains"]), rq["lp_a"])), 0)
    rec = frame[frame["mode"].isin((P.MODE_ARMED, P.MODE_TRIAL))]
    ticks = rec["tick"].to_numpy()[rec["mode"] == P.MODE_TRIAL]
    assert rec["mode"].iloc[0] == P.MODE_ARMED and (np.diff(ticks) == 1).all(), f"{raw}: not one whole trial"
    del frames[:]
    for adc in rec["adc"].to_numpy():
        fw.on_tick(int(adc), 0, 0)     # the watchdog cannot fire: the model's clock stands still
    tel = [P.Telemetry.unpack(f.payload) for f in P.Decoder().feed(b"".join(frames)) if f.msg_type == P.TELEMETRY]
    model = np.array([(t.pwm1, t.pwm2, t.aux, t.mode) for t in tel])
    return rec[["pwm1", "pwm2", "aux", "mode"]].to_numpy().astype(int), model


def _assert_rest_agrees(fw: dict, py: dict) -> None:
    """The rest case: both engines decide the rest as one firmware, and both rest once recovered.

    Whether a repeat then stays at rest to its end is chance, not a property of an engine: a rest
    ends by the flicker rule when the rod has parked within about 0.3 counts of a code edge (0.2
    counts of ADC noise then reads the next code in 15 of 250 periods, 1.55 sigma), or when it
    started on a rate the estimate did not see and coasts out of the code; where the rod parks
    depends on the noise (over seeds 1-60, 60% of the Python engine's repeats and 72% of the
    firmware's stay at rest from 3 s to the end, 95% and 93% rest through a whole flicker block).
    So the engines are compared where they must be equal: the rest decision on the same ADC codes
    (to float32 rounding), and a rest that outlasts a flicker block.
    """
    co = load_params(ROOT / "params.yaml").control
    block, rate_hz, max_rate_mrad_s = co.rest.flicker_periods, co.rate_hz, 1000.0 * co.rest.max_rate
    # 1. The Python firmware model, given the ADC codes the compiled firmware read, writes the same
    # PWM in every period and the same rate estimate, within float32 against float64 (at most a count
    # at a half count, a mrad/s at a half mrad/s), and rests in the same periods, but where the
    # rate estimate is the rest's max_rate to the telemetry's 1 mrad/s (float32 against float64 of
    # that comparison). A rest decision the two disagree on is the law's whole demand, tens of counts.
    entered = left = 0
    for r in fw["repeats"]:
        rec, model = _python_firmware_replay(r["raw"])
        assert model.shape == rec.shape, (r["raw"], model.shape, rec.shape)
        assert (model[:, 3] == rec[:, 3]).all(), f"{r['raw']}: the trial starts in another period"
        trial = rec[:, 3] == P.MODE_TRIAL
        off_rec = trial & (rec[:, 0] == 0) & (rec[:, 1] == 0)
        off_model = trial & (model[:, 0] == 0) & (model[:, 1] == 0)
        differ = np.flatnonzero(off_rec != off_model)
        at_rate = np.abs(np.abs(rec[differ, 2]) - max_rate_mrad_s) <= 1.0
        assert at_rate.all(), (r["raw"], "rests in other periods", differ[~at_rate][:5])
        same = off_rec == off_model
        assert np.abs(model[same, :3] - rec[same, :3]).max() <= 1, (r["raw"], np.abs(model - rec).max(axis=0))
        steps = np.diff(off_rec[trial].astype(int))
        entered, left = entered + int((steps == 1).sum()), left + int((steps == -1).sum())
    assert entered and left, f"rests entered {entered}, left {left}: the replay checked no rest rule"
    # 2. Both engines rest once recovered: in some repeat the motors stay at 0 V through a whole
    # flicker block after the recovery time (the rod parked in the upright code and friction holds
    # it), which no law does without the rest (0.2 counts of ADC noise keeps the estimator moving)
    for s in (fw, py):
        longest = []
        for r in s["repeats"]:
            frame, _ = read_raw(r["raw"])
            t = frame[frame["mode"] == P.MODE_TRIAL][int(REST_RECOVERY_S * rate_hz):]
            off = ((t["pwm1"] == 0) & (t["pwm2"] == 0)).to_numpy().astype(int)
            edges = np.flatnonzero(np.diff(np.concatenate(([0], off, [0]))))
            longest.append(int(np.diff(edges.reshape(-1, 2), axis=1).max(initial=0)))
        assert max(longest) >= block, (s["source"]["rig_id"], longest)


AGREE = [(law, est, noise) for noise in ("off", "params") for est in ("fd", "kalman_model")
         for law in ("pd", "smc", "pid")] + [("pd", "kalman_model+rest", "params"), ("lqr", "kalman_model", "params")]


@pytest.mark.firmware
@pytest.mark.parametrize("law, estimator, noise", AGREE)
def test_firmware_trials_agree_with_the_python_virtual_rig(built, tmp_path, params_data, law, estimator, noise):
    """``rwp trial`` on the compiled firmware and on the Python virtual rig, same seeds and hidden truth.

    The TRIAL carries the estimator (protocol v2), so both run the same control period. Every
    repeat must run its whole duration on both engines, and the mean IAE of the two must agree
    within 3 x the spread of single repeats, sqrt(s_fw^2 + s_py^2): the engines differ in what
    the Python model leaves out (the firmware applies its PWM 0.6-1 ms after it samples, and the
    simulated PWM pin is averaged per ms), which moves a trial by about one repeat's spread.
    Sensor noise off, and params.yaml's hidden truth (0.2 counts).
    """
    if noise == "params":
        assert params_data["virtual_rig"]["truth"]["sensor"]["noise_counts"] > 0, "the noisy case has no noise"
    fw = _rwp_trial(tmp_path, law, estimator, "firmware", 0.0 if noise == "off" else None)
    py = _rwp_trial(tmp_path, law, estimator, "python", 0.0 if noise == "off" else None)
    assert fw["source"]["rig_id"] == "VRIG-FW" and py["source"]["rig_id"] == "VRIG-01"
    assert fw["estimator"] == py["estimator"] == estimator.partition("+")[0]
    for s in (fw, py):
        assert len(s["repeats"]) == 3
        assert all(r["complete"] and r["end_reason"] == "END" for r in s["repeats"]), \
            [r.get("end_reason") for r in s["repeats"]]
    a, b = fw["summary"]["iae"], py["summary"]["iae"]
    spread = math.hypot(a["std"], b["std"])
    assert abs(a["mean"] - b["mean"]) <= 3 * spread, (a, b)
    if estimator.endswith("+rest"):
        _assert_rest_agrees(fw, py)
