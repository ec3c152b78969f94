"""From a raw free-swing recording to the fit's window and data-driven initial guesses.

A recording may start with the rod held still (a drop test: the release is
where the hold ends), carried by hand (the free swing starts at the first
turning point, where the hand lets go), or already swinging (the free swing
starts at the first sample); it may end at rest or still swinging. The window
starts there and runs to the end, or to just after the rod settles.

Nothing here knows the answer: the angle quantum comes from the sidecar or the
data, the swings from the centre crossings, ``G/I`` from the half periods
(corrected for amplitude with the pendulum's elliptic integral), and the
friction ratios from how the amplitude decrement per half swing grows with the
amplitude (docs/model.md section 3): a constant for Coulomb friction, linear for
viscous, quadratic for aerodynamic drag.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ellipk

from pipeline.errors import UserError
from pipeline.identify.fit_recordings import Recording, angle_quantum

MIN_SWINGS = 2.0      # full swings (periods) a fit needs: fewer cannot separate G/I from the decay


@dataclass(frozen=True)
class DropWindow:
    """One free swing prepared for the fit: the samples used and first guesses."""

    rec: Recording
    t_s: np.ndarray           # window times [s]
    theta_rad: np.ndarray     # window angles as recorded [rad]
    quantum_rad: float        # angle sensor step (0 if not quantised) [rad]
    noise_rad: float          # white-noise level [rad, 1 sigma] (0 where no rest shows it on a quantised sensor)
    threshold_rad: float      # "moving" threshold used for the window [rad]
    first: int                # index of the window's first sample in the recording
    last: int                 # one past its last
    start: str                # "release from rest", "first turning point", "under way", "turning point N"
    settled: bool             # the rod comes to rest inside the recording
    swings: float             # full swings in the window (centre crossings / 2)
    g_over_i: float           # guesses: G/I [1/s^2]
    cv_over_i: float          # Cv/I [1/s]
    cc_over_i: float          # Cc/I [1/s^2]
    cq_over_i: float          # Cq/I [1/rad]
    cv_only_over_i: float     # Cv/I if all the decay were viscous
    cc_only_over_i: float     # Cc/I if all the decay were Coulomb
    half_period_s: float      # median half period [s]
    t0_s: float               # model start: the release instant, or the window's first sample [s]
    theta0_rad: float         # angle there, sensor offset removed [rad]
    omega0_rad_s: float       # rate there [rad/s] (0 for a release from rest)
    offset_rad: float         # sensor offset: recorded minus true angle [rad]
    amplitudes_rad: np.ndarray  # swing amplitudes about the centre, one per half swing [rad]

    @property
    def from_rest(self) -> bool:
        return self.start == "release from rest"


def _crossings(dev: np.ndarray, hyst: float) -> list[int]:
    """Indices ``k`` where ``dev`` changes sign between ``k-1`` and ``k``, with hysteresis."""
    out = []
    state = 0
    last_sign_change = -1
    for k in range(dev.size):
        if k > 0 and (dev[k] >= 0) != (dev[k - 1] >= 0):
            last_sign_change = k
        s = 1 if dev[k] > hyst else (-1 if dev[k] < -hyst else 0)
        if s != 0 and s != state:
            if state != 0 and last_sign_change > 0:
                out.append(last_sign_change)
            state = s
    return out


def _hanging(y: np.ndarray) -> float:
    """The hanging angle (pi + 2 pi k, the sensor's calibration) nearest the recording's middle."""
    mid = 0.5 * (float(np.max(y)) + float(np.min(y)))
    return math.pi * (2 * round((mid - math.pi) / (2 * math.pi)) + 1)


def _noise(y: np.ndarray, t: np.ndarray, q: float) -> tuple[float, bool]:
    """White noise [rad] and whether the rod rests over the last second.

    A quantised sensor's noise shows at rest only (a moving rod's codes change
    anyway): the spread of the last second's steps, if it rests. An unquantised
    one's shows everywhere: the robust spread of the third differences over
    the whole record (white noise gives ``20 sigma^2``; a swing's own third
    difference, ``omega^3 A dt^3``, is far below any real noise at 20 Hz and
    up), and the rod rests if the last second spans no more than that noise.
    """
    k = max(int(np.searchsorted(t, t[-1] - 1.0)), 0)
    k = min(k, t.size - 20)
    tail = y[max(k, 0):]
    span = float(np.ptp(tail))
    if q == 0:
        d3 = np.diff(y, 3)
        sigma = float(1.4826 * np.median(np.abs(d3 - np.median(d3))) / math.sqrt(20)) if d3.size else 0.0
        return sigma, span <= 8 * sigma + 1e-6
    sigma = float(np.std(np.diff(tail)) / math.sqrt(2)) if tail.size > 2 else 0.0
    rests = span <= max(3 * q, 1e-6)
    return (sigma if rests else 0.0), rests


def prepare_drop(rec: Recording, *, settle_margin_s: float = 0.1, hold_s: float = 0.05,
                 min_swings: float = MIN_SWINGS, skip_half_swings: int = 0,
                 from_first_sample: bool = False) -> DropWindow:
    """Window and initial guesses of one free-swing recording.

    ``skip_half_swings`` starts the window that many turning points later (the
    hand was still on the rod before: see ``fit_friction``'s release search);
    ``from_first_sample`` starts it at the first sample, the rod taken as free
    (swinging) from there.

    Raises
    ------
    UserError
        The rod never moves, or the window holds fewer than ``min_swings`` full swings.
    """
    t, y = rec.t_s, rec.columns["theta_rad"]
    path = rec.path
    q = angle_quantum(y, rec.meta)
    sigma, rests = _noise(y, t, q)
    threshold = max(2.5 * q, 6.0 * sigma, 1e-6)
    if float(np.ptp(y)) <= 2 * threshold:
        raise UserError(f"{path}: the rod never moves (the angle spans {math.degrees(np.ptp(y)):.3g} deg, "
                        f"within twice the motion threshold of {math.degrees(threshold):.3g} deg that "
                        "the sensor's step and noise set)")
    hang = _hanging(y)
    dev_all = y - hang
    # A crossing is a move of more than one sensor step (a code flickering at rest moves one), or of
    # four noise sigmas where the noise is larger than a step.
    hyst = max(1.5 * q, 4.0 * sigma if sigma > q else 0.0, 1e-6)
    cross_all = _crossings(dev_all, hyst)
    if not cross_all:
        raise _no_swing(path, y, hang, hyst, min_swings)
    start, first, k_peak, hold_from = _swing_start(t, y, dev_all, cross_all[0], hyst, hold_s, from_first_sample)

    # The end: just after the rod settles, or the last sample.
    if rests:
        moving = np.flatnonzero(np.abs(y - y[-1]) > threshold)
        settled_at = int(moving[-1]) + 1 if moving.size else first + 1
        last = int(min(t.size, np.searchsorted(t, t[min(settled_at, t.size - 1)] + settle_margin_s) + 1))
    else:
        last = t.size

    # Swings in the window: crossings of the centre, extrema between them.
    ts, ys = t[first:last], y[first:last]
    dev = ys - hang
    cross = _crossings(dev, hyst)
    swings = len(cross) / 2.0
    if swings < min_swings:
        raise UserError(f"{path}: {swings:g} full swings after the {start} at t = {t[first]:.3g} s, "
                        f"too few (a fit needs at least {min_swings:g}): record longer or from a larger angle")
    bounds = [0] + cross + [dev.size]
    ext_idx = [k0 + int(np.argmax(np.abs(dev[k0:k1]))) for k0, k1 in zip(bounds[:-1], bounds[1:]) if k1 > k0]
    if last == t.size and not rests:
        ext_idx = ext_idx[:-1]          # the last segment is cut short by the end of the log
    if skip_half_swings > 0:
        k_new = first + ext_idx[min(skip_half_swings, len(ext_idx) - 1)]
        sub = dataclasses.replace(rec, columns={k: v[k_new:] for k, v in rec.columns.items()})
        w = prepare_drop(sub, settle_margin_s=settle_margin_s, hold_s=hold_s, min_swings=min_swings)
        return dataclasses.replace(w, rec=rec, first=w.first + k_new, last=w.last + k_new,
                                   start=f"turning point {skip_half_swings + 1} (hand on the rod before)")
    ext_val = ys[ext_idx]
    mids = 0.5 * (ext_val[:-1] + ext_val[1:])
    n_mid = mids.size - (mids.size % 2) if mids.size > 1 else mids.size
    centre = float(np.mean(mids[:n_mid])) if n_mid else hang
    offset = centre - hang
    amps = np.abs(ext_val - centre)

    g_over_i, half_period = _g_over_i(ts, ys - centre, cross, amps)

    cv, cc, cq, cv_only, cc_only = _decay_guesses(amps, g_over_i, half_period, threshold)

    if start == "release from rest":
        first, t0, theta0 = _release(t, y, first, hold_from, k_peak, offset, g_over_i, cc, threshold)
        ts, ys, omega0 = t[first:last], y[first:last], 0.0
    else:
        theta0 = float(ys[0]) - offset
        m = int(min(max(3, np.searchsorted(ts, ts[0] + 0.01)), ts.size - 1))
        omega0 = float((ys[m] - ys[0]) / (ts[m] - ts[0]))
        if start == "first turning point":
            omega0 = 0.0
        t0 = float(ts[0])
    return DropWindow(rec=rec, t_s=ts, theta_rad=ys, quantum_rad=q, noise_rad=sigma, threshold_rad=threshold,
                      first=first, last=last, start=start, settled=rests, swings=swings,
                      g_over_i=g_over_i, cv_over_i=cv, cc_over_i=cc, cq_over_i=cq,
                      cv_only_over_i=cv_only, cc_only_over_i=cc_only, half_period_s=half_period,
                      t0_s=t0, theta0_rad=theta0, omega0_rad_s=omega0, offset_rad=offset,
                      amplitudes_rad=amps)


def _release(t: np.ndarray, y: np.ndarray, first: int, hold_from: int, k_peak: int, offset: float,
             g_over_i: float, cc: float, threshold: float) -> tuple[int, float, float]:
    """A release from rest: the window's first sample, the release time [s] and the held angle [rad].

    The release is dated back from the first sample past the motion threshold by the time the
    initial acceleration takes to cover it; a few held samples are kept before it so that the fit
    can move it.
    """
    theta0 = float(y[first]) - offset
    accel = max(g_over_i * abs(math.sin(theta0)) - cc, 0.0)
    t0 = float(t[first] - (math.sqrt(2 * threshold / accel) if accel > 0 else 0.0))
    dt_med = float(np.median(np.diff(t)))
    first = int(max(int(np.searchsorted(t, t0 - 5 * dt_med)), hold_from))
    return first, t0, float(np.median(y[hold_from:k_peak + 1])) - offset


def _no_swing(path: object, y: np.ndarray, hang: float, hyst: float, min_swings: float) -> UserError:
    """Why a record that moves never crosses hanging: its zero is off, or it is no free swing."""
    # Swinging about another angle: a zero off (a log zeroed hanging read as zeroed upright, a
    # sensor's offset larger than the swing) rather than no swing.
    centre = 0.5 * (float(np.max(y[y.size // 2:])) + float(np.min(y[y.size // 2:])))
    if len(_crossings(y - centre, hyst)) >= 2 * min_swings:
        off = math.degrees(centre - hang)
        return UserError(f"{path}: the rod swings about {math.degrees(centre):.4g} deg, {off:+.4g} deg from "
                         "hanging (theta_rad is 0 upright, pi hanging): the angle's zero is off; a log zeroed "
                         "hanging needs rwp ingest --zero hanging, a rig rwp rig calibrate")
    return UserError(f"{path}: the rod never swings through hanging: not a free swing (0 of the "
                     f"{min_swings:g} full swings a fit needs)")


def _swing_start(t: np.ndarray, y: np.ndarray, dev_all: np.ndarray, first_cross: int, hyst: float,
                 hold_s: float, from_first_sample: bool) -> tuple[str, int, int, int]:
    """How the free swing starts, its first sample, the first segment's peak and the hold's first sample.

    The free swing starts at the first segment's extremum (a hold's end, the hand's turning point)
    or at the first sample if the log starts after it (under way).
    """
    seg0 = np.abs(dev_all[:first_cross])
    peak = float(seg0.max())
    near = np.flatnonzero(seg0 >= peak - hyst)
    k_peak = int(near[-1])
    held = np.flatnonzero(np.abs(y[:k_peak + 1] - y[k_peak]) > hyst)
    hold_from = int(held[-1]) + 1 if held.size else 0
    # A hold opens the log, or lasts half a second: a turning point mid-swing dwells near its peak
    # for a moment too (tenths of a second for a slow rod read in coarse steps).
    dwell = t[k_peak] - t[hold_from]
    if k_peak - hold_from >= 3 and (dwell >= 0.5 or (hold_from == 0 and dwell >= hold_s)):
        return "release from rest", k_peak, k_peak, hold_from
    if from_first_sample or k_peak == 0:
        return "under way", 0, k_peak, hold_from
    return "first turning point", k_peak, k_peak, hold_from


def _g_over_i(ts: np.ndarray, dev: np.ndarray, cross: list[int], amps: np.ndarray) -> tuple[float, float]:
    """``G/I`` [1/s^2] and the median half period [s] from the half periods between the crossings of
    the centre, each at its swing's amplitude (the pendulum's exact period, not the small-angle one)."""
    tc = []
    for k in cross:
        d0, d1 = dev[k - 1], dev[k]
        tc.append(ts[k - 1] + (ts[k] - ts[k - 1]) * d0 / (d0 - d1) if d0 != d1 else ts[k])
    a_est, halves = [], []
    for n in range(len(tc) - 1):
        half = tc[n + 1] - tc[n]
        amp = min(float(amps[min(n + 1, amps.size - 1)]), math.radians(170.0))
        a_est.append((2.0 * ellipk(math.sin(amp / 2) ** 2) / half) ** 2)
        halves.append(half)
    return float(np.median(a_est)), float(np.median(halves))


def _decay_guesses(amps: np.ndarray, a: float, half: float, threshold: float) -> tuple[float, ...]:
    """``Cv/I``, ``Cc/I``, ``Cq/I`` and the all-viscous, all-Coulomb extremes from the decrements.

    Per half swing of a linearised pendulum (``w = sqrt(G/I)``), the amplitude
    falls by ``2 (Cc/I)/w^2 + (pi/(2w)) (Cv/I) A + (4/3) (Cq/I) A^2``. The
    three are fitted non-negatively to the decrements against the mean
    amplitude (a start for the fit, good to tens of percent).
    """
    from scipy.optimize import nnls

    w = math.sqrt(a)
    big = amps > 2 * threshold
    pair = big[:-1] & big[1:]
    a0, a1 = amps[:-1][pair], amps[1:][pair]
    floor_c, floor_d = 1e-4 * w, 1e-4 * a
    if a0.size == 0:
        return 0.1 * w, 0.01 * a, 0.0, 0.1 * w, 0.01 * a
    dec = a0 - a1
    am = 0.5 * (a0 + a1)
    A = np.column_stack([np.full(am.size, 2.0 / w**2), math.pi / (2 * w) * am, 4.0 / 3.0 * am**2])
    if a0.size >= 3:
        coef, _ = nnls(A, dec)
    else:
        coef = np.array([0.0, float(np.median(dec / A[:, 1])), 0.0])
    cc, cv, cq = float(coef[0]), float(coef[1]), float(coef[2])
    ratio = float(np.clip(np.median(a1 / a0), 0.05, 0.999))
    cv_only = -2.0 * math.log(ratio) / half
    cc_only = max(float(np.median(dec)), 0.0) * a / 2.0
    return max(cv, floor_c), max(cc, floor_d), cq, cv_only, cc_only
