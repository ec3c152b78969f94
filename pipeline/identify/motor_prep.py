"""A voltage step prepared for the motor fit: the step located, the speed sensor read, first guesses.

A recording of one step ``V0 -> V1`` (``t_s`` [s], ``voltage_V`` [V], ``omega_rad_s``
[rad/s]) becomes a :class:`Step`: the first sample at the new voltage, the speed
before, the high-frequency noise, a pulse tachometer recognised from its hold times
(the mean speed over each pulse interval), the samples the fit uses, and guesses of
``K``, ``tau`` and the dead time from the 5% and 63% rise times. A step whose speed
falls against it is cut where it falls (a slip, a brown-out or a corrupt log), or, when
the speed was still rising fast at the peak, read as a speed sensor that loses counts
above a ceiling (:mod:`pipeline.identify.motor_ceiling`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pipeline.errors import UserError
from pipeline.identify.fit_recordings import Recording
from pipeline.identify.motor_findings import MotorFinding
from pipeline.model.params import IdentifyMotor as MotorSettings

@dataclass
class Step:
    """One step response prepared for the fit."""

    rec: Recording
    t_s: np.ndarray          # [s]
    omega: np.ndarray        # [rad/s]
    t_step: float            # first sample at the new voltage [s]
    v_before: float          # [V]
    v_after: float           # [V]
    noise: float             # high-frequency speed noise [rad/s, 1 sigma]
    w0: float                # guess: speed before [rad/s]
    K: float                 # guesses
    tau: float
    dead: float
    used: np.ndarray = None  # type: ignore[assignment]  # samples in the fit: prepare_step sets it
    interval: np.ndarray | None = None   # pulse tachometer: each sample's pulse interval [s]
    edge_lag: float = 0.0                # pulse tachometer: mean lag of a sample behind its pulse [s]
    step_rad: float | None = None        # pulse tachometer: angle between pulses [rad]
    t_cut: float | None = None           # speed falls after this [s]
    plateau: float | None = None         # saturating sensor's plateau [rad/s]
    peak: float | None = None            # the reading where it collapsed while still rising [rad/s]
    near_ceiling: float | None = None    # a genuine plateau this close below a sensor ceiling [rad/s]
    findings: list[MotorFinding] = field(default_factory=list)   # what its preparation found (a cut, a plateau)

    @property
    def name(self) -> str:
        return str(self.rec.path)

    @property
    def dt(self) -> float:
        return float(np.median(np.diff(self.t_s)))


# ----------------------------------------------------------------------------- preparation
def smooth(x: np.ndarray, width: int) -> np.ndarray:
    from scipy.ndimage import median_filter

    smoothed: np.ndarray = median_filter(x, size=max(1, width), mode="nearest")
    return smoothed


def hf_noise(w: np.ndarray) -> float:
    """Sample-to-sample noise [1 sigma] from the median absolute second difference (robust to the trend)."""
    if w.size < 5:
        return 0.0
    d2 = np.diff(w, 2)
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6))


def pulse_angle(t: np.ndarray, w: np.ndarray) -> float | None:
    """A pulse tachometer's angle per pulse [rad], from how long each reading is held, or None.

    A reading ``w_j`` that replaces one held since the sample of the last change
    is ``step_rad / T_j`` with ``T_j`` the time between the two pulses, which the
    hold shows to a sample: ``step_rad ~ w_j (t_j - t_i)``. Held for at least four
    samples (a quarter-sample precision or better), in at least five places.
    """
    change = np.flatnonzero(np.diff(w) != 0) + 1
    if change.size < 6:
        return None
    gaps = np.diff(t[change])
    dt = float(np.median(np.diff(t)))
    vals = w[change[1:]]
    ok = (gaps >= 4 * dt) & (np.abs(vals) > 0) & (np.abs(w[change[:-1]]) > 0)
    if np.count_nonzero(ok) < 5:
        return None
    # At speed a reading can repeat because the pulse timer's quantum gives it the same value; the
    # ten slowest readings are held for want of a pulse.
    idx = np.flatnonzero(ok)
    slow = idx[np.argsort(np.abs(vals[idx]))[:10]]
    return float(np.median(np.abs(vals[slow]) * gaps[slow]))


RISING = 0.45    # a rise whose slope 2 bands below its top is over 0.45 of its slope 8 bands below (a lag's: 1/4)


class CollapsedStep(UserError):
    """A step whose reading collapses while the wheel still speeds up, too early to fit alone.

    Carries the prepared :class:`Step` (cut at its peak): with other steps that stop at the
    same reading it is a sensor's ceiling, and the rise below it can still be used.
    """

    def __init__(self, message: str, step: "Step"):
        super().__init__(message)
        self.step = step


def arrival_slope(t: np.ndarray, sm: np.ndarray, top: float, band: float, width: int = 0) -> float:
    """How a smoothed rise ``sm`` arrives at ``top``: its slope at ``2 band`` below it over its slope at ``8 band``.

    A lag approaching its steady speed slows in proportion to the distance left (the slope
    is ``distance / tau``): about 1/4. A sensor that stops the reading, or loses counts,
    cuts the rise off while it still climbs at its own pace: near 1. Each slope is a
    straight line through the rise's samples within ``band`` of that depth (at least five
    noise sigmas wide, so the noise barely tilts it); 0 when the rise is too short to tell.
    """
    end = int(np.argmax(sm >= top - band))          # the rise: up to its first arrival within a band of the top

    def slope_at(depth: float) -> float | None:
        level = top - depth
        pick = np.flatnonzero(np.abs(sm[:end + 1] - level) <= band)
        if pick.size < 3 or np.ptp(t[pick]) <= 0:
            return None
        slope = float(np.polyfit(t[pick], sm[pick], 1)[0])
        return slope if slope > 0 else None

    near, far = slope_at(2 * band), slope_at(8 * band)
    if near is None or far is None:
        return 0.0
    return near / far


def _voltage_step(t: np.ndarray, v: np.ndarray, path: object) -> tuple[int, float, float]:
    """The step's first sample and the voltages before and after it [V]; refuses anything but one step."""
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
        raise UserError(f"{path}: t or voltage holds a blank or non-number")
    dv = np.abs(v - v[0])
    if dv.max() < 1e-6 * max(1.0, abs(v[0])):
        raise UserError(f"{path}: the voltage never changes (no step to fit)")
    k_s = int(np.argmax(dv > 0.5 * dv.max()))
    if k_s < 3:
        raise UserError(f"{path}: the step is at sample {k_s}: record at least a few samples before it")
    v_before = float(np.median(v[:k_s]))
    v_after = float(np.median(v[k_s:]))
    if np.max(np.abs(v[k_s:] - v_after)) > 0.05 * abs(v_after - v_before) + 1e-9:
        raise UserError(f"{path}: the voltage is not one step (it changes again after t = {t[k_s]:.6g} s)")
    if v_after == 0.0:
        raise UserError(f"{path}: the step ends at 0 V: K cannot be found from a step to zero")
    return k_s, v_before, v_after


