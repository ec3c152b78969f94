"""The virtual rig's firmware: commands, modes and safety of ``firmware/PROTOCOL.md``.

A Python mirror of the firmware's logic (``firmware/rwp/src/rig.cpp``): it
takes the host's bytes and one ADC sample per control period with the rig's
own clock, and emits frames through a sink; it never touches a port or the
physics. Trial mode runs the simulator's controller
(:func:`~pipeline.control.controller.controller_update`) with the law, gains
and allocation the host sent over the rig's compiled-in design model, so a
virtual trial and ``rwp simulate`` share one control code path.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from pipeline.control.controller import NCS, control_vector, controller_reset, controller_update, with_slot_gains
from pipeline.control.voltage import volts_to_pwm
from pipeline.errors import UserError
from pipeline.model.params import Params, VirtualRigSettings
from pipeline.rig import calrecord
from pipeline.rig import protocol as P


def built_in(design: Params) -> dict[str, Any]:
    """What a firmware built from ``design`` has compiled in: rate, ADC, calibration and drive.

    The values of ``generated_params.h`` (:mod:`pipeline.rig.firmware_header`): the schema's
    ``Sensor.rad_per_count`` and ``upright_counts`` as the float32 the firmware holds.
    """
    rate = design.control.rate_hz
    if rate != int(rate):
        raise UserError(f"control.rate_hz = {rate}: the rig's rate is a whole number of Hz")
    se = design.sensor
    return {"rate_hz": int(rate), "adc_bits": se.adc_bits, "rad_per_count": float(np.float32(se.rad_per_count)),
            "upright_counts": float(np.float32(se.upright_counts)), "v_max": design.motor.v_max,
            "pwm_max": design.motor.pwm_max}


_NOMINAL = built_in(Params())     # the schema's defaults, for RigConfig()


@dataclass(frozen=True)
class RigConfig:
    """What a rig has compiled in: identity, calibration, rate and maxima.

    Rate, ADC, calibration and drive are the parameters' (:meth:`from_params`; the defaults:
    the schema's); the maxima and mode thresholds mirror ``firmware/rwp/rig_config.h``.
    """

    rig_id: str = VirtualRigSettings().rig_id
    fw: tuple[int, int, int] = P.FIRMWARE_VERSION
    protocol: int = P.PROTOCOL_VERSION
    rate_hz: int = _NOMINAL["rate_hz"]
    adc_bits: int = _NOMINAL["adc_bits"]
    rad_per_count: float = _NOMINAL["rad_per_count"]
    upright_counts: float = _NOMINAL["upright_counts"]
    v_max: float = _NOMINAL["v_max"]
    pwm_max: int = _NOMINAL["pwm_max"]
    window_max_deg: float = 30.0
    duration_max_ms: int = 60000
    watchdog_ms: int = 500
    has_pulse: bool = True
    still_ms: int = 500
    still_counts: int = 1
    release_counts: int = 2

    @classmethod
    def from_params(cls, design: Params, rig_id: str) -> "RigConfig":
        """The rig a firmware built from ``design`` is (:func:`built_in`), named ``rig_id``."""
        return cls(rig_id=rig_id, **built_in(design))

    def hello(self, cal: tuple[int, float, float] | None = None) -> P.HelloReply:
        """The handshake; ``cal`` = ``(cal_source, rad_per_count, upright_counts)`` in force."""
        source, rpc, up = cal or (P.CAL_BUILD, self.rad_per_count, self.upright_counts)
        return P.HelloReply(*self.fw, self.protocol, self.rig_id, self.rate_hz, self.adc_bits,
                            rpc, up, self.v_max, self.window_max_deg, self.watchdog_ms, source)


def _friction_on_rod(params: Params) -> tuple[float, float, float]:
    from pipeline.estimate.models import friction_on_rod

    return friction_on_rod(params)


def ms_to_ticks(ms: int, rate_hz: int) -> int:
    """Milliseconds to control periods, rounded up (as the firmware does)."""
    return (ms * rate_hz + 999) // 1000


Sink = Callable[[bytes, bool], None]  # (frame bytes, droppable)


class VirtualFirmware:
    """Mode state machine and safety rules; time is passed in as ``now_us``.

    Parameters
    ----------
    cfg : RigConfig
    design : Params
        The rig's design model and controller settings (params.yaml's nominal values).
    sink : callable
        ``sink(frame_bytes, droppable)``; TELEMETRY is droppable.
    eeprom : bytearray, optional
        The rig's EEPROM (kept by the caller, so it outlives a reset); default an erased one.
        Its calibration record (:mod:`pipeline.rig.calrecord`), when valid, replaces the
        build's calibration from power-up on.
    """

    def __init__(self, cfg: RigConfig, design: Params, sink: Sink, now_us: int = 0,
                 eeprom: bytearray | None = None) -> None:
        self.cfg = cfg
        self.eeprom = eeprom if eeprom is not None else bytearray(b"\xff" * 1024)
        self._load_calibration()
        self.design = dataclasses.replace(
            design, sim=dataclasses.replace(design.sim, sensing="adc"))
        self.sink = sink
        self.rx = P.Decoder()
        self.seq = P.SeqTracker()
        self.tx_seq = 0
        self.now_us = now_us
        self.last_rx_us = now_us
        self.bad_frames = 0
        self.on_operator: Callable[[float, float, int], None] | None = None
        self.on_mode: Callable[[int], None] | None = None
        self.on_free: Callable[[bool], None] | None = None
        self._go_idle()
        self._event(P.EV_RESET)

    # ------------------------------------------------------------------ calibration
    def _load_calibration(self) -> None:
        source, rpc, up = calrecord.decode(self.eeprom, self.cfg.adc_bits)
        if source != P.CAL_EEPROM:
            rpc, up = self.cfg.rad_per_count, self.cfg.upright_counts
        self.cal = (source, rpc, up)

    def _cmd_cal_set(self, rad_per_count: float, upright_counts: float) -> int:
        if not calrecord.valid(rad_per_count, upright_counts, self.cfg.adc_bits):
            return P.ACK_BAD_VALUE
        self.eeprom[:calrecord.SIZE] = calrecord.encode(rad_per_count, upright_counts)
        self._load_calibration()   # the stored float32 values, as the firmware reads them back
        return P.ACK_OK

    def _cmd_cal_clear(self) -> int:
        self.eeprom[0] = 0xFF
        self._load_calibration()
        return P.ACK_OK

    # ------------------------------------------------------------------ output
    def _send(self, msg_type: int, payload: bytes, droppable: bool = False) -> None:
        frame = P.encode(msg_type, self.tx_seq, payload)
        self.tx_seq = (self.tx_seq + 1) & 0xFF
        self.sink(frame, droppable)

    def _event(self, code: int) -> None:
        self._send(P.EVENT, P.Event(code, self.tick & 0xFFFF).pack())

    def _enter(self, mode: int) -> None:
        self.mode = mode
        self.tick = 0
        self.pwm1 = self.pwm2 = 0
        self.driven = (0.0, 0.0)
        self.motors = False
        if self.on_mode is not None:
            self.on_mode(mode)

    def _go_idle(self) -> None:
        self._enter(P.MODE_IDLE)
        self.duration_ticks = 0

    def _stop(self, code: int) -> None:
        self._event(code)
        self._go_idle()

    # ------------------------------------------------------------------ input
    def on_bytes(self, data: bytes, now_us: int) -> None:
        """Bytes from the host (any chunking)."""
        self.now_us = now_us
        for frame in self.rx.feed(data):
            self._on_frame(frame)

    def _on_frame(self, f: P.Frame) -> None:
        if f.msg_type == P.HELLO and not f.payload:
            self.seq.reset()
        if not self.seq.accept(f.seq):
            return  # duplicate: rejected and dropped, not answered
        self.last_rx_us = self.now_us
        if f.msg_type == P.HELLO and not f.payload:
            self._send(P.HELLO_REPLY, self.cfg.hello(self.cal).pack())
            return
        want = P.LENGTHS.get(f.msg_type)
        busy = self.mode != P.MODE_IDLE
        if want is None or want != len(f.payload) or f.msg_type in (P.ACK, P.HELLO_REPLY, P.TELEMETRY,
                                                                     P.EVENT, P.HELLO):
            status = P.ACK_BAD_FRAME
        elif f.msg_type == P.HEARTBEAT:
            status = P.ACK_OK
        elif f.msg_type == P.STOP:
            self._go_idle()
            status = P.ACK_OK
        elif f.msg_type == P.SIM_OPERATOR:
            status = self._cmd_operator(*P.unpack(f.msg_type, f.payload))
        elif f.msg_type == P.SIM_FREE:
            if self.on_free is not None:
                self.on_free(bool(f.payload[0] & 1))
            status = P.ACK_OK
        elif busy:
            status = P.ACK_BUSY
        elif f.msg_type == P.DROP:
            status = self._cmd_drop(*P.unpack(f.msg_type, f.payload))
        elif f.msg_type == P.STEP:
            status = self._cmd_step(*P.unpack(f.msg_type, f.payload))
        elif f.msg_type == P.CAL_SET:
            status = self._cmd_cal_set(*P.unpack(f.msg_type, f.payload))
        elif f.msg_type == P.CAL_CLEAR:
            status = self._cmd_cal_clear()
        else:
            status = self._cmd_trial(*P.unpack(f.msg_type, f.payload))
        if status != P.ACK_OK:
            self._go_idle()  # safety: a rejected command leaves the motors off
            if status == P.ACK_BAD_FRAME:
                self.bad_frames += 1
        self._send(P.ACK, P.Ack(f.msg_type, f.seq, status).pack())

    def _check_duration(self, ms: int) -> int:
        if ms == 0:
            return P.ACK_BAD_VALUE
        return P.ACK_LIMIT if ms > self.cfg.duration_max_ms else P.ACK_OK

    def _cmd_operator(self, theta_deg: float, jitter_deg: float, release_ms: int) -> int:
        if not P.finite(theta_deg, jitter_deg) or jitter_deg < 0:
            return P.ACK_BAD_VALUE
        if self.on_operator is not None:
            self.on_operator(theta_deg, jitter_deg, release_ms)
        return P.ACK_OK

    def _cmd_drop(self, duration_ms: int) -> int:
        st = self._check_duration(duration_ms)
        if st != P.ACK_OK:
            return st
        self._enter(P.MODE_DROP)
        self.duration_ticks = ms_to_ticks(duration_ms, self.cfg.rate_hz)
        self.ref_adc = None
        self.released = False
        return P.ACK_OK

    def _cmd_step(self, motor: int, volts: float, pre_ms: int, duration_ms: int) -> int:
        if motor not in (1, 2) or not P.finite(volts) or pre_ms > duration_ms:
            return P.ACK_BAD_VALUE
        st = self._check_duration(duration_ms)
        if st != P.ACK_OK:
            return st
        if abs(volts) > self.cfg.v_max:
            return P.ACK_LIMIT
        self._enter(P.MODE_STEP)
        self.duration_ticks = ms_to_ticks(duration_ms, self.cfg.rate_hz)
        self.pre_ticks = ms_to_ticks(pre_ms, self.cfg.rate_hz)
        self.step_motor = motor
        pwm, _ = volts_to_pwm(volts, self.cfg.v_max, self.cfg.pwm_max, True)
        self.step_pwm = int(pwm)
        return P.ACK_OK

    def _cmd_trial(self, law: int, alloc: int, weight: float, g0: float, g1: float, g2: float, g3: float,
                   duration_ms: int, window_deg: float, estimator: int = 0, flags: int = 0,
                   k0: float = 0.0, k1: float = 0.0, k2: float = 0.0, lp_a: float = 1.0) -> int:
        if law >= len(P.LAWS) or alloc > 4 or not P.finite(weight, g0, g1, g2, g3, window_deg):
            return P.ACK_BAD_VALUE
        if not window_deg > 0:
            return P.ACK_BAD_VALUE
        if not self._estimator_ok(estimator, flags, (k0, k1, k2), lp_a):
            return P.ACK_BAD_VALUE
        st = self._check_duration(duration_ms)
        if st != P.ACK_OK:
            return st
        if window_deg > self.cfg.window_max_deg:
            return P.ACK_LIMIT
        try:
            self.ctrl = self._control_vector(P.LAWS[law], P.ALLOCATIONS[alloc], weight, (g0, g1, g2, g3),
                                             (P.ESTIMATORS[estimator], flags, (k0, k1, k2), lp_a))
        except (UserError, ValueError):   # the schema's ValidationError is a ValueError
            return P.ACK_BAD_VALUE  # a gain the law's dataclass refuses (e.g. kp <= 0, delta <= 0)
        self._enter(P.MODE_ARMED)
        self.duration_ticks = ms_to_ticks(duration_ms, self.cfg.rate_hz)
        self.window_rad = math.radians(window_deg)
        self.ref_adc = None
        self.still_ticks = 0
        self.cs = np.zeros(NCS)
        return P.ACK_OK

    def _estimator_ok(self, kind: int, flags: int, k: tuple[float, float, float], lp_a: float) -> bool:
        """The firmware's checks of the v2 fields (rig.cpp cmd_trial, rig_config.h RIG_KF_*)."""
        rate = float(self.cfg.rate_hz)
        return (kind <= 2 and not flags & ~P.EST_FLAGS_KNOWN and ((flags & P.EST_THDD_MASK) >> P.EST_THDD_SHIFT) <= 2
                and 0.0 < lp_a <= 1.0 and 0.0 <= k[0] <= 1.0 and abs(k[1]) <= 2 * rate
                and abs(k[2]) <= 2 * rate * rate)  # NaN fails every comparison

    def _control_vector(self, law: str, alloc: str, weight: float, g: tuple[float, ...],
                        est: tuple[str, int, tuple[float, float, float], float] = ("fd", 0, (0.0, 0.0, 0.0), 1.0),
                        ) -> np.ndarray:
        """The simulator's controller vector with the host's law, gains, allocation and estimator.

        The estimator's ``F``, ``B`` and friction constants are the rig's own (from its design
        model, as the firmware's are compiled in); its kind, flags, gain and low-pass come
        from the TRIAL (protocol v2); the rest's code widths from the calibration in force.
        """
        from pipeline.control.controller import GAIN0, GAIN3, LP_A, scale_rest_zone

        co = self.design.control
        kind, flags, k, lp_a = est
        # the LQR's slots are the host's design on its linearisation, set into the vector below
        control = dataclasses.replace(with_slot_gains(co, law, g), allocation=alloc,
                                      weight=min(max(weight, 0.0), 1.0), estimator=kind,
                                      thdd=P.THDD_SOURCES[(flags & P.EST_THDD_MASK) >> P.EST_THDD_SHIFT],
                                      rest=dataclasses.replace(co.rest, enabled=bool(flags & P.EST_REST)))
        params = self.design.replace(control=control)
        kalman = None
        if kind != "fd":
            try:
                from pipeline.estimate.loop import fixed_gains
            except ImportError:
                raise UserError(f"estimator {kind} needs pipeline.estimate") from None
            fixed = fixed_gains(params)
            model = kind == "kalman_model"
            # the host's gain and flags over the design's F and B
            kalman = dataclasses.replace(
                fixed, K=tuple(float(v) for v in k),
                deadzone_rad=self.cal[1] / 2 if flags & P.EST_DEADZONE else 0.0,
                law_uses_estimate=bool(flags & P.EST_LAW_THETA),
                friction=(tuple(_friction_on_rod(params)) if model and flags & P.EST_FRICTION
                          else (0.0, 0.0, 0.0)))
        c = control_vector(params, law, kalman=kalman)
        if law == "lqr":
            c[GAIN0:GAIN3 + 1] = g
        c[LP_A] = lp_a
        # the rest's codes are the calibration in force (rig.cpp cmd_trial ctrl_rest_scale),
        # not the design model's: a pot of other turns has other codes
        scale_rest_zone(c, co.rest, self.cal[1])
        return c

    # ------------------------------------------------------------------ control period
    def theta_of(self, adc: int) -> float:
        _, rpc, up = self.cal
        return (adc - up) * rpc

    def on_tick(self, adc: int, pulse_aux: int, now_us: int) -> None:
        """One control period: watchdog, mode logic, law, TELEMETRY (PROTOCOL.md)."""
        self.now_us = now_us
        if self.mode != P.MODE_IDLE and now_us - self.last_rx_us > self.cfg.watchdog_ms * 1000:
            self._stop(P.EV_WATCHDOG)
        if self.mode not in (P.MODE_IDLE, P.MODE_ARMED) and self.tick >= self.duration_ticks:
            self._stop(P.EV_END)
        theta = self.theta_of(adc)
        aux = 0
        self.motors = False
        if self.mode == P.MODE_DROP:
            self.pwm1 = self.pwm2 = 0
            if self.ref_adc is None:
                self.ref_adc = adc
            if not self.released and abs(adc - self.ref_adc) > self.cfg.release_counts:
                self.released = True
                self._event(P.EV_RELEASED)
        elif self.mode == P.MODE_STEP:
            pwm = 0
            if self.tick >= self.pre_ticks:
                pwm, self.motors = self.step_pwm, True
            self.pwm1 = pwm if self.step_motor == 1 else 0
            self.pwm2 = pwm if self.step_motor == 2 else 0
            on = 1.0 if self.motors else 0.0
            self.driven = (on, 0.0) if self.step_motor == 1 else (0.0, on)
            aux = -pulse_aux if self.step_pwm < 0 else pulse_aux
        elif self.mode == P.MODE_ARMED:
            self.pwm1 = self.pwm2 = 0
            self._tick_armed(adc, theta)
            if self.mode == P.MODE_TRIAL:
                aux = self._tick_trial(theta)
        elif self.mode == P.MODE_TRIAL:
            aux = self._tick_trial(theta)
        else:
            self.pwm1 = self.pwm2 = 0
        if not self.motors:
            self.driven = (0.0, 0.0)
        flags = ((P.FLAG_MOTORS if self.motors else 0)
                 | (P.FLAG_RELEASED if self.mode == P.MODE_DROP and self.released else 0)
                 | (P.FLAG_PULSE if self.cfg.has_pulse else 0))
        t = P.Telemetry(self.tick & 0xFFFF, adc, self.pwm1, self.pwm2, aux, self.mode, flags)
        self._send(P.TELEMETRY, t.pack(), droppable=True)
        self.tick += 1

    def _tick_armed(self, adc: int, theta: float) -> None:
        need = ms_to_ticks(self.cfg.still_ms, self.cfg.rate_hz)
        inside = abs(theta) <= self.window_rad
        if self.ref_adc is not None and inside and abs(adc - self.ref_adc) <= self.cfg.still_counts:
            self.still_ticks += 1
        else:
            self.ref_adc, self.still_ticks = adc, 0
        if inside and self.still_ticks >= need:
            self._enter(P.MODE_TRIAL)
            self._event(P.EV_TRIAL_STARTED)
            controller_reset(self.cs, theta)

    def _tick_trial(self, theta: float) -> int:
        if abs(theta) > math.radians(self.cfg.window_max_deg):
            self._stop(P.EV_ANGLE_LIMIT)
            return 0
        # The rig has no encoders: the controller sees only the angle (wheel speeds 0).
        v1, v2, pwm1, pwm2, d1, d2, _, thd_hat, _, _ = controller_update(
            self.cs, self.ctrl, theta, 0.0, 0.0, 0.0, 0.0)
        self.pwm1, self.pwm2 = int(pwm1), int(pwm2)
        self.driven = (d1, d2)
        self.motors = True
        return int(max(-32767, min(32767, round(thd_hat * 1000.0))))
