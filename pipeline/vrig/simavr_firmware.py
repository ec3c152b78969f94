"""The firmware engine of the virtual rig: the compiled sketch in simavr, the physics in Python.

``firmware/build/sim/rwp_sim`` (``make -C firmware sim``) runs
``firmware/build/rwp.elf`` on a simulated ATmega328P at 16 MHz, cycle by
cycle, and exchanges one record per simulated millisecond with
:class:`FirmwareRig` over a pipe (lock-step, so a run is repeatable): the
ADC's input over the millisecond goes in (each conversion samples it when
it starts), the PWM duty and relay state of both motors (time-averaged over
the millisecond) and the UART's bytes come out.
The plant, the operator and the tachometer are the bench's
(:mod:`pipeline.vrig.bench`: :func:`pipeline.model.plant.step`, RK4 + Karnopp at
``sim.dt``, on the *true* parameters; the held rod's wheels exact), and
the ADC of :func:`pipeline.model.sensor.adc_input`, floored by the harness
at the sampling instant (as :func:`~pipeline.model.sensor.adc_code`); volts are
``v_max * duty/255`` with the relay's sign, and a motor whose PWM is 0 is
open-circuited (the PWM board's switch is off: no current).

:class:`FirmwareServer` serves the rig on a transport (a socket, or a pty) with the bench's
loop (:class:`~pipeline.vrig.bench.BenchServer`) (``path``, ``start``, ``close``,
``error``, context manager): everything a host sends goes to the firmware's
UART, except the virtual operator's ``SIM_OPERATOR`` and ``SIM_FREE`` commands, which the
simulated operator here answers itself. To make room for its ``ACK`` the
engine renumbers the rig's frames (``SEQ`` + the number of frames it
inserted, so a telemetry frame the firmware skipped is still a gap) and
names the rig ``VRIG-FW`` in
``HELLO_REPLY``, so hosts know it is virtual. Everything else is the
firmware's own bytes, at the firmware's own pace on a simulated line at the
firmware's own baud rate (simavr's byte time from its UBRR).

``rwp rig sim --engine firmware`` serves one; ``--port sim`` captures use it
when ``rig.engine: firmware`` (or ``--engine firmware``), through
:func:`pipeline.vrig.serve.start_bench`. Truth, operator
and seed come from ``virtual_rig`` as for the Python virtual rig.

The engine runs a checkout's build (``make -C firmware sim``): :func:`firmware_build_dir`
finds it (``RWP_FIRMWARE_BUILD``, else the checkout an editable install runs from, else
``firmware/build`` in the working folder); a package installed without its checkout has none.
"""

from __future__ import annotations

import math
import os
import struct
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import UserError
from pipeline.model.params import Params
from pipeline.model.plant import ADC_Q
from pipeline.model.sensor import adc_input
from pipeline.rig import protocol as P
from pipeline.vrig.bench import BenchEngine, BenchServer, Hands, Operator, RodAndWheels, Tachometer, spec_of
from pipeline.vrig.transport import DEFAULT_TRANSPORT

ROOT = Path(__file__).resolve().parents[2]     # the checkout, when the package runs from one
DEFAULT_ELF = ROOT / "firmware" / "build" / "rwp.elf"            # the checkout's build (benchmarks)
DEFAULT_HARNESS = ROOT / "firmware" / "build" / "sim" / "rwp_sim"
BUILD_ENV = "RWP_FIRMWARE_BUILD"
RIG_ID = "VRIG-FW"           # what the engine announces in HELLO_REPLY (VRIG*: virtual, to hosts)
SLICE_US = 1000              # one exchange with the simulator [us]
F_CPU_HZ = 16_000_000
MAX_AHEAD_BYTES = 1024       # speed 0: at most this much unread output on the line
HOST_LAG_MS = 100            # speed 0: a mode runs at most real time once the host is this quiet
_REQ = struct.Struct("<BBHHHdd")
_REP = struct.Struct("<ffffHBBIIIH")
NO_SAMPLE = 0xFFFF           # reply's adc_code when no conversion started in the slice
_MARK = struct.Struct("<4I")
_SIM_OP_LEN = P.OVERHEAD + P.LENGTHS[P.SIM_OPERATOR]


@dataclass
class Reply:
    """One simulated slice: PWM (signed, -255..255) while driven, driven fraction, UART bytes."""

    duty: tuple[float, float]
    on: tuple[float, float]
    out: bytes
    marks: list[tuple[int, int, int, int]]   # (adc, rig_tick, total, start) [cycles]
    rx_delivered: int
    rx_consumed: int
    queued: int
    adc: int | None = None                   # the code the slice's last conversion sampled