def _cut_fall(s: Step, post: np.ndarray, sm: np.ndarray, sign: float, k_below: int, rise: float,
              width: int) -> tuple[int, bool]:
    """Where a fall against the step is cut (``s.t_cut``, a finding in ``s.findings``): the last kept
    index into ``post``, and whether the reading collapsed while still rising (a sensor's ceiling)."""
    t = s.t_s
    k_peak = int(np.argmax(sm[:k_below + 1]))
    s.t_cut = float(t[post[k_peak]])
    low = float(sign * np.min(sm[k_below:]))
    band = max(5 * s.noise, 0.005 * rise)
    rising = arrival_slope(t[post[:k_peak + 1]], sm[:k_peak + 1], float(sm[k_peak]), band, width)
    collapse = rising > RISING
    if collapse:
        # Still speeding up when the reading turned: the wheel did not slow (a lag would roll over).
        s.peak = float(sign * sm[k_peak])
        cut = int(np.argmax(sm[:k_peak + 1] >= sm[k_peak] - 2 * band))
        k_peak = max(cut - 2 * width, 1)
        s.t_cut = float(t[post[k_peak]])
        s.findings.append(MotorFinding("reading_collapses", s.name, {
            "peak_rad_s": s.peak, "to_rad_s": low, "arrival_slope": rising, "t_cut_s": s.t_cut}))
    else:
        s.findings.append(MotorFinding("speed_falls", s.name, {
            "from_rad_s": float(sign * sm[k_peak]), "to_rad_s": low, "t_cut_s": s.t_cut}))
    return k_peak, collapse


