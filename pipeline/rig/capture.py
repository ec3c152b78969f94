"""Capture a drop test, motor step or trial from a rig (or the virtual rig) into a raw file.

:func:`capture` guides the operator, sends the mode command, streams every
accepted TELEMETRY frame of the mode into a :class:`~pipeline.rig.rawfile.RawWriter`
and finalises it, complete or not, on END, an abort event, a disconnect, a
timeout, a dead rig, a full disk, Ctrl-C or SIGTERM. The sidecar says where the data came from (rig id,
firmware, calibration, rate), what was asked (test parameters) and how the
link did (frames received, lost, rejected).
"""

from __future__ import annotations

import datetime as dt
import math
import sys
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

from tqdm import tqdm

from pipeline import __version__
from pipeline.errors import RigError, UserError, interrupt_word, os_error
from pipeline.atomic_files import hold_signals, library_versions
from pipeline.model.params import Control, Operator, RigDrop, RigStep, RigTrial
from pipeline.rig import protocol as P
from pipeline.rig.link import LinkClosed, RigLink
from pipeline.rig.locks import PortLock
from pipeline.rig.rawfile import RawWriter, unique_path

KINDS = ("drop", "step", "trial")
BAUD = 250000                  # PROTOCOL.md's link rate (the firmware's Serial.begin): exact at 16 MHz
ABORTS = {P.EV_WATCHDOG: "WATCHDOG", P.EV_ANGLE_LIMIT: "ANGLE_LIMIT"}
COLUMN_UNITS = {"seq": "frame sequence number (mod 256)", "tick": "control periods since the mode started (mod 65536)",
                "adc": "raw ADC count of the angle", "pwm1": "signed PWM count, motor 1 (-255..255)",
                "pwm2": "signed PWM count, motor 2", "aux": "step: wheel speed [0.1 rad/s]; trial: thd_hat [mrad/s]",
                "mode": "0 idle, 1 drop, 2 step, 3 armed, 4 trial",
                "flags": "bit 0 motors, bit 1 released, bit 2 pulse input",
                "t_host_s": "host receive time since the command was acknowledged [s]"}


# the schema's defaults (pipeline/model/params.py), the one place they are written
_STEP, _TRIAL, _DROP, _OPERATOR, _CONTROL = RigStep(), RigTrial(), RigDrop(), Operator(), Control()


