"""Capture a drop test, motor step or trial from a rig (or the virtual rig) into a raw file.

:func:`capture` guides the operator, sends the mode command, streams every
accepted TELEMETRY frame of the mode into a :class:`~pipeline.rig.rawfile.RawWriter`
and finalises it, complete or not, on END, an abort event, a disconnect, a
timeout or Ctrl-C. The sidecar says where the data came from (rig id,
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
from pipeline.errors import UserError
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


@dataclass(frozen=True)
class Request:
    """What to capture; the fields a kind does not use are ignored."""

    kind: str
    duration_s: float
    motor: int = 2                 # step
    volts: float = 6.0             # step [V]
    pre_s: float = 1.0             # step: 0 V lead-in [s]
    law: str = "smc"               # trial
    allocation: str = "equal_torque"
    weight: float = 0.5
    gains: tuple[float, ...] = ()  # trial: the law's slots of PROTOCOL.md
    window_deg: float = 10.0       # trial start window [deg]
    hold_deg: float = 90.0         # virtual operator: where to hold the rod [deg]
    jitter_deg: float = 0.5        # virtual operator: scatter of the hold angle [deg]
    release_ms: int = 1000         # virtual operator, drop: hold time before letting go [ms]
    arm_timeout_s: float = 60.0    # trial: give up if the rod is not held still by then (rig time)
    estimator: str = "fd"          # trial: fd | kalman | kalman_model (protocol v2)
    est_flags: int = 0             # trial: dead zone, law on the estimate, friction, thdd source
    est_gains: tuple[float, float, float] = (0.0, 0.0, 0.0)  # trial: steady-state gain K
    lp_a: float = 1.0              # trial: fd low-pass coefficient (1 = raw differences)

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
    co, est = params.control, params.estimate
    kind = co.estimator
    lp_a = 1.0 if co.fd_cutoff_hz <= 0 else 1.0 - math.exp(-2 * math.pi * co.fd_cutoff_hz / co.rate_hz)
    if kind == "fd":
        return {"estimator": kind, "est_flags": P.est_flags(False, False, False, co.thdd, co.rest.enabled),
                "est_gains": (0.0, 0.0, 0.0), "lp_a": lp_a}
    from pipeline.estimate.loop import fixed_gains

    g = fixed_gains(params)
    flags = P.est_flags(g["deadzone_rad"] > 0, g["law_uses_estimate"], any(f != 0 for f in g["friction"]),
                        co.thdd, co.rest.enabled)
    return {"estimator": kind, "est_flags": flags, "est_gains": tuple(float(k) for k in g["K"]), "lp_a": lp_a}


@dataclass
class Outcome:
    """How a capture ended."""

    path: Path
    complete: bool
    end_reason: str
    received: int
    lost: int
    rejected: int
    events: list[dict[str, Any]] = field(default_factory=list)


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


def is_virtual(h: P.HelloReply) -> bool:
    return h.rig_id.startswith("VRIG")


def capture(link: RigLink, hello: P.HelloReply, req: Request, path: Path, source: dict[str, Any],
            *, prompt: Callable[[str], None] | None = None, say: Callable[[str], None] = print,
            progress: bool = True, timeout_margin_s: float = 10.0, live: Any = None) -> Outcome:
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
    """
    msg_type, payload = req.command()
    if source.get("kind") == "hardware" and is_virtual(hello):     # a virtual rig served on a port or URL
        source = {**source, "kind": "virtual_rig", "note": f"{hello.rig_id} says it is virtual (served by rwp rig sim)"}
    meta = {"kind": req.kind, "source": source, **hello_meta(hello), "request": asdict(req),
            "columns": COLUMN_UNITS, "pipeline_version": __version__}
    writer = RawWriter(path, meta)   # the destination is taken before the rig or the operator is asked anything
    tqdm.get_lock()                  # tqdm's first bar makes a multiprocessing lock (tenths of a second on a busy
                                     # machine): made now, not while the started mode waits for heartbeats
    before, running = req.guidance()
    try:
        say(before)
        if prompt is not None:
            prompt("Press Enter when ready (Ctrl-C to cancel) ")
        if is_virtual(hello) and req.kind != "step":  # a step clamps the rod where it rests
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
            raise UserError(f"the rig's port closed before the {req.kind} started ({exc})") from None
        raise
    t0 = time.monotonic()
    say(running)
    writer.meta["started_utc"] = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
    n_expected = math.ceil(req.duration_ms * hello.rate_hz / 1000)
    rate = hello.rate_hz
    events: list[dict[str, Any]] = []
    end_reason, last_tick, last_mode = None, None, None
    armed = held_back = 0
    wall_limit = (req.duration_s + timeout_margin_s + (req.arm_timeout_s if req.kind == "trial" else 0.0))
    bar = tqdm(total=n_expected, unit="frame", disable=None if progress else True, desc=req.kind, leave=False,
               mininterval=0.5)   # disable=None: on a terminal only, never ANSI codes into a log
    rows: list[tuple] = []
    try:
        while end_reason is None:
            for r in link.poll():
                f = r.frame
                if f.msg_type == P.TELEMETRY:
                    t = P.Telemetry.unpack(f.payload)
                    if t.mode == P.MODE_IDLE:
                        end_reason = end_reason or "idle"
                        break
                    rows.append((f.seq, t.tick, t.adc, t.pwm1, t.pwm2, t.aux, t.mode, t.flags,
                                 round(r.t_host - t0, 6)))
                    if live is not None:
                        live.on_telemetry(t)
                    if live is not None and live.waiting:
                        held_back += 1             # the readout has the line; the bar catches up after
                    elif t.mode != P.MODE_ARMED:
                        bar.update(1 + held_back)
                        held_back = 0
                    else:
                        armed += 1
                        if armed >= req.arm_timeout_s * rate:  # in the rig's time, at any --speed
                            end_reason = "not_started"
                            break
                    last_tick, last_mode = t.tick, t.mode
                elif f.msg_type == P.EVENT:
                    ev = P.Event.unpack(f.payload)
                    name = P.EVENT_NAMES.get(ev.code, str(ev.code))
                    events.append({"event": name, "tick": ev.tick, "t_host_s": round(r.t_host - t0, 6)})
                    if live is not None:
                        live.on_event(ev.code)
                    if ev.code == P.EV_RELEASED:
                        say("Released: recording the swing.")
                    elif ev.code == P.EV_TRIAL_STARTED:
                        say("Trial started: let go.")
                    elif ev.code == P.EV_END:
                        end_reason = "END"
                    elif ev.code in ABORTS:
                        end_reason = ABORTS[ev.code]
            batch, rows = rows, []     # handed over first: an interrupt never writes a row twice
            writer.write_rows(batch, _counts(link, writer.rows + len(batch)))
            if end_reason is None and time.monotonic() - t0 > wall_limit:
                end_reason = "timeout"
    except LinkClosed:
        end_reason = "disconnected"
    except KeyboardInterrupt:
        end_reason = "interrupted"
    finally:
        if live is not None:
            live.stop()
        bar.close()
        if rows:
            writer.write_rows(rows, _counts(link, writer.rows + len(rows)))
        if end_reason is None:
            end_reason = "error"
        if end_reason != "disconnected":
            try:
                link.send(P.STOP)
            except LinkClosed:
                pass
        ran_out = end_reason == "idle" and last_tick is not None and last_tick + 1 >= n_expected
        complete = end_reason == "END" or ran_out
        extra = {**_counts(link, writer.rows), "complete": complete, "end_reason": end_reason, "events": events,
                 "ended_utc": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
                 "last_mode": P.MODE_NAMES[last_mode] if last_mode is not None else None}
        writer.finish(complete, extra)
    if req.kind == "drop" and not any(e["event"] == "RELEASED" for e in events):
        say("warning: no release detected (the rod never moved more than 2 ADC counts from where it was held)")
    return Outcome(path, complete, end_reason, writer.rows, link.lost, link.rejected, events)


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
        ser = open_serial(path, BAUD, timeout_s)
    except (serial.SerialException, OSError, ValueError, UserError) as exc:
        lock.release()
        if isinstance(exc, UserError):
            raise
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
