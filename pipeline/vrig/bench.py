"""The virtual bench: simulated physics behind the rig's serial protocol, on a socket or a pty.

The bench's devices are written once, for both engines: the plant
(:class:`RodAndWheels`: :func:`pipeline.model.plant.step`, RK4 with Karnopp
friction at ``dt``, with a hidden *true* parameter set, params.yaml's
``virtual_rig:`` section over the nominal values, and the held rod's wheels
solved exactly), the simulated operator (:class:`Hands`: raises and holds the
rod for a drop test or a trial and lets go, PROTOCOL.md appendix A, clamps it
for a motor step test), the pulse input on the wheel (:class:`Tachometer`) and
the serving loop (:class:`BenchServer`, on a transport of :mod:`pipeline.vrig.transport`). A firmware side plugs in as a
:class:`BenchEngine`: :class:`PythonEngine` runs the Python firmware model
(:mod:`pipeline.vrig.python_firmware`) once per control period on the rig's own
clock, with the ADC of :func:`pipeline.model.sensor.adc_code` (seeded noise)
and whole PWM counts; :class:`pipeline.vrig.simavr_firmware.FirmwareRig` runs
the compiled sketch in simavr, one millisecond at a time.
:func:`pipeline.vrig.serve.start_bench` builds either from the typed parameters.

``speed`` paces the rig by the wall clock at ``speed`` times real time; 0 runs
as fast as the host drains the link (the rig never gets more than
``MAX_AHEAD_BYTES`` ahead of the reader, so its watchdog still sees the
host's heartbeats on time).
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from pipeline.control.controller import NCS, control_vector, controller_update
from pipeline.errors import UserError
from pipeline.model.params import Faults, Operator, Params  # Operator, Faults: the schema's
from pipeline.model.plant import ADC_NCODES, ADC_NOISE, J1, J2, plant_vector, step
from pipeline.model.sensor import adc_code
from pipeline.rig import protocol as P
from pipeline.vrig.transport import DEFAULT_TRANSPORT, ServerThread
from pipeline.vrig.python_firmware import RigConfig, VirtualFirmware, ms_to_ticks

MAX_AHEAD_BYTES = 256       # speed 0: at most this much unread telemetry on the line (13 frames)
LOCKSTEP_WAIT_S = 0.5       # speed 0: how long the rig waits for a silent host before its watchdog runs on
SLIP_S = 0.02               # paced: a rig this far behind its schedule slips instead of catching up
PACED_DROP_BYTES = 3072     # paced: telemetry is dropped (a SEQ gap) when this much is unread
MICROS_S = 4e-6            # resolution of the Uno's micros() [s]
PULSE_TIMEOUT_S = 0.5       # no pulse this long: the pulse input reads 0 (as the firmware)


@dataclass(frozen=True)
class VirtualRigSpec:
    """Everything that defines a virtual rig: truth, design model, firmware, operator."""

    truth: Params
    design: Params
    cfg: RigConfig
    operator: Operator
    pulses_per_rev: int = 16
    seed: int = 1
    faults: Faults = Faults()


def spec_of(nominal: Params, seed: int | None = None, design: Params | None = None) -> VirtualRigSpec:
    """Build the virtual rig from the parameters (their ``virtual_rig:`` and ``rig:`` sections).

    The seed is ``seed``, else ``virtual_rig.seed``, else ``rig.seed``.
    ``design`` (default ``nominal``) is what its firmware is built with: after an
    identification and retuning, the identified model and tuned estimator, as a
    re-flashed rig would have; the hidden truth always comes from ``nominal``.

    ``virtual_rig.truth`` holds sections (``plant``, ``friction``, ``motor``,
    ``sensor``) that override the nominal values to give the hidden true rig.
    """
    vr = nominal.virtual_rig
    design = nominal if design is None else design
    truth = nominal.truth()
    operator = vr.operator
    cfg = RigConfig.from_params(design, vr.rig_id)
    faults = vr.faults
    if faults.firmware:
        cfg = dataclasses.replace(cfg, fw=tuple(int(x) for x in faults.firmware.split(".")))
    if faults.protocol:
        cfg = dataclasses.replace(cfg, protocol=faults.protocol)
    return VirtualRigSpec(truth=truth, design=design, cfg=cfg, operator=operator, pulses_per_rev=vr.pulses_per_rev,
                          faults=faults, seed=seed if seed is not None else
                          (vr.seed if vr.seed is not None else nominal.rig.seed))


# --------------------------------------------------------------------------- the bench's devices
# What both engines share: the rod and wheels, the operator's hands, the tachometer on the
# wheel and the serving loop. The firmware side (the Python model or the compiled sketch)
# only sees sensor readings and the host's bytes and gives PWM, relays and serial bytes.

class RodAndWheels:
    """The true plant: :func:`pipeline.model.plant.step` while the rod is free, the held-rod
    wheels solved exactly while the operator holds or clamps it.

    The motor drive is one model for both engines: ``v`` is the PWM's mean volts over the
    step (``v_max * duty``, with the relay's sign) and ``d`` the share of the step the board
    conducts (0 while its PWM is 0: open circuit, no current). Averaging over the PWM cycle is
    right here because the wheel's mechanical time constant (``J Ra / (Kt Kv)``, tenths of a
    second) is far longer than a PWM cycle (about 2 ms) and the winding's inductance is
    neglected (docs/model.md); the Python firmware model holds a PWM for a whole control
    period (``d`` 0 or 1), the compiled one may change it inside a 1 ms slice (``d`` between).
    """

    def __init__(self, truth: Params, dt: float) -> None:
        self.p = plant_vector(truth, model="lagrange", wheels="free")
        self.motor = truth.motor
        self.dt = dt
        self.x = np.array([math.pi, 0.0, 0.0, 0.0])   # hanging at rest

    def advance(self, v1: float, v2: float, d1: float, d2: float, held: float | None, n: int,
                each: Any = None) -> None:
        """``n`` steps of ``dt`` with the drive held; ``each(j)`` after step ``j`` (the tachometer)."""
        x, p, dt = self.x, self.p, self.dt
        for j in range(n):
            if held is None:
                step(x, v1, v2, d1, d2, p, dt)
            else:
                self.held_step(held, v1, v2, d1, d2)
            if each is not None:
                each(j)

    def held_step(self, held: float, v1: float, v2: float, d1: float, d2: float) -> None:
        """Rod held at ``held``: each wheel is the first-order motor of pipeline.model.motor, exact.

        Driven a share ``d`` of the step: ``J dw/dt = d (Kt/Ra)(v - Kv w) - b w``.
        """
        self.x[0], self.x[1] = held, 0.0
        mo = self.motor
        for i, (v, d, J) in enumerate(((v1, d1, self.p[J1]), (v2, d2, self.p[J2]))):
            drag = d * mo.Kt * mo.Kv / mo.Ra + mo.b          # [N m s/rad]
            if drag <= 0.0:
                continue                                      # coasting without drag
            w_inf = d * mo.Kt / mo.Ra * v / drag
            self.x[2 + i] = w_inf + (self.x[2 + i] - w_inf) * math.exp(-self.dt * drag / J)


class Hands:
    """The simulated operator's hands on the rod (PROTOCOL.md appendix A), for both engines.

    ``hold`` raises the rod to an angle plus seeded jitter and keeps it still;
    ``prepare`` readies it for a mode: held for a drop or a trial (at the
    operator's default angle unless already held), clamped where it rests for a
    step, or left hanging after ``SIM_FREE``; a drop's release is counted down
    in the engine's own ticks (``count_release``); ``let_go`` takes the hands off.
    """

    def __init__(self, operator: Operator, seed: int) -> None:
        self.operator = operator
        self.rng = np.random.default_rng(seed)
        self.held: float | None = None               # angle the rod is held at [rad]
        self.release_left: int | None = None         # drop: ticks until the operator lets go
        self.pending_release_ms: int | None = None   # SIM_OPERATOR's release time for the next drop
        self.free_step = False                       # SIM_FREE: the next STEP leaves the rod free

    def hold(self, x: np.ndarray, theta_deg: float, jitter_deg: float) -> None:
        self.held = math.radians(theta_deg + jitter_deg * self.rng.standard_normal())
        x[0], x[1] = self.held, 0.0

    def prepare(self, mode: int, x: np.ndarray, ticks_of_ms: Any) -> None:
        """Hands for ``mode`` (DROP, ARMED or STEP); ``ticks_of_ms`` turns the release time into ticks."""
        op = self.operator
        if mode == P.MODE_DROP:
            if self.held is None:
                self.hold(x, op.drop_hold_deg, op.jitter_deg)
            ms = self.pending_release_ms if self.pending_release_ms is not None else op.release_ms
            self.release_left = ticks_of_ms(ms)
        elif mode == P.MODE_ARMED:
            if self.held is None:
                self.hold(x, op.trial_hold_deg, op.jitter_deg)
        elif mode == P.MODE_STEP:
            if self.free_step:                              # SIM_FREE: hanging free, not clamped
                self.held = None
            else:
                self.held, x[1] = float(x[0]), 0.0          # the rod clamped where it is

    def free(self, through_step: bool) -> None:
        """SIM_FREE: hands off now; with ``through_step`` the next STEP swings the rod free."""
        self.let_go()
        self.free_step = through_step

    def let_go(self) -> None:
        self.held = self.release_left = self.pending_release_ms = None
        self.free_step = False

    def count_release(self) -> None:
        """One tick of a drop's hold: let go when the count runs out."""
        if self.release_left is not None:
            self.release_left -= 1
            if self.release_left <= 0:
                self.held, self.release_left = None, None


class Tachometer:
    """The pulse input on the wheel: ``pulses_per_rev`` edges a turn, in either direction."""

    def __init__(self, pulses_per_rev: int) -> None:
        self.step_rad = 2 * math.pi / pulses_per_rev
        self.phase = 0.0                 # wheel angle since the last edge [rad]

    def turn(self, w: float, dt: float) -> float | None:
        """Turn at ``w`` for ``dt``; if an edge passed, how long before the end of ``dt`` [s]."""
        w = abs(w)
        self.phase += w * dt
        if self.phase < self.step_rad:
            return None
        self.phase -= self.step_rad
        return self.phase / w


class BenchEngine:
    """One engine of the bench: its devices (``plant``, ``hands``) and a firmware side.

    The firmware side sees only what a real one would: the ADC's input, the
    tachometer's edges, the host's bytes and its own clock; it gives PWM and
    relay states (which drive :class:`RodAndWheels`) and serial bytes. A
    subclass provides ``tick_s`` (rig time per :meth:`exchange`), ``ticks``,
    ``exchange(host_bytes, reset=...)``, ``wait_for_host(wait)``,
    ``max_ahead_bytes``, ``drops_when_lagging`` and may set ``poll_s``; :class:`BenchServer` serves it.
    """

    plant: RodAndWheels
    hands: Hands
    poll_s = 0.0002                  # speed 0, the reader behind: how often to look again [s]
    lockstep_waits = 0               # speed 0: how often the engine waited for a quiet host

    @property
    def x(self) -> np.ndarray:
        """The plant's state ``(theta, theta_dot, alpha_dot, beta_dot)``."""
        return self.plant.x

    @property
    def operator(self) -> Operator:
        """The simulated operator's settings (the hands' defaults)."""
        return self.hands.operator

    @operator.setter
    def operator(self, operator: Operator) -> None:
        self.hands.operator = operator

    @property
    def held(self) -> float | None:
        return self.hands.held

    @held.setter
    def held(self, angle: float | None) -> None:
        self.hands.held = angle

    def close(self) -> None:
        pass


class PythonEngine(BenchEngine):
    """The Python engine: the bench's devices and the Python firmware model, one control period
    at a time.

    ``period()`` is the whole rig: sample, firmware tick, PWM to volts, plant
    steps. Frames the firmware sends are collected in ``outbox``; ``sent``
    (when ``keep_sent``) keeps every TELEMETRY frame for tests.
    """

    max_ahead_bytes = MAX_AHEAD_BYTES
    drops_when_lagging = True            # paced and behind: TELEMETRY is dropped (a SEQ gap)

    def __init__(self, spec: VirtualRigSpec, keep_sent: bool = False) -> None:
        self.spec = spec
        self.cfg = spec.cfg
        self.dt = spec.design.sim.dt
        self.plant = RodAndWheels(spec.truth, self.dt)
        self.p = self.plant.p
        fl = spec.faults
        self.p[ADC_NOISE] = math.hypot(self.p[ADC_NOISE], fl.adc_noise_counts)
        self.link_rng = np.random.default_rng(spec.seed + 7919)
        self.n_sub = round(1.0 / (self.cfg.rate_hz * self.dt))
        if abs(self.n_sub * self.cfg.rate_hz * self.dt - 1.0) > 1e-9:
            raise UserError(f"control.rate_hz = {self.cfg.rate_hz}: the period must be a whole number "
                            f"of sim.dt = {self.dt} s steps")
        self.period_us = 1_000_000 // self.cfg.rate_hz
        self.tick_s = 1.0 / self.cfg.rate_hz
        self.adc_state = np.array([np.uint64(spec.seed)], dtype=np.uint64)
        self.hands = Hands(spec.operator, spec.seed)
        self.k = 0                                     # control periods since power-up
        self.n_modes = 0
        self.tachs = (Tachometer(spec.pulses_per_rev), Tachometer(spec.pulses_per_rev))
        self.t_pulse = [math.nan, math.nan]
        self.w_pulse = [0.0, 0.0]
        self.outbox: list[tuple[bytes, bool]] = []
        self.keep_sent = keep_sent
        self.sent: list[bytes] = []
        self.eeprom = bytearray(b"\xff" * 1024)        # the ATmega328P's 1 KiB, erased
        self._boot()
        self._warm_up()

    @property
    def ticks(self) -> int:
        return self.k

    def _boot(self) -> None:
        self.fw = VirtualFirmware(self.cfg, self.spec.design, self._sink, now_us=self.now_us,
                                  eeprom=self.eeprom)
        self.fw.on_operator = self._operator_cmd
        self.fw.on_mode = self._mode_changed
        self.fw.on_free = self.hands.free

    def reset(self) -> None:
        """Reset the microcontroller (the reset button, or DTR): RAM lost, EEPROM kept."""
        self.hands.let_go()
        self._boot()

    def _warm_up(self) -> None:
        """Load the compiled plant and controller now, not in the middle of a mode."""
        step(self.x.copy(), 0.0, 0.0, 0.0, 0.0, self.p, self.dt)
        adc_code(self.x[0], self.p, self.adc_state.copy())
        design = self.fw.design
        c = control_vector(design.replace(control=dataclasses.replace(design.control, estimator="fd")), "smc")
        controller_update(np.zeros(NCS), c, 0.0, 0.0, 0.0, 0.0, 0.0)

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
        self.hands.hold(self.x, theta_deg, jitter_deg)
        self.hands.pending_release_ms = release_ms

    def _mode_changed(self, mode: int) -> None:
        if mode != P.MODE_IDLE:
            # A fresh noise stream per mode, so a capture does not depend on how long the rig
            # idled before the command came (repeatable recordings for the pipeline).
            self.n_modes += 1
            self.adc_state[0] = np.uint64((self.spec.seed * 1_000_003 + self.n_modes) % 2**63)
        if mode in (P.MODE_DROP, P.MODE_ARMED, P.MODE_STEP):
            self.hands.prepare(mode, self.x, lambda ms: ms_to_ticks(ms, self.cfg.rate_hz))
        elif mode in (P.MODE_TRIAL, P.MODE_IDLE):
            self.hands.let_go()

    # ------------------------------------------------------------------ physics
    def _pulse_aux(self, motor: int) -> int:
        """The pulse input's speed of wheel ``motor`` [0.1 rad/s], unsigned (as a tachometer)."""
        i = motor - 1
        t = self.k / self.cfg.rate_hz
        if not (t - self.t_pulse[i] <= PULSE_TIMEOUT_S):
            self.w_pulse[i] = 0.0
        return int(round(10.0 * self.w_pulse[i]))

    def _advance_pulses(self, t: float) -> None:
        for i in (0, 1):
            ago = self.tachs[i].turn(self.x[2 + i], self.dt)
            if ago is not None:
                # the edge fell inside the step; the Uno timestamps it with micros() (4 us)
                t_edge = math.floor((t - ago) / MICROS_S) * MICROS_S
                if self.t_pulse[i] == self.t_pulse[i]:
                    self.w_pulse[i] = self.tachs[i].step_rad / (t_edge - self.t_pulse[i])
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
        if fw.mode == P.MODE_DROP:
            self.hands.count_release()
        scale = self.cfg.v_max / self.cfg.pwm_max
        v1, v2 = self._wiring(fw.pwm1 * scale, fw.pwm2 * scale)
        d1, d2 = fw.driven
        self.plant.advance(v1, v2, d1, d2, self.hands.held, self.n_sub,
                           lambda j: self._advance_pulses((self.k * self.n_sub + j + 1) * self.dt))
        self.k += 1

    def exchange(self, host_bytes: bytes = b"", *, reset: bool = False) -> list[tuple[bytes, bool]]:
        """One tick of the bench (:class:`BenchServer`): the frames it sent, and whether each may drop."""
        if reset:
            self.reset()
        self.period(host_bytes)
        out, self.outbox = self.outbox, []
        return out

    def wait_for_host(self, wait: Any) -> bytes:
        """Speed 0: the rig's clock runs only as fast as the host answers.

        Once the host has been silent for half the watchdog period of rig time in a
        mode, wait (once per silence) up to ``LOCKSTEP_WAIT_S`` of wall time for its
        next bytes (``wait(seconds)``), so a host that is merely slower than the rig is
        not taken for a dead one; a host that stays silent still trips the watchdog.
        """
        fw = self.fw
        silent_us = self.now_us - fw.last_rx_us
        if fw.mode == P.MODE_IDLE or silent_us <= fw.cfg.watchdog_ms * 500 or self._waited == fw.last_rx_us:
            return b""
        self._waited = fw.last_rx_us   # one wait per silence: until the host is heard again
        self.lockstep_waits += 1
        return wait(LOCKSTEP_WAIT_S)

    _waited: int | None = None

    def _wiring(self, v1: float, v2: float) -> tuple[float, float]:
        """The volts the motors get: the commanded ones through the faults' relays and wires."""
        fl = self.spec.faults
        v1 = abs(v1) if fl.relay1_stuck else v1
        v2 = abs(v2) if fl.relay2_stuck else v2
        return (-v1 if fl.motor1_reversed else v1), (-v2 if fl.motor2_reversed else v2)


class BenchServer(ServerThread):
    """Serve a bench (either engine) on a transport from a background thread
    (:class:`~pipeline.vrig.transport.ServerThread`: ``transport`` is ``socket``, the
    default on every OS, ``pty``, or a transport object).

    The engine provides ``tick_s`` (rig time per :meth:`exchange`), ``ticks``,
    ``exchange(host_bytes, reset=...)`` (the frames it sent, each with whether it
    may be dropped, or plain bytes that all go), ``wait_for_host(wait)`` (its speed-0 policy for a quiet host),
    ``max_ahead_bytes``, ``drops_when_lagging`` and ``close()``.

    ``speed`` paces the rig's clock at that multiple of the wall clock (a rig that
    falls more than ``SLIP_S`` behind slips, never catches up in a burst: that would
    outrun the host's heartbeats, a false WATCHDOG); 0 runs as fast as the host
    drains the link, at most ``max_ahead_bytes`` ahead of the reader (what the
    transport can tell: a pty exactly, a socket to within its send buffer).
    """

    thread_name = "virtual-rig"

    def __init__(self, rig: Any, speed: float = 1.0, transport: Any = DEFAULT_TRANSPORT) -> None:
        if not (speed >= 0 and math.isfinite(speed)):
            raise UserError(f"--speed {speed}: must be a positive number, or 0 for as fast as possible")
        self.rig = rig
        self.speed = speed
        self.dropped = 0
        self._pending_reset = False
        self._lock = threading.Lock()
        self.source: dict[str, Any] = {}     # set by serve_python / serve_firmware: a capture's ``source``
        self.seed: int | None = None
        self.rig_id = getattr(rig, "rig_id", None) or rig.cfg.rig_id
        try:
            super().__init__(transport)
        except BaseException:
            rig.close()                      # the firmware engine's simulator process
            raise

    @property
    def lockstep_waits(self) -> int:
        return self.rig.lockstep_waits

    def reset(self) -> None:
        """Reset the rig's microcontroller at its next tick (EEPROM kept)."""
        with self._lock:
            self._pending_reset = True

    def _serve(self) -> None:
        rig, line = self.rig, self.transport
        t0 = time.perf_counter()
        k0 = rig.ticks
        try:
            while not self._stop.is_set():
                host = b""
                if self.speed == 0:
                    while line.unread() > rig.max_ahead_bytes and not self._stop.is_set():
                        time.sleep(rig.poll_s)
                    host = rig.wait_for_host(line.wait)
                else:
                    wait = t0 + (rig.ticks - k0) * rig.tick_s / self.speed - time.perf_counter()
                    if wait > 0:
                        time.sleep(wait)
                    elif wait < -SLIP_S:
                        t0 -= wait          # fell behind (a stalled process): slip, never burst
                with self._lock:
                    reset, self._pending_reset = self._pending_reset, False
                out = rig.exchange(host + line.read(), reset=reset)
                if isinstance(out, bytes):      # an engine whose bytes all go (never dropped)
                    out = [(out, False)] if out else []
                lagging = rig.drops_when_lagging and self.speed != 0 and line.unread() > PACED_DROP_BYTES
                for frame, droppable in out:
                    if droppable and lagging:
                        self.dropped += 1
                        continue
                    if droppable and getattr(rig, "keep_sent", False):
                        rig.sent.append(frame)
                    if not line.write_all(frame, self._stop):
                        break
        except BaseException as exc:  # the engine died: the host is told at once (error, and a hang-up)
            self.error = exc
            self.hang_up()

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5)
        self.rig.close()
        super().close()


class PtyServer(BenchServer):
    """The Python engine's bench on a pseudo-terminal (POSIX): a device path that serial
    terminal programs, and the link-fault proxy (:mod:`pipeline.vrig.link_faults`), open."""

    def __init__(self, rig: Any, speed: float = 1.0) -> None:
        super().__init__(rig, speed, transport="pty")


def serve_python(params: Params, *, speed: float = 1.0, seed: int | None = None,
                 design: Params | None = None, transport: Any = DEFAULT_TRANSPORT) -> BenchServer:
    """Start the Python engine for ``params``; returns the started server (``.path``, ``.source``).

    ``design``: the design model its firmware runs with (:func:`spec_of`);
    ``transport``: ``socket`` (default) or ``pty`` (:mod:`pipeline.vrig.transport`).
    """
    spec = spec_of(params, seed=seed, design=design)
    server = BenchServer(PythonEngine(spec), speed=speed, transport=transport).start()
    server.seed = spec.seed
    server.source = {"kind": "virtual_rig", "seed": spec.seed, "speed": speed,
                     "note": "simulated physics behind the rig protocol (rwp rig sim); truth hidden in "
                             "params.yaml virtual_rig"}
    return server