@dataclass(frozen=True)
class Request:
    """What to capture; the fields a kind does not use are ignored.

    An omitted field takes the schema's default (``rig.step``, ``rig.trial``, ``rig.drop``,
    ``virtual_rig.operator``, ``control``); the stages pass the composed parameters' values.
    """

    kind: str
    duration_s: float
    motor: int = _STEP.motor                 # step
    volts: float = _STEP.volts               # step [V]
    pre_s: float = _STEP.pre_s               # step: 0 V lead-in [s]
    law: str = _TRIAL.controller             # trial
    allocation: str = _CONTROL.allocation
    weight: float = _CONTROL.weight
    gains: tuple[float, ...] = ()            # trial: the law's slots of PROTOCOL.md (controller.GAIN_SLOTS)
    window_deg: float = _TRIAL.window_deg    # trial start window [deg]
    hold_deg: float = _DROP.hold_deg         # virtual operator: where to hold the rod [deg]
    jitter_deg: float = _OPERATOR.jitter_deg  # virtual operator: scatter of the hold angle [deg]
    release_ms: int = _OPERATOR.release_ms   # virtual operator, drop: hold time before letting go [ms]
    arm_timeout_s: float = 60.0    # trial: give up if the rod is not held still by then (rig time)
    estimator: str = _CONTROL.estimator      # trial: fd | kalman | kalman_model (protocol v2)
    est_flags: int = 0             # trial: dead zone, law on the estimate, friction, thdd source
    est_gains: tuple[float, float, float] = (0.0, 0.0, 0.0)  # trial: steady-state gain K
    lp_a: float = _CONTROL.fd_lowpass_a      # trial: fd low-pass coefficient (1 = raw differences)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise UserError(f"capture kind {self.kind!r}: choose one of {', '.join(KINDS)}")
        if not (self.duration_s > 0 and math.isfinite(self.duration_s)):
            raise UserError(f"--duration {self.duration_s}: must be a positive number of seconds")
        if self.duration_ms > 0xFFFFFFFF:   # PROTOCOL.md: duration_ms is a u32
            raise UserError(f"--duration {self.duration_s:g}: above the protocol's limit of "
                            f"{0xFFFFFFFF / 1000:.0f} s (the rig's own limit is lower)")

    @property
    def duration_ms(self) -> int:
        return int(round(self.duration_s * 1000))

    def command(self) -> tuple[int, bytes]:
        if self.kind == "drop":
            return P.DROP, P.pack_drop(self.duration_ms)
        if self.kind == "step":
            if not 0 <= self.pre_s < self.duration_s:
                raise UserError(f"--pre {self.pre_s}: must lie in [0, duration)")
            return P.STEP, P.pack_step(self.motor, self.volts, int(round(self.pre_s * 1000)), self.duration_ms)
        return P.TRIAL, P.pack_trial(self.law, self.allocation, self.weight, self.gains, self.duration_ms,
                                     self.window_deg, self.estimator, self.est_flags, self.est_gains,
                                     self.lp_a)

    def guidance(self) -> tuple[str, str]:
        """What the operator is told before the command, and once it is running."""
        if self.kind == "drop":
            return (f"Raise the rod to horizontal ({self.hold_deg:g} deg from upright) and hold it still.",
                    "Release the rod now (let it swing freely, do not push).")
        if self.kind == "step":
            return (f"Clamp the rod still and keep clear of wheel {self.motor}.",
                    f"Stepping motor {self.motor} to {self.volts:g} V after {self.pre_s:g} s.")
        return (f"Hold the rod still near upright, inside +-{self.window_deg:g} deg.",
                "The trial starts when the rod is still: let go as soon as the motors start.")


def trial_estimator(params: Any) -> dict[str, Any]:
    """The TRIAL's estimator fields (protocol v2) from the Params of the trial.

    ``control.estimator`` and ``control.thdd``; for the Kalman kinds the steady-state
    gain of :func:`pipeline.estimate.loop.fixed_gains` and the ``estimate.*`` update
    rules; for ``fd`` the low-pass coefficient of ``control.fd_cutoff_hz``. Returns
    keyword arguments of :class:`Request`.
    """
    co = params.control
    kind = co.estimator
    lp_a = co.fd_lowpass_a
    if kind == "fd":
        return {"estimator": kind, "est_flags": P.est_flags(False, False, False, co.thdd, co.rest.enabled),
                "est_gains": (0.0, 0.0, 0.0), "lp_a": lp_a}
    from pipeline.estimate.loop import fixed_gains

    g = fixed_gains(params)
    flags = P.est_flags(g.deadzone_rad > 0, g.law_uses_estimate, any(f != 0 for f in g.friction),
                        co.thdd, co.rest.enabled)
    return {"estimator": kind, "est_flags": flags, "est_gains": g.K, "lp_a": lp_a}


@dataclass
class Outcome:
    """How a capture ended; ``problem`` is the one line that says why an incomplete one stopped."""

    path: Path
    complete: bool
    end_reason: str
    received: int
    lost: int
    rejected: int
    events: list[dict[str, Any]] = field(default_factory=list)
    problem: str | None = None
    interrupt: BaseException | None = None   # the Ctrl-C or SIGTERM that cut it, raised by the caller