def firmware_build_dir() -> Path:
    """Where the built firmware and its simulator are (``rwp.elf``, ``sim/rwp_sim``).

    ``RWP_FIRMWARE_BUILD`` if set; else the checkout the package runs from (an editable
    install, ``pip install -e .``); else ``firmware/build`` in the working folder (``dvc
    repro`` runs in the checkout, whatever the install).
    """
    env = os.environ.get(BUILD_ENV)
    if env:
        return Path(env)
    if (ROOT / "firmware" / "Makefile").is_file():
        return ROOT / "firmware" / "build"
    return Path.cwd() / "firmware" / "build"


class Simulator:
    """The ``rwp_sim`` process: one :meth:`run` per slice of simulated time.

    ``elf``, ``harness``: default :func:`firmware_build_dir`'s ``rwp.elf`` and ``sim/rwp_sim``.
    """

    def __init__(self, elf: Path | None = None, harness: Path | None = None) -> None:
        build = firmware_build_dir()
        elf = Path(elf) if elf is not None else build / "rwp.elf"
        harness = Path(harness) if harness is not None else build / "sim" / "rwp_sim"
        for path, what in ((harness, "simulator"), (elf, "firmware")):
            if not Path(path).is_file():
                raise UserError(f"{path}: no {what}. The firmware engine needs a checkout's build: "
                                f"`make -C firmware sim` in the checkout (needs firmware/install-deps.sh), "
                                f"then run from the checkout or set {BUILD_ENV} to its firmware/build; "
                                f"or use rig.engine=python")
        self.elf = Path(elf)
        self.proc = subprocess.Popen([str(harness), str(elf)], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=None if os.environ.get("RWP_SIM_STDERR") else subprocess.DEVNULL)

    def run(self, adc: float, data: bytes = b"", us: int = SLICE_US, *, adc_end: float | None = None,
            reset: bool = False, pulse_us: int | None = None) -> Reply:
        """Run ``us`` of simulated time.

        ``adc`` is the ADC's input [counts, before its floor] at the slice's start,
        ``adc_end`` at its end (default: ``adc`` throughout); a conversion that starts
        in between samples the straight line and floors it (an integer ``adc`` is that code).
        """
        pin, out = self.proc.stdin, self.proc.stdout
        pin.write(_REQ.pack(1 if reset else 0, 0 if pulse_us is None else 1, len(data), us, pulse_us or 0,
                            adc, adc if adc_end is None else adc_end) + data)
        pin.flush()
        head = out.read(_REP.size)
        if len(head) != _REP.size:
            raise RuntimeError("rwp_sim stopped")
        d1, o1, d2, o2, n_out, n_marks, status, delivered, consumed, queued, sampled = _REP.unpack(head)
        if status:
            raise RuntimeError("the simulated AVR crashed")
        raw = out.read(n_out)
        mk = out.read(n_marks * _MARK.size)
        marks = [_MARK.unpack_from(mk, i * _MARK.size) for i in range(n_marks)]
        return Reply((d1, d2), (o1, o2), raw, marks, delivered, consumed, queued,
                     None if sampled == NO_SAMPLE else sampled)

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write(_REQ.pack(2, 0, 0, 0, 0, 0.0, 0.0))
                self.proc.stdin.close()
            except (BrokenPipeError, ValueError):
                pass
            try:
                self.proc.wait(timeout=2)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


@dataclass
class Timing:
    """Cycle counts of the control periods, by (mode, law): (adc, rig_tick, total, start mod 2^32)."""

    by_key: dict[tuple[int, int], list[tuple[int, int, int, int]]] = field(default_factory=dict)

    def add(self, mode: int, law: int, marks: list[tuple[int, int, int, int]]) -> None:
        self.by_key.setdefault((mode, law if mode == P.MODE_TRIAL else -1), []).extend(marks)


