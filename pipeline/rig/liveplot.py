"""``rwp trial --plot``: the rod's angle and the two motor voltages live in a matplotlib window.

Wraps the capture's one-line readout (:class:`~pipeline.rig.readout.CaptureReadout`)
and adds a window redrawn about ``REDRAW_HZ`` times a second with the last
``WINDOW_S`` seconds. Without a display (no ``DISPLAY``/``WAYLAND_DISPLAY``
on Linux, or no interactive matplotlib backend) it says so in one line and
the capture goes on without it.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections import deque

REDRAW_HZ = 10.0
WINDOW_S = 10.0


def display_problem() -> str | None:
    """Why no window can open here, or None."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "no display (DISPLAY is not set)"
    try:
        import matplotlib
    except ImportError:
        return "matplotlib is not installed"
    backend = matplotlib.get_backend().lower()
    if backend in ("agg", "pdf", "svg", "ps", "cairo", "template") or backend.startswith("module://matplotlib_inline"):
        try:
            import matplotlib.pyplot as plt

            plt.switch_backend("TkAgg")
        except Exception as exc:  # no Tk, or it cannot reach the display
            return f"no interactive matplotlib backend ({type(exc).__name__})"
    return None


class LivePlot:
    """The capture's live hook (``capture(..., live=...)``): readout plus a plot window."""

    def __init__(self, inner, rate_hz: float, v_max: float, title: str = "trial") -> None:
        self.inner = inner
        self.rate_hz, self.v_scale = rate_hz, v_max / 255.0
        n = int(WINDOW_S * rate_hz)
        self.t, self.theta, self.v1, self.v2 = (deque(maxlen=n) for _ in range(4))
        self.k = 0
        self._t_draw = -math.inf
        import matplotlib.pyplot as plt

        self.plt = plt
        plt.ion()
        self.fig, (self.ax_th, self.ax_v) = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
        self.fig.canvas.manager.set_window_title(f"rwp {title}")
        (self.l_th,) = self.ax_th.plot([], [], color="k", lw=1.2)
        (self.l_v1,) = self.ax_v.plot([], [], lw=1.0, label="motor 1")
        (self.l_v2,) = self.ax_v.plot([], [], lw=1.0, label="motor 2")
        self.ax_th.set_ylabel("angle [deg]")
        self.ax_v.set_ylabel("V [V]")
        self.ax_v.set_xlabel("t [s]")
        self.ax_v.set_ylim(-v_max * 1.05, v_max * 1.05)
        self.ax_v.legend(loc="upper right", frameon=False)
        for ax in (self.ax_th, self.ax_v):
            ax.grid(True, lw=0.4, alpha=0.5)
        self.fig.tight_layout()
        plt.show(block=False)

    @property
    def waiting(self) -> bool:
        return self.inner.waiting

    def on_telemetry(self, t) -> None:
        self.inner.on_telemetry(t)
        self.t.append(self.k / self.rate_hz)
        self.theta.append(math.degrees(self.inner.theta(t.adc)))
        self.v1.append(t.pwm1 * self.v_scale)
        self.v2.append(t.pwm2 * self.v_scale)
        self.k += 1
        now = time.monotonic()
        if now - self._t_draw >= 1.0 / REDRAW_HZ:
            self._t_draw = now
            self.redraw()

    def redraw(self) -> None:
        if not self.plt.fignum_exists(self.fig.number):
            return                                   # closed by the operator: the capture goes on
        t = list(self.t)
        for line, ys in ((self.l_th, self.theta), (self.l_v1, self.v1), (self.l_v2, self.v2)):
            line.set_data(t, list(ys))
        if t:
            self.ax_th.set_xlim(t[0], max(t[-1], t[0] + 1e-3))
            lo, hi = min(self.theta), max(self.theta)
            pad = max(1.0, 0.1 * (hi - lo))
            self.ax_th.set_ylim(lo - pad, hi + pad)
        self.fig.canvas.draw_idle()
        self.fig.canvas.flush_events()

    def on_event(self, code: int) -> None:
        self.inner.on_event(code)

    def stop(self) -> None:
        self.inner.stop()


def live_for_trial(link, hello, req, *, progress: bool, plot: bool, say=print, reuse: LivePlot | None = None):
    """The capture's live hook for ``rwp trial``: the readout, and the window if asked and possible
    (``reuse``: the previous repeat's window, cleared and kept)."""
    from pipeline.rig.readout import CaptureReadout, Readout

    inner = CaptureReadout(Readout(enabled=progress), hello.rad_per_count, hello.upright_counts, hello.rate_hz,
                           req.kind, window_deg=req.window_deg)
    if not plot:
        return inner
    if reuse is not None:
        reuse.inner, reuse.k = inner, 0
        for d in (reuse.t, reuse.theta, reuse.v1, reuse.v2):
            d.clear()
        return reuse
    why = display_problem()
    if why is not None:
        say(f"rwp: --plot: {why}; continuing without the live plot")
        return inner
    try:
        return LivePlot(inner, hello.rate_hz, hello.v_max, title=f"{req.law} trial")
    except Exception as exc:  # a backend that fails only when the window opens
        say(f"rwp: --plot: cannot open a window ({type(exc).__name__}: {exc}); continuing without it")
        return inner