# how a capture can end, and what each says to the operator when it is not the rig's END
END_WORDS = {
    "interrupted": "Ctrl-C: the rig was stopped",
    "terminated": "SIGTERM: the rig was stopped",
    "disconnected": "the rig's port closed (unplugged, or the rig reset); check the cable and the rig",
    "timeout": "the rig went silent; check the cable and that the rig is powered",
    "not_started": "the rod was never held still inside the start window, so the trial never started; "
                   "hold it still nearer upright and capture again",
    "rig_died": "the rig stopped working mid-capture",
    "disk_full": "the disk is full; free some space",
    "WATCHDOG": "the rig's watchdog stopped it (the host fell silent for too long)",
    "ANGLE_LIMIT": "the rod left the rig's angle window and the rig stopped the motors",
    "idle": "the rig left the mode early",
}
SILENCE_S = 10.0      # no frame for this long (wall time) while a mode runs: the rig is gone (a host
                      # starved on a loaded machine reads late, but reads what came meanwhile)


def utc_stamp(now: dt.datetime | None = None) -> str:
    now = now or dt.datetime.now(dt.timezone.utc)
    return now.strftime("%Y%m%dT%H%M%SZ")


def default_path(out_root: Path, kind: str, rig_id: str) -> Path:
    """``out_root/<kind>/<UTC time>_<rig>.csv``, never an existing name."""
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in rig_id) or "rig"
    return unique_path(Path(out_root) / kind, f"{utc_stamp()}_{safe}")


def hello_meta(h: P.HelloReply) -> dict[str, Any]:
    return {"rig_id": h.rig_id, "firmware": h.firmware, "protocol": h.protocol, "rate_hz": h.rate_hz,
            "calibration": {"adc_bits": h.adc_bits, "rad_per_count": h.rad_per_count,
                            "upright_counts": h.upright_counts,
                            "source": P.CAL_SOURCES.get(h.cal_source, str(h.cal_source))},
            "limits": {"v_max": h.v_max, "window_max_deg": h.window_max_deg, "watchdog_ms": h.watchdog_ms}}


def firmware_mismatch(h: P.HelloReply) -> str | None:
    """Why the rig's firmware is not the one this host was written for (major.minor), or None."""
    host = P.FIRMWARE_VERSION
    if (h.fw_major, h.fw_minor) == host[:2]:
        return None
    return (f"the rig runs firmware {h.firmware}, this host expects {host[0]}.{host[1]}.x: the recording is "
            f"kept and marked so; flash firmware/build/rwp.hex (`rwp rig check` tells more)")


def to_operator(message: str) -> None:
    """Say ``message`` to the operator on stderr: the voice a command gives :func:`capture` (defined
    here, so the capture's loop calls no code of the layer above it)."""
    print(message, file=sys.stderr)