def prepare_step(rec: Recording, settings: MotorSettings = MotorSettings()) -> Step:
    """Locate the step, read the sensor, cut a fall, guess ``K``, ``tau``, dead time.

    Raises
    ------
    UserError
        No voltage step, no response to it, or a recording that ends (or whose
        speed falls) before the wheel settles.
    """
    t, v, w = rec.t_s, rec.columns["voltage_V"], rec.columns["omega_rad_s"]
    path = rec.path
    k_s, v_before, v_after = _voltage_step(t, v, path)
    finite = np.isfinite(w)
    if np.count_nonzero(finite[k_s:]) < 10:
        raise UserError(f"{path}: omega has fewer than 10 readings after the step")
    w0 = float(np.median(w[:k_s][finite[:k_s]])) if finite[:k_s].any() else 0.0
    step_rad = pulse_angle(t[finite], w[finite])
    s = Step(rec=rec, t_s=t, omega=w, t_step=float(t[k_s]), v_before=v_before, v_after=v_after,
             noise=0.0, w0=w0, K=0.0, tau=0.0, dead=0.0, step_rad=step_rad)
    used = finite.copy()
    dt = s.dt
    if step_rad is not None:
        # Only a sample with a new reading says something new; one at 0 after the step has no pulse pair yet.
        fresh = np.concatenate([[True], np.diff(w) != 0])
        after = t >= s.t_step
        used &= ~after | (fresh & (w != 0))
        s.interval = np.where(after & used & (w != 0), step_rad / np.where(w != 0, np.abs(w), 1.0), 0.0)
        s.edge_lag = dt / 2           # the pulse fell somewhere in the sample period before the reading
    post = np.flatnonzero(used & (t >= s.t_step))
    w_post = w[post]
    s.noise = hf_noise(w_post[w_post.size // 2:])
    end_guess = float(np.median(w_post[int(0.9 * w_post.size):]))
    sign = 1.0 if end_guess >= w0 else -1.0
    # A fall against the step: the smoothed speed drops from its running extreme by over a tenth of the
    # rise (and 8 sigma of the noise); the step is cut at that extreme.
    width = max(5, post.size // 200)
    sm = sign * smooth(w_post, width)
    run = np.maximum.accumulate(sm)
    rise = max(run[-1] - sign * w0, 1e-12)
    threshold = max(0.1 * rise, 8 * s.noise)
    below = np.flatnonzero(run - sm > threshold)
    collapse = False
    if below.size:
        k_peak, collapse = _cut_fall(s, post, sm, sign, below[0], rise, width)
        used &= t <= s.t_cut
        post = post[:k_peak + 1]
        w_post = w[post]
    s.used = used
    change = float(np.median(w_post[int(0.9 * w_post.size):])) - w0
    if abs(change) < max(5 * s.noise, 1e-9 + 1e-6 * abs(w0)):
        raise UserError(f"{path}: the wheel does not respond to the step (speed changes by "
                        f"{change:.3g} rad/s against noise of {s.noise:.3g} rad/s)")
    frac = (w_post - w0) / change
    t_post = t[post]
    k5 = int(np.argmax(frac > 0.05))
    k63 = int(np.argmax(frac > 1 - math.exp(-1)))
    tau = max((t_post[k63] - t_post[k5]) / (1 - 0.0513), dt)
    dead = max(t_post[k5] - s.t_step - 0.0513 * tau, 0.0)
    after = t_post[-1] - s.t_step - dead
    s.K, s.tau, s.dead = (w0 + change) / v_after, float(tau), float(dead)
    if after < settings.min_settle_taus * tau:
        why = "its speed falls" if s.t_cut is not None else "the recording ends"
        message = (f"{path}: {why} {after:.3g} s after the step, before the wheel settles "
                   f"(time constant about {tau:.3g} s; record at least {settings.min_settle_taus:g} time constants)")
        if collapse:
            raise CollapsedStep(message + f": the reading collapsed at {s.peak:.4g} rad/s while still rising (a "
                                "speed sensor that loses counts above it, or a corrupt log)", s)
        raise UserError(message)
    return s

