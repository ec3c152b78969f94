"""The virtual rig: simulated physics behind the rig's serial protocol on a pseudo-terminal.

The plant is the simulator's (:func:`pipeline.model.plant.step`, RK4 with
Karnopp friction at ``dt``) with a hidden *true* parameter set (params.yaml's
``virtual_rig:`` section over the nominal values); the ADC is
:func:`pipeline.model.sensor.adc_code` with seeded noise; PWM is whole counts;
the firmware logic (:mod:`pipeline.vrig.python_firmware`) runs once per control
period on the rig's own clock. A simulated operator raises and holds the rod
for a drop test or a trial and lets go (PROTOCOL.md appendix A), and clamps
it for a motor step test, where a pulse input on the wheel measures speed
from the time between pulses.

``speed`` paces the rig by the wall clock at ``speed`` times real time; 0 runs
as fast as the host drains the link (the rig never gets more than
``MAX_AHEAD_BYTES`` ahead of the reader, so its watchdog still sees the
host's heartbeats on time).
"""

from __future__ import annotations

import dataclasses
import fcntl
import math
import os
import select
import struct
import termios
import time
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from pipeline.control.controller import NCS, control_vector, controller_update
from pipeline.errors import UserError
from pipeline.model.motor import first_order_constants
from pipeline.model.params import Params, params_from_dict
from pipeline.model.plant import ADC_NCODES, ADC_NOISE, J1, J2, plant_vector, step
from pipeline.model.sensor import adc_code
from pipeline.rig import protocol as P
from pipeline.vrig.pty import PtyThread
from pipeline.vrig.python_firmware import RigConfig, VirtualFirmware, ms_to_ticks

MAX_AHEAD_BYTES = 256       # speed 0: at most this much unread telemetry in the pty (13 frames)
LOCKSTEP_WAIT_S = 0.5       # speed 0: how long the rig waits for a silent host before its watchdog runs on
SLIP_S = 0.02               # paced: a rig this far behind its schedule slips instead of catching up
PACED_DROP_BYTES = 3072     # paced: telemetry is dropped (a SEQ gap) when this much is unread
MICROS_S = 4e-6            # resolution of the Uno's micros() [s]
PULSE_TIMEOUT_S = 0.5       # no pulse this long: the pulse input reads 0 (as the firmware)


@dataclass(frozen=True)
class Operator:
    """The simulated operator's defaults (params.yaml ``virtual_rig.operator``)."""

    drop_hold_deg: float = 90.0    # where the rod is held before a drop [deg from upright]
    trial_hold_deg: float = 5.0    # where it is held before a trial [deg]
    jitter_deg: float = 0.5        # 1-sigma scatter of the hold angle [deg]
    release_ms: int = 1000         # drop: let go this long after the mode starts [ms]


@dataclass(frozen=True)
class Faults:
    """Faults the virtual rig can be built with (params.yaml ``virtual_rig.faults``; all off = healthy).

    Each is one that ``rwp rig check`` must catch (:mod:`pipeline.rig.check`).
    """

    motor1_reversed: bool = False   # motor 1 wired backwards: it turns against its command
    motor2_reversed: bool = False
    relay1_stuck: bool = False      # motor 1's direction relay never leaves its positive position
    relay2_stuck: bool = False
    pot_reversed: bool = False      # the pot reads backwards: code -> 2^bits - 1 - code
    adc_noise_counts: float = 0.0   # extra ADC noise [counts, 1 sigma] (a noisy supply or wiper)
    link_loss: float = 0.0          # share of TELEMETRY frames lost on the link
    link_corrupt: float = 0.0       # share of TELEMETRY frames with one bit flipped (rejected)
    firmware: str = ""              # the firmware version the rig reports (e.g. "0.2.0"; "" = its own)
    protocol: int = 0               # the protocol version it reports (0 = its own)

    def active(self) -> list[str]:
        return [f.name for f in dataclasses.fields(self) if getattr(self, f.name) != f.default]