def capture(link: RigLink, hello: P.HelloReply, req: Request, path: Path, source: dict[str, Any],
            *, prompt: Callable[[str], None] | None = None, say: Callable[[str], None] = print,
            progress: bool = True, timeout_margin_s: float = 10.0, live: Any = None,
            pace: float = 1.0, rig_error: Callable[[], BaseException | None] | None = None) -> Outcome:
    """Run one capture and write ``path`` (CSV) and its ``.meta.json``.

    Parameters
    ----------
    link, hello : an open link and its handshake
    req : what to capture
    path : destination CSV (must not exist)
    source : provenance of the port (``{"kind": "virtual_rig", ...}`` or hardware)
    prompt : called with the preparation message; ``input`` waits for Enter,
        None only prints it (the virtual rig's operator needs no prompt)
    live : a :class:`~pipeline.rig.readout.CaptureReadout` (angle, stillness and what the mode
        waits for on one line while the operator acts), or None
    pace : rig seconds per wall second (1 for hardware; a virtual rig's ``--speed``; 0 when the
        rig runs as fast as the host reads): the wall-clock limit is the mode's length at that
        pace plus ``timeout_margin_s``; at 0 only silence (:data:`SILENCE_S`) and the rig's own
        ticks bound it
    rig_error : returns the error that stopped the rig's engine (a virtual rig's), or None while
        it runs: checked at every read, so a dead engine ends the capture at once ("rig_died")

    Ctrl-C and SIGTERM end the capture as ``interrupted`` / ``terminated`` (the rig stopped, the
    rows kept); the caller raises :attr:`Outcome.interrupt` after its own clean-up. A full disk
    ends it as ``disk_full``, the rows written so far kept.
    """
    if req.kind == "trial" and req.law not in P.laws_of((hello.fw_major, hello.fw_minor, hello.fw_patch)):
        raise UserError(f"the rig's firmware {hello.firmware} has no {req.law} law (firmware "
                        f"{'.'.join(map(str, P.LQR_FIRMWARE))} on): flash firmware/build/rwp.hex")
    writer = RawWriter(path, _capture_meta(hello, req, source, say))   # the destination is taken before
                                                                        # the rig or the operator is asked anything
    tqdm.get_lock()                  # tqdm's first bar makes a multiprocessing lock (tenths of a second on a busy
                                     # machine): made now, not while the started mode waits for heartbeats
    running = _start(link, hello, req, writer, prompt=prompt, say=say, rig_error=rig_error)
    t0 = time.monotonic()
    say(running)
    writer.meta["started_utc"] = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
    rd = _Reader(req, hello.rate_hz, t0, live, say, progress)
    problem: str | None = None
    interrupt: BaseException | None = None
    rig_s = req.duration_s + (req.arm_timeout_s if req.kind == "trial" else 0.0)
    wall_limit = rig_s / pace + timeout_margin_s if pace > 0 else math.inf
    try:
        while rd.end_reason is None:
            for r in link.poll():
                if rd.take(r):
                    break
            batch, rd.rows = rd.rows, []     # handed over first: an interrupt never writes a row twice
            writer.write_rows(batch, _counts(link, writer.rows + len(batch)))
            if rd.end_reason is None:
                died = rig_error() if rig_error is not None else None
                now = time.monotonic()
                if died is not None:
                    rd.end_reason, problem = "rig_died", f"the rig stopped working mid-capture ({died})"
                elif now - t0 > wall_limit or now - rd.t_heard > SILENCE_S:
                    rd.end_reason = "timeout"
    except LinkClosed:
        died = rig_error() if rig_error is not None else None
        rd.end_reason = "rig_died" if died is not None else "disconnected"
        if died is not None:
            problem = f"the rig stopped working mid-capture ({died})"
    except KeyboardInterrupt as exc:
        rd.end_reason, interrupt = interrupt_word(exc), exc
    except (OSError, RigError) as exc:      # the raw file's disk (the port's errors are LinkClosed)
        oserr = exc if isinstance(exc, OSError) else getattr(exc, "os_error", None)
        if oserr is None:
            raise
        rd.end_reason = "disk_full"
        problem = str(os_error(oserr, str(path), kept=f"{writer.rows} rows kept"))
    finally:
        if live is not None:
            live.stop()
        rd.bar.close()
        end_reason = rd.end_reason or "error"
        if end_reason not in ("disconnected", "rig_died"):
            try:
                link.send(P.STOP)
            except LinkClosed:
                pass
        ran_out = end_reason == "idle" and rd.last_tick is not None and rd.last_tick + 1 >= rd.n_expected
        complete = end_reason == "END" or ran_out
        with hold_signals():          # a second Ctrl-C or SIGTERM waits for the recording to be finalised
            problem = _finish(writer, link, rd.rows, path, problem, complete, {
                "end_reason": end_reason, "events": rd.events,
                "ended_utc": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
                "last_mode": P.MODE_NAMES[rd.last_mode] if rd.last_mode is not None else None})
    if req.kind == "drop" and not any(e["event"] == "RELEASED" for e in rd.events):
        say("warning: no release detected (the rod never moved more than 2 ADC counts from where it was held)")
    if problem is None and not complete and end_reason in END_WORDS:
        problem = END_WORDS[end_reason]
    return Outcome(path, complete, end_reason, writer.rows, link.lost, link.rejected, rd.events, problem, interrupt)


