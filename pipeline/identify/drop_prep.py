"""From a raw drop recording to the fit's window and data-driven initial guesses.

Nothing here knows the answer: the angle quantum and noise come from the
recording (or its sidecar), the window from when the rod starts and stops
moving, ``G/I`` from the half-periods between centre crossings (corrected for
amplitude with the pendulum's elliptic integral), and ``Cv/I``, ``Cc/I`` from
the decay of the swing amplitudes (a linear decrement per half swing for
Coulomb friction, a constant ratio for viscous, model.md section 3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ellipk

from pipeline.errors import UserError
from pipeline.identify.recording import Recording, angle_quantum


@dataclass(frozen=True)
class DropWindow:
    """One drop prepared for the fit: the samples used and first guesses."""

    rec: Recording
    t_s: np.ndarray           # window times [s]
    theta_rad: np.ndarray     # window angles as recorded [rad]
    quantum_rad: float        # angle sensor step (0 if not quantised) [rad]
    noise_rad: float          # white-noise level at rest [rad, 1 sigma]
    threshold_rad: float      # "moving" threshold used for the window [rad]
    first: int                # index of the window's first sample in the recording
    last: int                 # one past its last
    g_over_i: float           # guesses: G/I [1/s^2] (NaN if no full half swing)
    cv_over_i: float          # Cv/I [1/s] (NaN if too few swings)
    cc_over_i: float          # Cc/I [1/s^2] (NaN if too few swings)
    cv_only_over_i: float     # Cv/I if all the decay were viscous (exponential envelope)
    cc_only_over_i: float     # Cc/I if all the decay were Coulomb (linear envelope)
    half_period_s: float      # median half period [s] (NaN if none)
    t0_s: float               # release instant [s]
    theta0_rad: float         # release angle, sensor offset removed [rad]
    offset_rad: float         # sensor offset: recorded minus true angle [rad]


def _rest_segment(t: np.ndarray, rest_check_s: float) -> slice:
    k = int(np.searchsorted(t, t[-1] - rest_check_s))
    k = min(k, t.size - 20)
    return slice(max(k, 0), t.size)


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


def prepare_drop(rec: Recording, *, rest_check_s: float = 1.0, settle_margin_s: float = 0.5) -> DropWindow:
    """Window and initial guesses of one drop recording.

    Raises
    ------
    UserError
        The rod never moves, or is still moving at the end (never settles).
    """
    t, y = rec.t_s, rec.columns["theta"]
    path = rec.path
    q = angle_quantum(y, rec.meta)
    rest_seg = _rest_segment(t, rest_check_s)
    rest_vals = y[rest_seg]
    sigma = float(np.std(np.diff(rest_vals)) / math.sqrt(2)) if rest_vals.size > 2 else 0.0
    threshold = max(2.5 * q, 6.0 * sigma, 1e-6)
    span_rest = float(rest_vals.max() - rest_vals.min())
    hold = float(np.median(y[:5]))
    rest = float(np.median(rest_vals))
    if float(np.max(np.abs(y - hold))) <= 2 * threshold:
        raise UserError(f"{path}: the rod never moves (the angle spans {math.degrees(np.ptp(y)):.3g} deg, "
                        f"within twice the motion threshold of {math.degrees(threshold):.3g} deg that the "
                        f"sensor's step and noise set)")
    if span_rest > max(3 * q, 8 * sigma, 2 * threshold):
        raise UserError(f"{path}: the rod never settles (its last {rest_check_s:g} s span "
                        f"{math.degrees(span_rest):.3g} deg; record until it is at rest)")
    first = int(np.argmax(np.abs(y - hold) > threshold))
    moving = np.flatnonzero(np.abs(y - rest) > threshold)
    settled = int(moving[-1]) + 1 if moving.size else first + 1
    last = int(min(t.size, np.searchsorted(t, t[min(settled, t.size - 1)] + settle_margin_s) + 1))
    if settled <= first + 2:
        raise UserError(f"{path}: the rod never moves after its release")

    # Swings about the rest position (a first centre): crossings and extrema.
    seg = slice(first, settled)
    ts, dev = t[seg], y[seg] - rest
    cross = _crossings(dev, threshold)
    bounds = [0] + cross + [dev.size]
    ext_idx = []
    for k0, k1 in zip(bounds[:-1], bounds[1:]):
        if k1 > k0:
            ext_idx.append(k0 + int(np.argmax(np.abs(dev[k0:k1]))))
    ext_val = y[seg][ext_idx]
    ext_val[0] = hold   # the release is the first extremum
    mids = 0.5 * (ext_val[:-1] + ext_val[1:])
    n_mid = mids.size - (mids.size % 2) if mids.size > 1 else mids.size
    centre = float(np.mean(mids[:n_mid])) if n_mid else rest
    true_centre = math.pi * (2 * round((centre - math.pi) / (2 * math.pi)) + 1)
    offset = centre - true_centre
    amps = np.abs(ext_val - centre)

    # G/I from the half periods between crossings, each at its swing's amplitude.
    tc = []
    for k in cross:
        d0, d1 = dev[k - 1], dev[k]
        tc.append(ts[k - 1] + (ts[k] - ts[k - 1]) * d0 / (d0 - d1) if d0 != d1 else ts[k])
    a_est, halves = [], []
    for n in range(len(tc) - 1):
        half = tc[n + 1] - tc[n]
        amp = min(float(amps[n + 1]), math.radians(170.0))
        omega0 = 2.0 * ellipk(math.sin(amp / 2) ** 2) / half
        a_est.append(omega0**2)
        halves.append(half)
    g_over_i = float(np.median(a_est)) if a_est else math.nan
    half_period = float(np.median(halves)) if halves else math.nan

    # Decay of the amplitudes: A[n+1] = r A[n] - (1 + r) Cc/G (linearised swings).
    cv_over_i = cc_over_i = math.nan
    # Swings under 1 rad are near enough linear; use them if there are enough.
    big = amps > 3 * threshold
    pair = big[:-1] & big[1:]
    if np.count_nonzero(pair & (amps[:-1] < 1.0)) >= 3:
        pair &= amps[:-1] < 1.0
    a_n, a_n1 = amps[:-1][pair], amps[1:][pair]
    if a_n.size >= 2 and math.isfinite(g_over_i):
        slope, intercept = np.polyfit(a_n, a_n1, 1)
        r = float(np.clip(slope, 0.05, 0.999))
        cv_over_i = -2.0 * math.log(r) / half_period
        cc_over_i = max(-intercept, 0.0) * g_over_i / (1.0 + r)

    # The two extremes, the fit's fall-back starts: all viscous, all Coulomb.
    cv_only = cc_only = math.nan
    if a_n.size >= 1 and math.isfinite(g_over_i):
        ratio = float(np.clip(np.median(a_n1 / a_n), 0.05, 0.999))
        cv_only = -2.0 * math.log(ratio) / half_period
        cc_only = max(float(np.median(a_n - a_n1)), 0.0) * g_over_i / 2.0

    theta0 = hold - offset
    accel = (g_over_i if math.isfinite(g_over_i) else 0.0) * abs(math.sin(theta0))
    accel -= cc_over_i if math.isfinite(cc_over_i) else 0.0
    lead = math.sqrt(2 * threshold / accel) if accel > 0 else 0.0
    return DropWindow(rec=rec, t_s=t[first:last], theta_rad=y[first:last], quantum_rad=q,
                      noise_rad=sigma, threshold_rad=threshold, first=first, last=last,
                      g_over_i=g_over_i, cv_over_i=cv_over_i, cc_over_i=cc_over_i,
                      cv_only_over_i=cv_only, cc_only_over_i=cc_only,
                      half_period_s=half_period, t0_s=float(t[first] - lead), theta0_rad=theta0,
                      offset_rad=offset)
