"""The virtual rig: firmware logic (modes, safety) and physics against the simulator.

Named for pipeline/vrig/python_firmware.py; the physics runs in pipeline/vrig/bench.py's engine.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from pipeline.errors import UserError
from pipeline.model.motor import first_order_constants, step_response
from pipeline.model.params import Params, params_from_dict
from pipeline.model.sensor import quantise
from pipeline.rig import protocol as P
from pipeline.vrig.python_firmware import RigConfig, VirtualFirmware
from pipeline.vrig.bench import PythonEngine, spec_of
from pipeline.sim.runner import drop, simulate
from tests.conftest import params_data

PARAMS = params_data()


class Host:
    """Drives a VirtualFirmware: commands in, decoded frames out, one ADC value per tick."""

    def __init__(self, cfg: RigConfig | None = None) -> None:
        self.out: list[P.Frame] = []
        self.fw = VirtualFirmware(cfg or RigConfig(), Params(), self._sink)
        self.seq = 0
        self.t_us = 0

    def _sink(self, data: bytes, droppable: bool) -> None:
        self.out.extend(P.Decoder().feed(data))

    def send(self, msg_type: int, payload: bytes = b"") -> int:
        """Send a command; return the status of its ACK."""
        self.fw.on_bytes(P.encode(msg_type, self.seq, payload), self.t_us)
        self.seq = (self.seq + 1) & 0xFF
        acks = [P.Ack.unpack(f.payload) for f in self.out if f.msg_type == P.ACK]
        return acks[-1].status

    def ticks(self, n: int, adc: int = 683, heartbeat_every: int | None = 50, pulse: int = 0) -> None:
        for k in range(n):
            if heartbeat_every and k % heartbeat_every == 0:
                self.send(P.HEARTBEAT)
            self.fw.on_tick(adc, pulse, self.t_us)
            self.t_us += 2000

    def telemetry(self) -> list[P.Telemetry]:
        return [P.Telemetry.unpack(f.payload) for f in self.out if f.msg_type == P.TELEMETRY]

    def events(self) -> list[int]:
        return [P.Event.unpack(f.payload).code for f in self.out if f.msg_type == P.EVENT]


def test_reset_event_and_idle_motors_off():
    h = Host()
    assert h.events() == [P.EV_RESET]
    h.ticks(10)
    assert all(t.mode == P.MODE_IDLE and t.pwm1 == t.pwm2 == 0 and not t.flags & P.FLAG_MOTORS
               for t in h.telemetry())


@pytest.mark.parametrize("msg_type, payload, status", [
    (P.DROP, P.pack_drop(0), P.ACK_BAD_VALUE),
    (P.DROP, P.pack_drop(60001), P.ACK_LIMIT),
    (P.DROP, P.pack_drop(1000)[:3], P.ACK_BAD_FRAME),
    (P.STEP, P.pack_step(3, 6.0, 0, 1000), P.ACK_BAD_VALUE),
    (P.STEP, P.pack_step(1, 12.5, 0, 1000), P.ACK_LIMIT),
    (P.STEP, P.pack_step(1, math.nan, 0, 1000), P.ACK_BAD_VALUE),
    (P.STEP, P.pack_step(1, 6.0, 2000, 1000), P.ACK_BAD_VALUE),
    (P.TRIAL, P.pack_trial("smc", "equal_torque", 0.5, (10, 2, 0.1), 1000, 31.0), P.ACK_LIMIT),
    (P.TRIAL, P.pack_trial("smc", "equal_torque", 0.5, (10, 2, 0.0), 1000, 10.0), P.ACK_BAD_VALUE),
    (P.TRIAL, P.pack_trial("pd", "wheel1", 0.0, (15, 15), 1000, 10.0), P.ACK_OK),
    (P.TRIAL, P.pack_trial("pid", "weighted", 0.3, (30, 1, 2, 1), 1000, 10.0), P.ACK_OK),
    (P.TRIAL, P.pack_trial("pd", "equal_torque", 0.5, (-1, 15), 1000, 10.0), P.ACK_BAD_VALUE),
    (0x7F, b"", P.ACK_BAD_FRAME),
    (P.SIM_OPERATOR, P.pack_sim_operator(90.0, 0.0, 1000), P.ACK_OK),
])
def test_command_status(msg_type, payload, status):
    assert Host().send(msg_type, payload) == status


def test_rejected_command_stops_a_running_mode():
    h = Host()
    assert h.send(P.STEP, P.pack_step(2, 6.0, 0, 5000)) == P.ACK_OK
    h.ticks(5)
    assert h.fw.pwm2 != 0
    assert h.send(P.DROP, P.pack_drop(1000)) == P.ACK_BUSY       # busy: refused, and motors off
    assert h.fw.mode == P.MODE_IDLE and h.fw.pwm2 == 0
    assert h.send(P.STEP, P.pack_step(2, 6.0, 0, 5000)) == P.ACK_OK
    assert h.send(0x7F) == P.ACK_BAD_FRAME
    assert h.fw.mode == P.MODE_IDLE and h.fw.pwm2 == 0


def test_step_pwm_and_lead_in():
    h = Host()
    assert h.send(P.STEP, P.pack_step(2, 6.0, 100, 1000)) == P.ACK_OK
    h.ticks(60, pulse=1234)
    tel = h.telemetry()[-60:]
    pre = 50  # 100 ms at 500 Hz
    assert all(t.pwm2 == 0 and t.aux == 1234 for t in tel[:pre])
    # 6 V of 12 V full scale is 127.5 counts, rounded half away from zero (pipeline.control.voltage)
    assert all(t.pwm2 == 128 and t.pwm1 == 0 and t.flags & P.FLAG_MOTORS for t in tel[pre:])


def test_step_at_the_limit_never_exceeds_full_scale():
    h = Host()
    assert h.send(P.STEP, P.pack_step(1, -12.0, 0, 1000)) == P.ACK_OK
    h.ticks(5)
    assert h.fw.pwm1 == -255


def test_mode_ends_after_its_duration():
    h = Host()
    assert h.send(P.DROP, P.pack_drop(1000)) == P.ACK_OK
    h.ticks(520)
    drop_rows = [t for t in h.telemetry() if t.mode == P.MODE_DROP]
    assert len(drop_rows) == 500 and [t.tick for t in drop_rows] == list(range(500))
    assert h.events()[-1] == P.EV_END and h.fw.mode == P.MODE_IDLE


def test_watchdog_stops_the_motors():
    h = Host()
    assert h.send(P.STEP, P.pack_step(1, 6.0, 0, 10000)) == P.ACK_OK
    h.ticks(250, heartbeat_every=None)          # 500 ms of silence: not yet beyond watchdog_ms
    assert h.fw.mode == P.MODE_STEP
    h.ticks(2, heartbeat_every=None)
    assert h.events()[-1] == P.EV_WATCHDOG and h.fw.mode == P.MODE_IDLE and h.fw.pwm1 == 0


def test_drop_release_detected_beyond_two_counts():
    h = Host()
    assert h.send(P.DROP, P.pack_drop(2000)) == P.ACK_OK
    h.ticks(10, adc=597)
    h.ticks(1, adc=599)                          # 2 counts: still held
    assert P.EV_RELEASED not in h.events()
    h.ticks(1, adc=600)                          # 3 counts: released
    assert h.events()[-1] == P.EV_RELEASED and h.telemetry()[-1].flags & P.FLAG_RELEASED


def test_trial_starts_when_still_and_aborts_beyond_the_window():
    cfg = RigConfig()
    h = Host(cfg)
    gains = (10.0, 2.0, 0.1)
    assert h.send(P.TRIAL, P.pack_trial("smc", "equal_torque", 0.5, gains, 5000, 10.0)) == P.ACK_OK
    up = int(cfg.upright_counts)
    h.ticks(100, adc=up + 20)                    # 21 deg: outside the 10 deg start window
    assert h.fw.mode == P.MODE_ARMED
    h.ticks(251, adc=up + 4)                     # inside and still for 500 ms
    assert h.fw.mode == P.MODE_TRIAL and P.EV_TRIAL_STARTED in h.events()
    assert h.telemetry()[-1].flags & P.FLAG_MOTORS
    limit_counts = math.ceil(math.radians(cfg.window_max_deg) / cfg.rad_per_count) + 1
    h.ticks(1, adc=up + limit_counts)
    assert h.events()[-1] == P.EV_ANGLE_LIMIT and h.fw.pwm1 == h.fw.pwm2 == 0


@pytest.mark.parametrize("finer", [True, False])
def test_rest_inside_the_upright_code_of_the_calibration_in_force(finer):
    """The rest's upright code and "two codes away" are codes of the rig's calibration
    (CAL_SET), not of the design model's: another pot's turns give other codes.

    As firmware/tests/test_rig.cpp: fd estimator, rod held still (rate 0, the law's angle
    the ADC angle), so only the code decides.
    """
    from pipeline.control.controller import S_REST

    cfg = RigConfig()
    h = Host(cfg)
    up = int(cfg.upright_counts)
    rpc = cfg.rad_per_count * (0.5 if finer else 2.0)   # twice / half the counts a turn
    assert h.send(P.CAL_SET, P.pack_cal_set(rpc, up)) == P.ACK_OK
    trial = P.pack_trial("pd", "equal_torque", 0.5, (15.0, 15.0), 10000, 5.0, "fd", P.EST_REST)
    exit_periods = h.fw.design.control.rest.exit_periods
    assert exit_periods > 1   # else one reading off the code ends a rest anyway
    assert h.send(P.TRIAL, trial) == P.ACK_OK
    h.ticks(260, adc=up)                          # held still 500 ms: the trial starts, then rests
    assert h.fw.mode == P.MODE_TRIAL and h.fw.cs[S_REST] == 1.0
    if finer:   # one code off: half a design-model code, yet outside this rig's upright code
        h.send(P.STOP)
        assert h.send(P.TRIAL, trial) == P.ACK_OK
        h.ticks(260, adc=up + 1)
        assert h.fw.mode == P.MODE_TRIAL and h.fw.cs[S_REST] == 0.0
        assert h.fw.pwm1 != 0 and h.fw.pwm2 != 0
    else:       # one code off: two design codes, but not two of this rig's codes away
        h.ticks(1, adc=up + 1)
        assert h.fw.cs[S_REST] == 1.0 and h.fw.pwm1 == 0
        h.ticks(exit_periods - 1, adc=up + 1, heartbeat_every=None)
        assert h.fw.cs[S_REST] == 0.0


def _exact_rig(estimator: str = "fd", rest: bool = False, **operator) -> tuple[PythonEngine, dict]:
    """A virtual rig whose truth is the design model, without noise or jitter."""
    data = copy.deepcopy(PARAMS)
    data["virtual_rig"]["truth"] = {}
    data["control"]["estimator"] = estimator
    data["control"]["rest"]["enabled"] = rest
    data["virtual_rig"]["operator"].update(jitter_deg=0.0, **operator)
    return PythonEngine(spec_of(params_from_dict(data))), data


def _run(rig: PythonEngine, msg_type: int, payload: bytes, n: int, seq: int = 0) -> list[P.Telemetry]:
    tel = []
    for k in range(n):
        host = P.encode(msg_type, seq, payload) if k == 0 else (
            P.encode(P.HEARTBEAT, (seq + k) & 0xFF) if k % 50 == 0 else b"")
        rig.period(host)
        tel += [P.Telemetry.unpack(f.payload) for b, _ in rig.outbox for f in P.Decoder().feed(b)
                if f.msg_type == P.TELEMETRY]
        rig.outbox.clear()
    return tel


@pytest.mark.parametrize("estimator,rest", [("fd", False), ("kalman_model", False), ("kalman_model", True)])
def test_virtual_trial_runs_the_simulators_controller(estimator, rest):
    """Two implementations, one answer: a virtual trial against rwp simulate with ADC sensing."""
    if estimator != "fd":
        pytest.importorskip("pipeline.estimate.loop")
    rig, data = _exact_rig(trial_hold_deg=5.0, estimator=estimator, rest=rest)
    design = params_from_dict(data)
    gains = (design.control.smc.eta, design.control.smc.gamma, design.control.smc.delta)
    from pipeline.rig.capture import trial_estimator

    est = trial_estimator(design)  # the TRIAL carries the estimator (protocol v2)
    payload = P.pack_trial("smc", "equal_torque", 0.5, gains, 3000, 10.0, est["estimator"], est["est_flags"],
                           est["est_gains"], est["lp_a"])
    tel = _run(rig, P.TRIAL, payload, 2000)
    trial = [t for t in tel if t.mode == P.MODE_TRIAL]
    assert len(trial) == 1500
    sim_params = design.replace(sim=design.sim.__class__(**{**design.sim.__dict__, "sensing": "adc"}))
    r = simulate(sim_params, "smc", theta0_deg=5.0)
    n_sub = 2
    pwm_sim = np.column_stack([r.pwm_alpha[::n_sub], r.pwm_beta[::n_sub]])[:len(trial)]
    pwm_rig = np.array([(t.pwm1, t.pwm2) for t in trial])
    # The rig converts counts with the f32 calibration it reports; that may move a PWM by one count.
    assert np.abs(pwm_rig - pwm_sim).max() <= 1
    assert np.mean(np.all(pwm_rig == pwm_sim, axis=1)) > 0.99
    if rest:  # the TRIAL's rest flag reached the rig's controller: it rests, as the simulator does
        assert np.all(pwm_rig[-250:] == 0) and np.all(pwm_sim[-250:] == 0)


def test_virtual_drop_follows_the_true_plant():
    rig, data = _exact_rig(drop_hold_deg=90.0, release_ms=1000)
    tel = _run(rig, P.DROP, P.pack_drop(6000), 3100)
    rows = [t for t in tel if t.mode == P.MODE_DROP]
    truth = spec_of(params_from_dict(data)).truth
    r = drop(truth.replace(sim=truth.sim), 90.0, duration=5.0)
    release = 499                                  # the operator lets go in the 500th period
    adc_rig = np.array([t.adc for t in rows[release:release + 2500]])
    theta_sim = r.theta[::2][:2500]
    adc_sim = quantise(theta_sim, truth.sensor.rad_per_count, truth.sensor.upright_counts)
    assert np.array_equal(adc_rig, adc_sim)      # same plant, same steps, no noise: same codes
    assert all(t.adc == rows[0].adc for t in rows[:release])


def test_virtual_step_follows_the_motor_model():
    data = copy.deepcopy(PARAMS)
    spec = spec_of(params_from_dict(data))
    rig = PythonEngine(spec)
    tel = _run(rig, P.STEP, P.pack_step(2, 6.0, 1000, 20000), 10050)
    rows = [t for t in tel if t.mode == P.MODE_STEP]
    tr = spec.truth
    K, tau = first_order_constants(tr.plant.J2, tr.motor.Kt, tr.motor.Kv, tr.motor.Ra, tr.motor.b)
    v = rows[-1].pwm2 * 12.0 / 255
    t = np.arange(len(rows)) / 500.0
    w_true = step_response(t, v, K, tau, t_step=1.0)
    w_meas = np.array([r.aux for r in rows]) / 10.0
    late = t > 2.0
    # A pulse input with `ppr` pulses per revolution reports the mean speed over the last whole
    # pulse interval and holds it until the next pulse: a reading covers an interval that began
    # at most two pulse intervals (2 * 2 pi / (ppr w)) ago; plus 0.05 rad/s of rounding to
    # 0.1 rad/s units, one control period of sampling and one of the step's start (the mode
    # switches the motor on at a period boundary); and the edges' timestamps are micros()
    # (4 us on the Uno): two of them on an interval of 2 pi / (ppr w) err by w * 8 us / interval.
    ppr = spec.pulses_per_rev
    accel = (K * v - w_true) / tau
    interval = 2 * np.pi / (ppr * np.maximum(w_true, 1e-9))
    tol = accel * (2 * interval + 2 / 500) + w_true * 8e-6 / interval + 0.05
    assert np.all(np.abs(w_meas[late] - w_true[late]) <= tol[late])
    # the rod is clamped: the ADC moves only by its noise (0.2 counts, 1 sigma)
    assert max(abs(r.adc - rows[0].adc) for r in rows) <= 1


def test_spec_rejects_unknown_keys():
    data = copy.deepcopy(PARAMS)
    data["virtual_rig"]["truth"]["control"] = {}
    with pytest.raises(UserError, match="virtual_rig.truth.control"):
        spec_of(params_from_dict(data))
    data = copy.deepcopy(PARAMS)
    data["virtual_rig"]["operator"]["hold"] = 1
    with pytest.raises(UserError, match="virtual_rig.operator.hold"):
        spec_of(params_from_dict(data))


def test_corrupted_command_is_ignored_and_the_next_one_works():
    h = Host()
    frame = bytearray(P.encode(P.STEP, 0, P.pack_step(1, 6.0, 0, 1000)))
    frame[7] ^= 0x04
    h.fw.on_bytes(b"\x00\x13garbage" + bytes(frame), 0)       # no ACK, nothing runs
    assert not [f for f in h.out if f.msg_type == P.ACK] and h.fw.mode == P.MODE_IDLE
    h.seq = 1
    assert h.send(P.STEP, P.pack_step(1, 6.0, 0, 1000)) == P.ACK_OK and h.fw.mode == P.MODE_STEP
    assert h.fw.rx.rejected == 1


@pytest.mark.parametrize("est, status", [
    (("kalman_model", 0x07, (0.14, 5.0, 25.0), 1.0), P.ACK_OK),
    (("fd", 0x00, (0.0, 0.0, 0.0), 0.4), P.ACK_OK),
    (("kalman_model", 0x07, (float("nan"), 5.0, 25.0), 1.0), P.ACK_BAD_VALUE),
    (("kalman_model", 0x07, (1.5, 5.0, 25.0), 1.0), P.ACK_BAD_VALUE),      # K0 above 1
    (("kalman", 0x00, (0.1, 1001.0, 25.0), 1.0), P.ACK_BAD_VALUE),         # |K1| above 2/Ts
    (("kalman", 0x00, (0.1, 5.0, 5.1e5), 1.0), P.ACK_BAD_VALUE),           # |K2| above 2/Ts^2
    (("kalman", 0x40, (0.1, 5.0, 25.0), 1.0), P.ACK_BAD_VALUE),            # unknown flag bit
    (("kalman", 0x18, (0.1, 5.0, 25.0), 1.0), P.ACK_BAD_VALUE),            # thdd source 3
    (("fd", 0x00, (0.0, 0.0, 0.0), 0.0), P.ACK_BAD_VALUE),                 # lp_a outside (0, 1]
])
def test_virtual_trial_checks_the_estimator_fields_as_the_firmware(est, status):
    rig, _ = _exact_rig()
    payload = P.pack_trial("pd", "equal_torque", 0.5, (15.0, 15.0), 1000, 10.0, *est)
    rig.period(P.encode(P.TRIAL, 0, payload))
    acks = [P.Ack.unpack(f.payload) for b, _ in rig.outbox for f in P.Decoder().feed(b) if f.msg_type == P.ACK]
    assert acks and acks[-1].status == status
    if status == P.ACK_OK:  # the trial's estimator, not the design's (fd here), is what runs
        from pipeline.control.controller import KF_K, LP_A, RATE_CODES, RATE_SRC

        assert rig.fw.ctrl[RATE_SRC] == RATE_CODES[est[0]]
        assert rig.fw.ctrl[LP_A] == pytest.approx(est[3])
        if est[0] != "fd":
            assert list(rig.fw.ctrl[KF_K:KF_K + 3]) == pytest.approx(est[2], rel=1e-7)


def test_trial_request_carries_the_estimator_of_the_params():
    """capture.trial_estimator: control.estimator, fixed_gains' K and flags, or fd's low-pass."""
    import dataclasses

    from pipeline.estimate.loop import fixed_gains
    from pipeline.rig.capture import Request, trial_estimator

    design = params_from_dict(copy.deepcopy(PARAMS))
    tuned = design.replace(control=dataclasses.replace(design.control, estimator="kalman_model"))
    est = trial_estimator(tuned)
    assert est["estimator"] == "kalman_model" and est["lp_a"] == 1.0
    assert est["est_gains"] == fixed_gains(tuned).K
    e = tuned.estimate
    assert est["est_flags"] == P.est_flags(e.deadzone, e.law_uses_estimate, e.friction_in_prediction, "model")
    paper = design.replace(control=dataclasses.replace(design.control, estimator="fd", fd_cutoff_hz=50.0,
                                                       thdd="estimate"))
    est = trial_estimator(paper)
    assert est["estimator"] == "fd" and est["est_gains"] == (0.0, 0.0, 0.0)
    assert est["lp_a"] == pytest.approx(1 - math.exp(-2 * math.pi * 50.0 / paper.control.rate_hz))
    assert est["est_flags"] == 1 << P.EST_THDD_SHIFT
    fields = P.unpack(P.TRIAL, Request("trial", 1.0, law="pd", gains=(15.0, 15.0), **est).command()[1])
    assert fields[9] == 0 and fields[10] == est["est_flags"]
    assert fields[14] == pytest.approx(est["lp_a"], rel=1e-7)  # f32 on the wire