def _capture_meta(hello: P.HelloReply, req: Request, source: dict[str, Any],
                  say: Callable[[str], None]) -> dict[str, Any]:
    """The sidecar's provenance: the port, the rig's handshake, the request, this host's versions."""
    if source.get("kind") == "hardware" and hello.is_virtual:     # a virtual rig served on a port or URL
        source = {**source, "kind": "virtual_rig", "note": f"{hello.rig_id} says it is virtual (served by rwp rig sim)"}
    meta = {"kind": req.kind, "source": source, **hello_meta(hello), "request": asdict(req),
            "columns": COLUMN_UNITS, "pipeline_version": __version__, "libraries": library_versions()}
    mismatch = firmware_mismatch(hello)
    if mismatch:
        meta["firmware_warning"] = mismatch
        say(f"warning: {mismatch}")
    return meta


def _start(link: RigLink, hello: P.HelloReply, req: Request, writer: RawWriter, *,
           prompt: Callable[[str], None] | None, say: Callable[[str], None],
           rig_error: Callable[[], BaseException | None] | None) -> str:
    """Guide the operator and start the mode; returns what to say while it runs.

    Any failure abandons ``writer`` (nothing is left on disk) and sends STOP where the command may
    have reached the rig before its acknowledgement was lost.
    """
    msg_type, payload = req.command()
    before, running = req.guidance()
    try:
        say(before)
        if prompt is not None:
            prompt("Press Enter when ready (Ctrl-C to cancel) ")
        if hello.is_virtual and req.kind != "step":  # a step clamps the rod where it rests
            st = link.command(P.SIM_OPERATOR, P.pack_sim_operator(req.hold_deg, req.jitter_deg, req.release_ms))
            if st != P.ACK_OK:
                raise UserError(f"virtual rig refused the operator command: {P.ACK_NAMES.get(st, st)}")
        link.reset_counts()
        status = link.command(msg_type, payload)
        if status != P.ACK_OK:
            raise UserError(f"rig refused the {req.kind} command: {P.ACK_NAMES.get(status, status)} "
                            f"(limits: v_max {hello.v_max:g} V, window {hello.window_max_deg:g} deg)")
    except BaseException as exc:
        writer.abandon()
        if isinstance(exc, (UserError, KeyboardInterrupt)):
            try:
                link.send(P.STOP)   # a command may have reached the rig before its ACK was lost
            except LinkClosed:
                pass
        if isinstance(exc, LinkClosed):
            raise RigError(f"the rig's port closed before the {req.kind} started ({exc})") from None
        died = rig_error() if rig_error is not None else None
        if died is not None and isinstance(exc, UserError):
            raise RigError(f"the rig stopped working before the {req.kind} started ({died})") from None
        raise
    return running


class _Reader:
    """The running mode as the host reads it: rows, events, and why it ended (``end_reason``)."""

    def __init__(self, req: Request, rate_hz: float, t0: float, live: Any, say: Callable[[str], None],
                 progress: bool) -> None:
        self.req, self.rate, self.t0, self.live, self.say = req, rate_hz, t0, live, say
        self.n_expected = math.ceil(req.duration_ms * rate_hz / 1000)
        self.bar = tqdm(total=self.n_expected, unit="frame", disable=None if progress else True, desc=req.kind,
                        leave=False, mininterval=0.5)   # disable=None: on a terminal only, never ANSI into a log
        self.rows: list[tuple[Any, ...]] = []
        self.events: list[dict[str, Any]] = []
        self.end_reason: str | None = None
        self.last_tick: int | None = None
        self.last_mode: int | None = None
        self.armed = self.held_back = 0
        self.t_heard = t0

    def take(self, r: Any) -> bool:
        """Handle one received frame; True when the rest of this read's frames are not the mode's."""
        f = r.frame
        self.t_heard = r.t_host
        if f.msg_type == P.TELEMETRY:
            return self._telemetry(r, P.Telemetry.unpack(f.payload))
        if f.msg_type == P.EVENT:
            self._event(r, P.Event.unpack(f.payload))
        return False

    def _telemetry(self, r: Any, t: P.Telemetry) -> bool:
        if t.mode == P.MODE_IDLE:
            self.end_reason = self.end_reason or "idle"
            return True
        self.rows.append((r.frame.seq, t.tick, t.adc, t.pwm1, t.pwm2, t.aux, t.mode, t.flags,
                          round(r.t_host - self.t0, 6)))
        if self.live is not None:
            self.live.on_telemetry(t)
        if t.mode == P.MODE_ARMED:
            self.armed += 1
            if self.armed >= self.req.arm_timeout_s * self.rate:  # in the rig's time, at any --speed
                self.end_reason = "not_started"
                return True
        elif self.live is not None and self.live.waiting:
            self.held_back += 1             # the readout has the line; the bar catches up after
        else:
            self.bar.update(1 + self.held_back)
            self.held_back = 0
            if t.tick >= self.n_expected + self.rate:   # a second of the rig's time past its END
                self.end_reason = "timeout"
                return True
        self.last_tick, self.last_mode = t.tick, t.mode
        return False

    def _event(self, r: Any, ev: P.Event) -> None:
        name = P.EVENT_NAMES.get(ev.code, str(ev.code))
        self.events.append({"event": name, "tick": ev.tick, "t_host_s": round(r.t_host - self.t0, 6)})
        if self.live is not None:
            self.live.on_event(ev.code)
        if ev.code == P.EV_RELEASED:
            self.say("Released: recording the swing.")
        elif ev.code == P.EV_TRIAL_STARTED:
            self.say("Trial started: let go.")
        elif ev.code == P.EV_END:
            self.end_reason = "END"
        elif ev.code in ABORTS:
            self.end_reason = ABORTS[ev.code]