def faults_from_dict(data: Mapping[str, Any] | None) -> Faults:
    data = dict(data or {})
    fields = {f.name: f for f in dataclasses.fields(Faults)}
    out: dict[str, Any] = {}
    for key, value in data.items():
        if key not in fields:
            raise UserError(f"virtual_rig.faults.{key}: unknown fault (known: {', '.join(fields)})")
        kind = type(fields[key].default)
        if kind is bool and not isinstance(value, bool):
            raise UserError(f"virtual_rig.faults.{key} = {value!r}: true or false")
        try:
            out[key] = kind(value) if value is not None else fields[key].default
        except (TypeError, ValueError):
            raise UserError(f"virtual_rig.faults.{key} = {value!r}: must be a {kind.__name__}") from None
    f = Faults(**out)
    for key in ("adc_noise_counts", "link_loss", "link_corrupt"):
        v = getattr(f, key)
        if not (v >= 0 and math.isfinite(v)) or (key.startswith("link") and v > 1):
            raise UserError(f"virtual_rig.faults.{key} = {v}: must be >= 0" + (" and <= 1" if key.startswith("link") else ""))
    if f.firmware and (len(f.firmware.split(".")) != 3 or not all(x.isdigit() for x in f.firmware.split("."))):
        raise UserError(f"virtual_rig.faults.firmware = {f.firmware!r}: a version MAJOR.MINOR.PATCH")
    return f


@dataclass(frozen=True)
class VirtualRigSpec:
    """Everything that defines a virtual rig: truth, design model, firmware, operator."""

    truth: Params
    design: Params
    cfg: RigConfig
    operator: Operator
    pulses_per_rev: int = 1
    seed: int = 1
    faults: Faults = Faults()


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in base.items()}
    for k, v in over.items():
        out[k] = _merge(out.get(k, {}), v) if isinstance(v, Mapping) else v
    return out


def spec_from_dict(data: Mapping[str, Any], seed: int | None = None,
                   design_data: Mapping[str, Any] | None = None) -> VirtualRigSpec:
    """Build the virtual rig from a params mapping (its ``virtual_rig:`` and ``rig:`` sections).

    The seed is ``seed``, else ``virtual_rig.seed``, else ``rig.seed``.
    ``design_data`` (default ``data``) is what its firmware is built with: after an
    identification and retuning, the identified model and tuned estimator, as a
    re-flashed rig would have; the hidden truth always comes from ``data``.

    ``virtual_rig.truth`` holds sections (``plant``, ``friction``, ``motor``,
    ``sensor``) that override the nominal values to give the hidden true rig.
    """
    vr = dict(data.get("virtual_rig") or {})
    known = {"truth", "operator", "rig_id", "pulses_per_rev", "seed", "faults"}
    for key in vr:
        if key not in known:
            raise UserError(f"virtual_rig.{key}: unknown parameter (known: {', '.join(sorted(known))})")
    design = params_from_dict(design_data if design_data is not None else data)
    truth_over = vr.get("truth") or {}
    for key in truth_over:
        if key not in ("plant", "friction", "motor", "sensor"):
            raise UserError(f"virtual_rig.truth.{key}: only plant, friction, motor, sensor may differ")
    truth = params_from_dict(_merge({k: data.get(k, {}) for k in ("plant", "friction", "motor", "sensor")},
                                    truth_over))
    op_data = vr.get("operator") or {}
    fields = {f.name for f in dataclasses.fields(Operator)}
    for key in op_data:
        if key not in fields:
            raise UserError(f"virtual_rig.operator.{key}: unknown parameter")
    operator = Operator(**op_data)
    rate = design.control.rate_hz
    if rate != int(rate):
        raise UserError(f"control.rate_hz = {rate}: the rig's rate is a whole number of Hz")
    se = design.sensor
    cfg = RigConfig(rig_id=str(vr.get("rig_id", "VRIG-01"))[:8], rate_hz=int(rate), adc_bits=se.adc_bits,
                    rad_per_count=float(np.float32(se.rad_per_count)),
                    upright_counts=float(np.float32(se.upright_counts)),
                    v_max=design.motor.v_max, pwm_max=design.motor.pwm_max)
    faults = faults_from_dict(vr.get("faults"))
    if faults.firmware:
        cfg = dataclasses.replace(cfg, fw=tuple(int(x) for x in faults.firmware.split(".")))
    if faults.protocol:
        cfg = dataclasses.replace(cfg, protocol=faults.protocol)
    ppr = int(vr.get("pulses_per_rev", 1))
    if ppr < 1:
        raise UserError(f"virtual_rig.pulses_per_rev = {ppr}: must be at least 1")
    return VirtualRigSpec(truth=truth, design=design, cfg=cfg, operator=operator, pulses_per_rev=ppr,
                          faults=faults, seed=int(seed if seed is not None else vr.get("seed", (data.get("rig") or {}).get("seed", 1))))


