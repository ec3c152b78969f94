"""A live one-line readout for the operator: the angle, whether it counts as still, what is awaited.

While a capture, ``rwp rig calibrate`` or ``rwp rig check`` waits on the
operator (hold the rod here, let go, keep it still inside the window), the
line is rewritten about ``RATE_HZ`` times a second on the terminal::

    angle  +90.4 deg  still 0.3/0.5 s  waiting for: the rod still inside +-10 deg (outside)

Stillness is judged as the firmware judges it before a trial (``rig.cpp``,
``RIG_STILL_MS`` / ``RIG_STILL_COUNTS``): every ADC code within
``still_counts`` of the first one of the run, for ``still_ms``. The angle
uses the calibration the rig reported in its handshake.
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass
from typing import TextIO

RATE_HZ = 10.0          # line refreshes per second
STILL_MS = 500          # the firmware's RIG_STILL_MS
STILL_COUNTS = 1        # the firmware's RIG_STILL_COUNTS

# What the capture waits for, by state (the operator's words).
WAITS = {
    "enter": "Enter (hold the rod as asked)",
    "release": "the release (let go of the rod)",
    "window": "the rod still inside +-{window:g} deg",
    "hang": "the rod hanging still",
    "hold": "the rod held still at {target:+g} deg",
    "step": "the step to finish (keep clear of the wheel)",
}


def wait_text(state: str, **fmt: float) -> str:
    """The 'waiting for' words of ``state`` (a key of :data:`WAITS`)."""
    return WAITS[state].format(**fmt)


def readout_text(theta_rad: float, still_s: float, still_need_s: float, state: str,
                 window_deg: float | None = None, target_deg: float | None = None) -> str:
    """The readout line (no terminal control characters)."""
    deg = math.degrees(theta_rad)
    if deg > 180.0:
        deg -= 360.0                     # hanging reads +-180, whichever side the pot is on
    elif deg < -180.0:
        deg += 360.0
    still = still_s >= still_need_s
    stillness = "still" if still else f"still {still_s:.1f}/{still_need_s:.1f} s" if still_s > 0 else "moving"
    what = wait_text(state, window=window_deg or 0.0, target=target_deg or 0.0)
    if state == "enter" and target_deg is not None:
        what = f"Enter (the rod held still at {target_deg:+g} deg)"
    extra = ""
    if state == "window" and window_deg is not None and abs(math.degrees(theta_rad)) > window_deg:
        extra = " (outside)"
    return f"angle {deg:+6.1f} deg  {stillness}  waiting for: {what}{extra}"


class Stillness:
    """The firmware's stillness rule on a stream of ADC codes at ``rate_hz``."""

    def __init__(self, rate_hz: float, still_ms: int = STILL_MS, still_counts: int = STILL_COUNTS) -> None:
        self.rate_hz = rate_hz
        self.need = math.ceil(still_ms * rate_hz / 1000)
        self.still_counts = still_counts
        self.ref: int | None = None
        self.count = 0

    def push(self, adc: int) -> None:
        if self.ref is not None and abs(adc - self.ref) <= self.still_counts:
            self.count += 1
        else:
            self.ref, self.count = adc, 0

    @property
    def still(self) -> bool:
        return self.count >= self.need

    @property
    def still_s(self) -> float:
        return self.count / self.rate_hz

    @property
    def need_s(self) -> float:
        return self.need / self.rate_hz


@dataclass
class Readout:
    """Rewrites one terminal line at most ``RATE_HZ`` times a second; silent when not ``enabled``
    and when its stream (default stderr) is not a terminal (a log gets no control codes)."""

    enabled: bool = True
    stream: TextIO | None = None
    _t_last: float = -math.inf
    _shown: bool = False
    last: str = ""

    def __post_init__(self) -> None:
        out = self.stream or sys.stderr
        isatty = getattr(out, "isatty", None)
        self.enabled = self.enabled and bool(isatty and isatty())

    def show(self, text: str, force: bool = False) -> None:
        self.last = text
        if not self.enabled:
            return
        now = time.monotonic()
        if not force and now - self._t_last < 1.0 / RATE_HZ:
            return
        self._t_last = now
        out = self.stream or sys.stderr
        out.write("\r\x1b[2K" + text)
        out.flush()
        self._shown = True

    def clear(self) -> None:
        """End the line (before any other message, and when the wait is over)."""
        if self.enabled and self._shown:
            out = self.stream or sys.stderr
            out.write("\r\x1b[2K")
            out.flush()
        self._shown = False