class FirmwareRig(BenchEngine):
    """The simavr engine of the bench: the compiled firmware on the bench's plant, operator and
    tachometer, advanced one millisecond at a time."""

    def __init__(self, truth: Params, operator: Operator = Operator(), *, seed: int = 1,
                 rig_id: str = RIG_ID, elf: Path | None = None, harness: Path | None = None,
                 record: bool = False, dt: float | None = None, pulses_per_rev: int = 1) -> None:
        self.truth, self.rig_id = truth, rig_id
        self.dt = truth.sim.dt if dt is None else dt
        self.plant = RodAndWheels(truth, self.dt)       # the bench's rod and wheels, hands, tachometer
        self.p = self.plant.p
        self.hands = Hands(operator, seed)
        self.tach = Tachometer(pulses_per_rev)          # on pin 2, on the stepped wheel (else wheel 2)
        self.n_sub = round(SLICE_US * 1e-6 / self.dt)
        if self.n_sub < 1 or abs(self.n_sub * self.dt - SLICE_US * 1e-6) > 1e-12:
            raise UserError(f"sim.dt = {self.dt}: the firmware engine needs 1 ms / sim.dt to be whole")
        self.v_scale = truth.motor.v_max / 255.0       # the supply across the motor at PWM 255 [V]
        self.adc_state = np.array([np.uint64(seed)], dtype=np.uint64)
        self.ms = 0                                     # simulated time [ms]
        self.last_host_ms = 0                           # when the host's bytes last came
        self.hold_for: int | None = None                # the mode the operator holds the rod for
        self.mode = P.MODE_IDLE
        self.law = -1
        self.step_motor = 2
        self.sim = Simulator(elf, harness)
        self._host_hold = bytearray()                   # host bytes that may be a SIM_OPERATOR frame
        self._hold_ms = 0
        self._host_dec = P.Decoder()                    # host frames the firmware will see
        self._fw_dec = P.Decoder()                      # the firmware's frames
        self._inserted = 0
        self._last_seq, self._have_seq = 0, False
        self.fw_skipped = 0                             # frames the firmware numbered but never sent
        self._to_host: list[bytes] = []
        self.timing = Timing()
        self.rx = (0, 0)                                # bytes into the UART, bytes the sketch read
        self.record = record
        self.trace: list[tuple[float, ...]] = []        # (t, theta, thd, ad, bd, v1, v2, mode)
        self.adc_sampled: list[tuple[int, int]] = []    # record: (ms, code) of each slice's last sample

    # the bench's interface (pipeline.vrig.bench.BenchServer)
    tick_s = SLICE_US * 1e-6
    max_ahead_bytes = MAX_AHEAD_BYTES
    drops_when_lagging = False       # the firmware's own bytes, at its own pace, all delivered
    poll_s = 0.0005                  # a slice is 1 ms: a coarser look at a slow reader suffices

    @property
    def ticks(self) -> int:
        return self.ms

    def wait_for_host(self, wait: object) -> bytes:
        """Speed 0: in a mode, no faster than real time once the host has sent nothing for
        ``HOST_LAG_MS`` of rig time (never let its watchdog fire for lack of CPU on the host's
        side; at real time a silent host still meets it)."""
        if self.mode != P.MODE_IDLE and self.ms - self.last_host_ms > HOST_LAG_MS:
            time.sleep(SLICE_US * 1e-6)
        return b""

    # ------------------------------------------------------------------ host side
    def _filter_host(self, data: bytes) -> bytes:
        """The host's bytes for the firmware: SIM_OPERATOR frames cut out and answered here."""
        buf = self._host_hold
        buf += data
        out = bytearray()
        while buf:
            i = buf.find(P.SYNC0)
            if i < 0:
                out += buf
                buf.clear()
                break
            out += buf[:i]
            del buf[:i]
            head = bytes(buf[:4])
            size = _SIM_OP_LEN
            could_be = head == bytes((P.SYNC0, P.SYNC1, _SIM_OP_LEN - P.OVERHEAD, P.SIM_OPERATOR))[:len(head)]
            if not could_be and head == bytes((P.SYNC0, P.SYNC1, 1, P.SIM_FREE))[:len(head)]:
                could_be, size = True, P.OVERHEAD + 1        # SIM_FREE (one byte)
            if could_be and len(buf) < size:
                if self._hold_ms < 20:          # as the firmware's RX gap: never hold a frame longer
                    break
                out += buf
                buf.clear()
                break
            frame = bytes(buf[:size])
            if could_be and len(frame) == size and P.crc16(frame[2:-2]) == frame[-2] | (frame[-1] << 8):
                if frame[3] == P.SIM_FREE:
                    self._free_cmd(frame[4], bool(frame[5] & 1))
                else:
                    self._operator_cmd(frame[4], frame[5:-2])
                del buf[:size]
                continue
            out.append(buf[0])
            del buf[0]
        self._hold_ms = self._hold_ms + 1 if buf else 0
        for f in self._host_dec.feed(bytes(out)):
            if f.msg_type == P.STEP and len(f.payload) == P.LENGTHS[P.STEP]:
                self.step_motor = f.payload[0] if f.payload[0] in (1, 2) else self.step_motor
            elif f.msg_type == P.TRIAL and len(f.payload) == P.LENGTHS[P.TRIAL]:
                self.law = f.payload[0]
            if f.msg_type in (P.DROP, P.STEP, P.TRIAL) and self.mode == P.MODE_IDLE:
                self._prepare(f.msg_type)      # the operator is ready before the command lands
        return bytes(out)

    def _operator_cmd(self, seq: int, payload: bytes) -> None:
        theta_deg, jitter_deg, release_ms = P.unpack(P.SIM_OPERATOR, payload)
        status = P.ACK_OK
        if not (math.isfinite(theta_deg) and math.isfinite(jitter_deg) and jitter_deg >= 0):
            status = P.ACK_BAD_VALUE
        elif self.mode != P.MODE_IDLE:
            status = P.ACK_BUSY
        else:
            self.hands.hold(self.x, theta_deg, jitter_deg)
            self.hands.pending_release_ms = release_ms
        self._inserted += 1
        self._to_host.append(P.encode(P.ACK, self._last_seq + self._inserted,
                                      bytes((P.SIM_OPERATOR, seq, status))))

    def _free_cmd(self, seq: int, through_step: bool) -> None:
        """SIM_FREE: hands off now; with ``through_step`` the next STEP leaves the rod hanging free."""
        status = P.ACK_OK if self.mode == P.MODE_IDLE else P.ACK_BUSY
        if status == P.ACK_OK:
            self.hands.free(through_step)
            self.hold_for = None
        self._inserted += 1
        self._to_host.append(P.encode(P.ACK, self._last_seq + self._inserted,
                                      bytes((P.SIM_FREE, seq, status))))

    def _reframe(self, raw: bytes) -> None:
        """The firmware's frames to the host, renumbered past inserted ones; HELLO_REPLY renamed."""
        for f in self._fw_dec.feed(raw):
            payload = f.payload
            if f.msg_type == P.HELLO_REPLY and len(payload) == P.LENGTHS[P.HELLO_REPLY]:
                payload = payload[:4] + self.rig_id.encode("ascii").ljust(8, b"\0") + payload[12:]
            elif f.msg_type == P.TELEMETRY and len(payload) == P.LENGTHS[P.TELEMETRY]:
                self._on_mode(P.unpack(P.TELEMETRY, payload)[5])
            elif (f.msg_type == P.ACK and len(payload) == 3 and payload[0] in (P.DROP, P.STEP, P.TRIAL)
                  and payload[2] != P.ACK_OK and self.mode == P.MODE_IDLE):
                self._let_go()                  # refused: the operator puts the rod down
            if self._have_seq:
                self.fw_skipped += (f.seq - self._last_seq - 1) & 0xFF
            self._last_seq, self._have_seq = f.seq, True
            self._to_host.append(P.encode(f.msg_type, f.seq + self._inserted, payload))

    # ------------------------------------------------------------------ operator
    def _prepare(self, command: int) -> None:
        """Hold the rod (drop, trial) or clamp it (step) for the command the host sends."""
        self.hold_for = {P.DROP: P.MODE_DROP, P.TRIAL: P.MODE_ARMED}.get(command, P.MODE_STEP)
        self.hands.prepare(self.hold_for, self.x, lambda ms: ms)      # counted in 1 ms slices

    def _let_go(self) -> None:
        self.hands.let_go()
        self.hold_for = None

    def _on_mode(self, mode: int) -> None:
        if mode != self.mode and mode in (P.MODE_TRIAL, P.MODE_IDLE):
            self._let_go()
        self.mode = mode

    # ------------------------------------------------------------------ physics
    def reset(self) -> None:
        """Reset the AVR (the reset button, or DTR on a real Uno)."""
        self.exchange(b"", reset=True)

    def exchange(self, host_bytes: bytes = b"", *, reset: bool = False) -> bytes:
        """One millisecond: host bytes in, ADC sample, firmware, plant; the rig's bytes out."""
        if host_bytes:
            self.last_host_ms = self.ms
        data = self._filter_host(host_bytes)
        if reset:
            self._fw_dec = P.Decoder()
            self._have_seq = False
        # The ADC's input over this millisecond, to first order: theta'' dt^2 / 2 is below 1e-3
        # counts (|theta''| < 16 rad/s^2 at any angle, 12 V on both motors; 18 mrad a count);
        # the harness samples it when a conversion starts, as the AVR's sample-and-hold does.
        adc0 = float(adc_input(self.x[0], self.p, self.adc_state))
        adc1 = adc0 + self.x[1] * SLICE_US * 1e-6 / self.p[ADC_Q]
        w = self.x[1 + self.step_motor] if self.mode == P.MODE_STEP else self.x[3]
        ago = self.tach.turn(w, SLICE_US * 1e-6)     # the tachometer on pin 2: an edge in this slice?
        pulse_us = None if ago is None else min(SLICE_US - 1, int((SLICE_US * 1e-6 - ago) * 1e6))
        r = self.sim.run(adc0, data, adc_end=adc1, reset=reset, pulse_us=pulse_us)
        if self.record and r.adc is not None:
            self.adc_sampled.append((self.ms, r.adc))
        self.rx = (r.rx_delivered, r.rx_consumed)
        self.timing.add(self.mode, self.law, r.marks)
        self._reframe(r.out)
        if self.hold_for == P.MODE_ARMED and (r.on[0] > 0 or r.on[1] > 0):
            self._let_go()                      # the motors push: the operator lets go at once
        self.hands.count_release()
        v1, v2 = r.duty[0] * self.v_scale, r.duty[1] * self.v_scale
        d1, d2 = r.on
        self.plant.advance(v1, v2, d1, d2, self.hands.held, self.n_sub)
        self.ms += 1
        if self.record:
            self.trace.append((self.ms * 1e-3, *self.x, v1 * d1, v2 * d2, self.mode))
        out, self._to_host = b"".join(self._to_host), []
        return out

    def close(self) -> None:
        self.sim.close()