class VirtualRig:
    """Plant, sensor, operator and firmware, advanced one control period at a time.

    ``period()`` is the whole rig: sample, firmware tick, PWM to volts, plant
    steps. Frames the firmware sends are collected in ``outbox``; ``sent``
    (when ``keep_sent``) keeps every TELEMETRY frame for tests.
    """

    def __init__(self, spec: VirtualRigSpec, keep_sent: bool = False) -> None:
        self.spec = spec
        self.cfg = spec.cfg
        self.p = plant_vector(spec.truth, model="lagrange", wheels="free")
        fl = spec.faults
        self.p[ADC_NOISE] = math.hypot(self.p[ADC_NOISE], fl.adc_noise_counts)
        self.link_rng = np.random.default_rng(spec.seed + 7919)
        self.dt = spec.design.sim.dt
        self.n_sub = round(1.0 / (self.cfg.rate_hz * self.dt))
        if abs(self.n_sub * self.cfg.rate_hz * self.dt - 1.0) > 1e-9:
            raise UserError(f"control.rate_hz = {self.cfg.rate_hz}: the period must be a whole number "
                            f"of sim.dt = {self.dt} s steps")
        self.period_us = 1_000_000 // self.cfg.rate_hz
        self.adc_state = np.array([np.uint64(spec.seed)], dtype=np.uint64)
        self.rng = np.random.default_rng(spec.seed)
        self.x = np.array([math.pi, 0.0, 0.0, 0.0])   # hanging at rest
        self.k = 0                                     # control periods since power-up
        self.held: float | None = None                 # angle the operator holds the rod at [rad]
        self.release_left: int | None = None           # drop: periods until the operator lets go
        self.pending_op: tuple[float, float, int] | None = None
        self.free_step = False                         # SIM_FREE: the next STEP leaves the rod free
        self.n_modes = 0
        self.phase = [0.0, 0.0]                        # wheel angle since the last pulse [rad]
        self.t_pulse = [math.nan, math.nan]
        self.w_pulse = [0.0, 0.0]
        w1 = first_order_constants(spec.truth.plant.J1, *self._motor())
        w2 = first_order_constants(spec.truth.plant.J2, *self._motor())
        self.k_tau = (w1, w2)
        self.outbox: list[tuple[bytes, bool]] = []
        self.keep_sent = keep_sent
        self.sent: list[bytes] = []
        self.eeprom = bytearray(b"\xff" * 1024)        # the ATmega328P's 1 KiB, erased
        self._boot()
        self._warm_up()

    def _boot(self) -> None:
        self.fw = VirtualFirmware(self.cfg, self.spec.design, self._sink, now_us=self.now_us,
                                  eeprom=self.eeprom)
        self.fw.on_operator = self._operator_cmd
        self.fw.on_mode = self._mode_changed
        self.fw.on_free = self._free_cmd

    def reset(self) -> None:
        """Reset the microcontroller (the reset button, or DTR): RAM lost, EEPROM kept."""
        self.held = self.release_left = self.pending_op = None
        self._boot()

    def _warm_up(self) -> None:
        """Load the compiled plant and controller now, not in the middle of a mode."""
        step(self.x.copy(), 0.0, 0.0, 0.0, 0.0, self.p, self.dt)
        adc_code(self.x[0], self.p, self.adc_state.copy())
        design = self.fw.design
        c = control_vector(design.replace(control=dataclasses.replace(design.control, estimator="fd")), "smc")
        controller_update(np.zeros(NCS), c, 0.0, 0.0, 0.0, 0.0, 0.0)

    def _motor(self) -> tuple[float, float, float, float]:
        mo = self.spec.truth.motor
        return mo.Kt, mo.Kv, mo.Ra, mo.b

    def _sink(self, frame: bytes, droppable: bool) -> None:
        fl = self.spec.faults
        if droppable and (fl.link_loss or fl.link_corrupt):
            u = self.link_rng.random()
            if u < fl.link_loss:
                return
            if u < fl.link_loss + fl.link_corrupt:
                b = bytearray(frame)
                b[5 + int(self.link_rng.integers(len(b) - 7))] ^= 0x08   # a payload bit
                frame = bytes(b)
        self.outbox.append((frame, droppable))

    @property
    def now_us(self) -> int:
        return self.k * self.period_us

    # ------------------------------------------------------------------ operator
    def _operator_cmd(self, theta_deg: float, jitter_deg: float, release_ms: int) -> None:
        """SIM_OPERATOR: raise the rod to ``theta_deg`` (+ seeded jitter) and hold it still now."""
        self._hold(theta_deg, jitter_deg)
        self.pending_op = (theta_deg, jitter_deg, release_ms)

    def _free_cmd(self, through_step: bool) -> None:
        """SIM_FREE: hands off now; with ``through_step`` the next STEP swings the rod on the
        wheel's reaction instead of clamping it."""
        self.free_step = through_step
        self.held = None

    def _hold(self, theta_deg: float, jitter_deg: float) -> None:
        self.held = math.radians(theta_deg + jitter_deg * self.rng.standard_normal())
        self.x[0], self.x[1] = self.held, 0.0

    def _mode_changed(self, mode: int) -> None:
        op = self.spec.operator
        if mode != P.MODE_IDLE:
            # A fresh noise stream per mode, so a capture does not depend on how long the rig
            # idled before the command came (repeatable recordings for the pipeline).
            self.n_modes += 1
            self.adc_state[0] = np.uint64((self.spec.seed * 1_000_003 + self.n_modes) % 2**63)
        if mode == P.MODE_DROP:
            if self.held is None:
                self._hold(op.drop_hold_deg, op.jitter_deg)
            release_ms = self.pending_op[2] if self.pending_op else op.release_ms
            self.release_left = ms_to_ticks(release_ms, self.cfg.rate_hz)
        elif mode == P.MODE_ARMED:
            if self.held is None:
                self._hold(op.trial_hold_deg, op.jitter_deg)
        elif mode == P.MODE_STEP:
            if self.free_step:                              # SIM_FREE: hanging free, not clamped
                self.held = None
            else:
                self.held, self.x[1] = float(self.x[0]), 0.0    # the rod clamped where it is
        elif mode in (P.MODE_TRIAL, P.MODE_IDLE):
            self.free_step = self.free_step and mode != P.MODE_IDLE
            self.held = None                                 # let go
            self.release_left = None
            self.pending_op = None if mode == P.MODE_IDLE else self.pending_op

    # ------------------------------------------------------------------ physics
    def _pulse_aux(self, motor: int) -> int:
        """The pulse input's speed of wheel ``motor`` [0.1 rad/s], unsigned (as a tachometer)."""
        i = motor - 1
        t = self.k / self.cfg.rate_hz
        if not (t - self.t_pulse[i] <= PULSE_TIMEOUT_S):
            self.w_pulse[i] = 0.0
        return int(round(10.0 * self.w_pulse[i]))

    def _advance_pulses(self, t: float) -> None:
        step_rad = 2 * math.pi / self.spec.pulses_per_rev
        for i in (0, 1):
            w = abs(self.x[2 + i])
            self.phase[i] += w * self.dt
            if self.phase[i] >= step_rad:
                self.phase[i] -= step_rad
                # the edge fell inside the step; the Uno timestamps it with micros() (4 us)
                t_edge = math.floor((t - self.phase[i] / w) / MICROS_S) * MICROS_S
                if self.t_pulse[i] == self.t_pulse[i]:
                    self.w_pulse[i] = step_rad / (t_edge - self.t_pulse[i])
                self.t_pulse[i] = t_edge

    def period(self, host_bytes: bytes = b"") -> None:
        """One control period: host bytes, ADC sample, firmware tick, ``n_sub`` plant steps."""
        fw = self.fw
        if host_bytes:
            fw.on_bytes(host_bytes, self.now_us)
        adc = int(adc_code(self.x[0], self.p, self.adc_state))
        if self.spec.faults.pot_reversed:
            adc = int(self.p[ADC_NCODES]) - 1 - adc
        motor = fw.step_motor if fw.mode == P.MODE_STEP else 2
        fw.on_tick(adc, self._pulse_aux(motor), self.now_us)
        if self.release_left is not None and fw.mode == P.MODE_DROP:
            self.release_left -= 1
            if self.release_left <= 0:
                self.held, self.release_left = None, None
        scale = self.cfg.v_max / self.cfg.pwm_max
        v1, v2 = self._wiring(fw.pwm1 * scale, fw.pwm2 * scale)
        d1, d2 = fw.driven
        x, p, dt = self.x, self.p, self.dt
        for j in range(self.n_sub):
            if self.held is None:
                step(x, v1, v2, d1, d2, p, dt)
            else:
                self._clamped_step(v1, v2, d1, d2)
            self._advance_pulses((self.k * self.n_sub + j + 1) * dt)
        self.k += 1

    def _wiring(self, v1: float, v2: float) -> tuple[float, float]:
        """The volts the motors get: the commanded ones through the faults' relays and wires."""
        fl = self.spec.faults
        v1 = abs(v1) if fl.relay1_stuck else v1
        v2 = abs(v2) if fl.relay2_stuck else v2
        return (-v1 if fl.motor1_reversed else v1), (-v2 if fl.motor2_reversed else v2)

    def _clamped_step(self, v1: float, v2: float, d1: float, d2: float) -> None:
        """Rod held: each wheel is the first-order motor of pipeline.model.motor, solved exactly."""
        self.x[0], self.x[1] = self.held, 0.0
        mo = self.spec.truth.motor
        for i, (v, d, J) in enumerate(((v1, d1, self.p[J1]), (v2, d2, self.p[J2]))):
            w = self.x[2 + i]
            if d:
                K, tau = self.k_tau[i]
                w_inf = K * v
            else:                       # open circuit: bearing drag only
                w_inf, tau = 0.0, (J / mo.b if mo.b > 0 else math.inf)
            self.x[2 + i] = w_inf + (w - w_inf) * math.exp(-self.dt / tau)