class CaptureReadout:
    """The readout of one capture: which wait the rig's mode is in, from its telemetry and events.

    ``drop``: from the command until ``RELEASED``, the release; ``trial``: while armed, the rod
    still inside the start window. Nothing while the mode itself runs (the progress bar does).
    """

    def __init__(self, readout: Readout, rad_per_count: float, upright_counts: float, rate_hz: float,
                 kind: str, window_deg: float = 10.0) -> None:
        self.readout, self.kind, self.window_deg = readout, kind, window_deg
        self.rpc, self.up = rad_per_count, upright_counts
        self.still = Stillness(rate_hz)
        self.waiting = kind in ("drop", "trial")

    def theta(self, adc: int) -> float:
        return (adc - self.up) * self.rpc

    def on_telemetry(self, t) -> None:
        """One TELEMETRY (:class:`~pipeline.rig.protocol.Telemetry`)."""
        from pipeline.rig import protocol as P

        adc, mode = t.adc, t.mode
        self.still.push(adc)
        if not self.waiting:
            return
        if self.kind == "trial" and mode != P.MODE_ARMED:
            return
        state = "release" if self.kind == "drop" else "window"
        self.readout.show(readout_text(self.theta(adc), self.still.still_s, self.still.need_s, state,
                                       window_deg=self.window_deg))

    def on_event(self, code: int) -> None:
        from pipeline.rig import protocol as P

        if code in (P.EV_RELEASED, P.EV_TRIAL_STARTED, P.EV_END, P.EV_ANGLE_LIMIT, P.EV_WATCHDOG):
            self.stop()

    def stop(self) -> None:
        self.waiting = False
        self.readout.clear()


def enter_pressed(stdin: TextIO) -> bool:
    """Whether Enter was pressed (its line read), without waiting: ``select`` on the stream where
    it works on one (POSIX), the console's key buffer on Windows (``select`` takes sockets only)."""
    if os.name == "nt" and stdin is sys.stdin:
        import msvcrt

        while msvcrt.kbhit():
            if msvcrt.getwch() in "\r\n":
                return True
        return False
    import select

    ready, _, _ = select.select([stdin], [], [], 0.0)
    if ready:
        stdin.readline()
    return bool(ready)


def live_wait(link, hello, readout: Readout, state: str, *, until_still: bool = False,
              until_enter: bool = False, timeout_s: float | None = None, target_deg: float | None = None,
              stdin: TextIO | None = None, still_ms: int = STILL_MS) -> list[int]:
    """Read idle telemetry, showing the readout, until the rod is still and/or Enter is pressed.

    Returns the ADC codes read meanwhile. ``timeout_s`` counts the rig's time (its
    telemetry), so a virtual rig at any ``--speed`` waits as long as a real one.
    """
    from pipeline.rig import protocol as P

    still = Stillness(hello.rate_hz, still_ms)
    codes: list[int] = []
    stdin = stdin or sys.stdin
    limit = None if timeout_s is None else timeout_s * hello.rate_hz
    try:
        while True:
            for r in link.poll():
                if r.frame.msg_type == P.TELEMETRY:
                    t = P.Telemetry.unpack(r.frame.payload)
                    codes.append(t.adc)
                    still.push(t.adc)
                    readout.show(readout_text((t.adc - hello.upright_counts) * hello.rad_per_count,
                                              still.still_s, still.need_s, state, target_deg=target_deg))
            if until_still and still.still and not until_enter:
                return codes
            if until_enter and enter_pressed(stdin):
                return codes
            if limit is not None and len(codes) >= limit:
                return codes
    finally:
        readout.clear()


def capture_live(link, hello, req, enabled: bool = True):
    """``(CaptureReadout, prompt)`` for one capture: the readout of its waits, and an Enter prompt
    that shows the angle live while the operator gets the rod into place."""
    readout = Readout(enabled=enabled)
    live = CaptureReadout(readout, hello.rad_per_count, hello.upright_counts, hello.rate_hz, req.kind,
                          window_deg=req.window_deg)
    target = req.hold_deg if req.kind == "drop" else None

    def prompt(message: str) -> None:
        sys.stderr.write(message + "\n")
        if not enabled:
            sys.stdin.readline()
            return
        live_wait(link, hello, readout, "enter", until_enter=True, target_deg=target)

    return live, prompt