def _finish(writer: RawWriter, link: RigLink, rows: list[tuple], path: Path, problem: str | None,
            complete: bool, extra: dict[str, Any]) -> str | None:
    """Write the last rows and finalise the recording; a full disk keeps the partial pair instead."""
    try:
        if rows:
            writer.write_rows(rows, _counts(link, writer.rows + len(rows)))
        writer.finish(complete, {**_counts(link, writer.rows), "complete": complete, **extra})
    except (OSError, RigError) as exc:
        oserr = exc if isinstance(exc, OSError) else getattr(exc, "os_error", None)
        if oserr is None:
            raise
        writer.close()
        return str(os_error(oserr, str(path), kept=f"the {writer.rows} rows written are kept in {writer.partial.name}; "
                                              f"`rwp capture recover {path.parent}` finalises them"))
    return problem


def _counts(link: RigLink, rows: int) -> dict[str, int]:
    """Link counts since the command; ``frames_received`` is the telemetry rows of the mode."""
    return {"frames_received": rows, "frames_lost": link.lost, "frames_rejected": link.rejected,
            "frames_duplicated": link.duplicates}


# --------------------------------------------------------------------------- ports

@contextmanager
def open_port(path: str, *, timeout_s: float = 0.05, name: str | None = None) -> Iterator[Any]:
    """Open the serial port ``path`` (a rig's, or a virtual bench's socket URL or pty) under its lock.

    Yields the pyserial port; closes it and releases the lock when the block ends.
    ``name`` is what the user asked for (``--port``), for the error message.
    Starting a virtual rig is the caller's business (:mod:`pipeline.vrig`): the host
    side only ever opens a port.
    """
    import serial

    from pipeline.rig.link import open_serial

    lock = PortLock(path)
    try:
        lock.acquire()
        ser = open_serial(path, BAUD, timeout_s)     # a device exclusively: the port's own lock
    except (serial.SerialException, OSError, ValueError, UserError) as exc:
        lock.release()
        if isinstance(exc, UserError):
            raise
        if "exclusively lock" in str(exc):
            raise RigError(f"--port {name or path}: in use by another program (it holds the port's own "
                           f"lock); close it and run again") from None
        raise UserError(f"--port {name or path}: cannot open ({exc}); `rwp ports` lists the ports") from None
    try:
        yield ser
    finally:
        try:
            ser.close()
        finally:
            lock.release()


def wait_enter(message: str) -> None:
    """Wait for Enter on an interactive terminal."""
    sys.stdout.write(message)
    sys.stdout.flush()
    sys.stdin.readline()