class PtyServer(PtyThread):
    """Serve a :class:`VirtualRig` on a pseudo-terminal from a background thread
    (:class:`~pipeline.vrig.pty.PtyThread`)."""

    thread_name = "virtual-rig"

    def __init__(self, rig: VirtualRig, speed: float = 1.0) -> None:
        if not (speed >= 0 and math.isfinite(speed)):
            raise UserError(f"--speed {speed}: must be a positive number, or 0 for as fast as possible")
        self.rig = rig
        self.speed = speed
        self.dropped = 0
        self._waited: int | None = None
        self.lockstep_waits = 0
        self._pending_reset = False
        self.source: dict[str, Any] = {}     # set by serve_python: a capture's ``source``
        self.rig_id = rig.cfg.rig_id
        super().__init__()

    def reset(self) -> None:
        """Reset the rig's microcontroller at its next period (EEPROM kept; :meth:`VirtualRig.reset`)."""
        self._pending_reset = True

    def _unread(self) -> int:
        return struct.unpack("i", fcntl.ioctl(self.slave, termios.FIONREAD, b"\0\0\0\0"))[0]

    def _read_host(self) -> bytes:
        try:
            return os.read(self.master, 4096)
        except (BlockingIOError, OSError):
            return b""

    def _lockstep(self) -> bytes:
        """Speed 0: the rig's clock runs only as fast as the host answers.

        Once the host has been silent for half the watchdog period of rig time in a
        mode, wait (once per silence) up to ``LOCKSTEP_WAIT_S`` of wall time for its
        next bytes, so a host that is merely slower than the rig is not taken for a
        dead one; a host that stays silent still trips the watchdog.
        """
        fw = self.rig.fw
        silent_us = self.rig.now_us - fw.last_rx_us
        if fw.mode == P.MODE_IDLE or silent_us <= fw.cfg.watchdog_ms * 500 or self._waited == fw.last_rx_us:
            return b""
        self._waited = fw.last_rx_us   # one wait per silence: until the host is heard again
        self.lockstep_waits += 1
        ready, _, _ = select.select([self.master], [], [], LOCKSTEP_WAIT_S)
        return self._read_host() if ready else b""

    def _write_all(self, data: bytes) -> bool:
        view = memoryview(data)
        while view:
            if self._stop.is_set():
                return False
            try:
                n = os.write(self.master, view)
                view = view[n:]
            except BlockingIOError:
                select.select([], [self.master], [], 0.05)
        return True

    def _serve(self) -> None:
        rig, period_s = self.rig, 1.0 / self.rig.cfg.rate_hz
        t0 = time.perf_counter()
        k0 = rig.k
        try:
            while not self._stop.is_set():
                host = b""
                if self.speed == 0:
                    while self._unread() > MAX_AHEAD_BYTES and not self._stop.is_set():
                        time.sleep(0.0002)
                    host = self._lockstep()
                else:
                    wait = t0 + (rig.k - k0) * period_s / self.speed - time.perf_counter()
                    if wait > 0:
                        time.sleep(wait)
                    elif wait < -SLIP_S:
                        t0 -= wait          # fell behind (a stalled process): slip, never burst
                if self._pending_reset:
                    self._pending_reset = False
                    rig.reset()
                rig.period(host + self._read_host())
                lagging = self.speed != 0 and self._unread() > PACED_DROP_BYTES
                for frame, droppable in rig.outbox:
                    if droppable and lagging:
                        self.dropped += 1
                        continue
                    if rig.keep_sent and droppable:
                        rig.sent.append(frame)
                    if not self._write_all(frame):
                        break
                rig.outbox.clear()
        except BaseException as exc:  # reported by close()
            self.error = exc



def serve_python(data: Mapping[str, Any], *, speed: float = 1.0, seed: int | None = None,
                 design_data: Mapping[str, Any] | None = None) -> PtyServer:
    """Start the Python engine for a params mapping; returns the started server (``.path``, ``.source``).

    ``design_data``: the design model its firmware runs with (:func:`spec_from_dict`).
    """
    spec = spec_from_dict(data, seed=seed, design_data=design_data)
    server = PtyServer(VirtualRig(spec), speed=speed).start()
    server.source = {"kind": "virtual_rig", "seed": spec.seed, "speed": speed,
                     "note": "simulated physics behind the rig protocol (rwp rig sim); truth hidden in "
                             "params.yaml virtual_rig"}
    return server