class FirmwareServer(BenchServer):
    """Serve a :class:`FirmwareRig` on a transport (:class:`~pipeline.vrig.bench.BenchServer`;
    ``socket``, the default, or ``pty``, whose line speed is set to 115 200 baud).

    ``speed`` paces simulated time at that multiple of the wall clock (the
    simulator reaches about 3); 0 runs as fast as the host reads the port,
    and, in a mode, no faster than real time once the host has sent nothing
    for ``HOST_LAG_MS`` of rig time (a busy host is not taken for a dead one).
    """

    thread_name = "firmware-rig"

    def __init__(self, rig: FirmwareRig, speed: float = 1.0, transport: Any = DEFAULT_TRANSPORT) -> None:
        super().__init__(rig, speed, transport)
        self.transport.set_line_speed(115200)


def serve_firmware(params: Params, *, speed: float = 1.0, seed: int | None = None,
                   elf: Path | None = None, harness: Path | None = None,
                   record: bool = False, transport: Any = DEFAULT_TRANSPORT) -> FirmwareServer:
    """Start the firmware engine for ``params``; returns the started server (``.path``).

    Truth, operator, seed and tachometer come from ``virtual_rig`` exactly as
    for the Python virtual rig (:func:`pipeline.vrig.bench.spec_of`).
    ``elf``, ``harness``: default :func:`firmware_build_dir`'s. The caller closes the
    server (or uses it as a context manager).
    """
    spec = spec_of(params, seed=seed)
    if spec.faults.active():
        raise UserError(f"virtual_rig.faults ({', '.join(spec.faults.active())}): injected rig faults are "
                        f"modelled by the Python virtual rig only; use --engine python")
    rig = FirmwareRig(spec.truth, spec.operator, seed=spec.seed, record=record, elf=elf,
                      harness=harness, dt=spec.design.sim.dt, pulses_per_rev=spec.pulses_per_rev)
    server = FirmwareServer(rig, speed=speed, transport=transport).start()
    server.seed = spec.seed
    server.source = source_of(server)
    return server


def source_of(server: FirmwareServer) -> dict[str, Any]:
    """Provenance of a port served by the firmware engine (for a capture's ``source``)."""
    from pipeline.atomic_files import sha256

    elf = server.rig.sim.elf
    return {"kind": "virtual_rig", "engine": "firmware", "seed": server.seed, "speed": server.speed,
            "firmware_elf": str(elf), "firmware_sha256": sha256(elf),
            "note": "compiled firmware on a simulated ATmega328P (simavr), Python plant"}
