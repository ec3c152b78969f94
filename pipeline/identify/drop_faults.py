"""Faults a real rig's free-swing log has, each tested against the fitted optimum.

Each fault is one more column the model lacks: an angle scale error (the reading is
``k`` times the angle: column ``dev``), a non-linear angle sensor (a reading bent
differently on the two sides of rest: ``dev^2``), a time base that stalls (the samples
after ``t_c`` stamped ``dt`` early: ``omega`` after ``t_c``, ``t_c`` scanned) and a hand
that pushes at release (a rate at the let-go: ``d theta / d omega0``). At the optimum
the cost a column can still remove is a Lagrange-multiplier (score) test:
``(m' r)^2 / (m' m)`` with ``m`` the column projected off the fitted model's Jacobian,
its estimate ``m' r / m' m`` one Gauss-Newton step. The standard error counts the
residual's correlation (its effective sample count), so a quantised sensor's slow
rounding is not taken for a fault. A fault is named when it stands out (``z`` above
:data:`Z_FAULT`, :data:`Z_SCAN` for the scanned stall) and explains a material part of
the residual (its RMS falls by :data:`MATERIAL`). A stall must be a step in the timing, not a drift: a
phase error that grows after ``t_c`` (a friction misfit at small amplitudes) is not one.

Two more are read from the values: an angle offset (the sensor reads hanging away
from pi; fitted, so harmless, but a calibration to fix) and a clock at another rate
(a constant rate error scales ``G/I`` by its square and nothing else, so only a
plant whose ``G/I`` is known can show it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from pipeline.identify.drop_fit import Candidate, DropProblem
from pipeline.identify.drop_prep import DropWindow
from pipeline.identify.drop_sensitivity import free_response_grad
from pipeline.identify.drop_stats import centred, effective_samples

Z_FAULT = 4.0          # a fault column's score this many (correlation-aware) stderr from 0 stands out
Z_SCAN = 5.0           # the stall's instant is searched over the window: a stricter bar for the best one
MATERIAL = 0.30        # ... and take this share off the residual's RMS (half its variance): a real log's small
                       # unmodelled effects (friction at tiny amplitudes, a rod not quite rigid) take 10-25%
OFFSET_NOTE_DEG = 2.0  # a fitted offset above this (and 5 stderr) is a zero to recalibrate
RATE_NOTE = 0.005      # G/I off the plant's by more than this (and 3 stderr) points at the clock
CLOCK_PLAUSIBLE = 0.1  # a clock off by more than 10% is no logger's: the plant is the wrong one (a note of its own)
ASYMMETRY = 0.10       # one side's amplitude more than 10% above the other's about the fitted centre: a bent sensor
CLOCK_RATIOS = {1.024: "a clock ticking every 1.024 ms read as 1 ms (976.6 Hz logged as 1000 Hz; "
                       "an Arduino's millis() advances by 1.024 ms per timer-0 overflow)"}


@dataclass(frozen=True)
class Finding:
    """One fault found, with its evidence (compute here; words in :mod:`pipeline.identify.drop_words`)."""

    kind: str                      # angle_scale, sensor_nonlinear, time_stall, hand_push, angle_offset, time_rate
    estimate: float                # k - 1, c2 [1/rad], dt [s], omega0 [rad/s], offset [rad], clock factor - 1
    estimate_stderr: float | None = None
    z: float | None = None
    rmse_after_rad: float | None = None  # the residual's RMS with the fault allowed for
    drop: int | None = None
    at_s: float | None = None            # the stall's instant [s]
    biases_fit: bool = True              # a fault that leaves the model misfitted (not a note)
    evidence: dict[str, Any] = field(default_factory=dict)


class _Scorer:
    """Score tests of extra columns against one fit's Jacobian and residual."""

    def __init__(self, fit: Candidate, min_lag_s: float):
        self.J, self.r = fit.sol.jac, fit.res
        self.prob, self.min_lag_s = fit.prob, min_lag_s
        self.Q, _ = np.linalg.qr(self.J)
        n, p = self.J.shape
        self.variance = float(self.r @ self.r) / max(n - p, 1)
        self.n_eff = max(effective_samples(fit.prob, self.r, min_lag_s), 1.0)
        self.inflate = math.sqrt(n / self.n_eff)

    def stderr_after(self, r_after: np.ndarray, den: float) -> float:
        """A new column's standard error from the residual ``r_after`` it leaves (``den = m' m``)."""
        n, p = self.J.shape
        variance = float(r_after @ r_after) / max(n - p - 1, 1)
        n_eff = max(effective_samples(self.prob, r_after, self.min_lag_s), 1.0)
        return math.sqrt(variance / den * n / n_eff)

    def score(self, column: np.ndarray) -> tuple[float, float, float, float]:
        """(estimate, stderr, z, RMS after) of the column's coefficient in ``r ~ -column * beta``."""
        m = column - self.Q @ (self.Q.T @ column)
        den = float(m @ m)
        if not den > 1e-30 * max(float(column @ column), 1e-300):
            return 0.0, math.inf, 0.0, math.sqrt(float(self.r @ self.r) / self.r.size)
        num = float(m @ self.r)
        beta = -num / den
        se = math.sqrt(self.variance / den) * self.inflate
        rms_after = math.sqrt(max(float(self.r @ self.r) - num * num / den, 0.0) / self.r.size)
        return beta, se, beta / se, rms_after


def _stands_out(z: float, rms_after: float, rms: float, bar: float) -> bool:
    return abs(z) > bar and rms_after < (1.0 - MATERIAL) * rms


def _rows(prob: DropProblem) -> list[slice]:
    out, row = [], 0
    for w in prob.drops:
        out.append(slice(row, row + w.t_s.size))
        row += w.t_s.size
    return out


def _push_column(prob: DropProblem, x: np.ndarray, i: int) -> np.ndarray:
    """``d theta / d omega0`` of drop ``i`` at its release (a rate the hand gave at let-go)."""
    w = prob.drops[i]
    t0, th0, om0, _ = prob.unpack(x, i)
    a, c, d, e = prob.ratios(x)
    D = np.zeros((7, 1))
    D[5, 0] = 1.0
    m = w.t_s.size
    th, om, dth = np.empty(m), np.empty(m), np.empty((m, 1))
    free_response_grad(a, c, d, e, th0, om0, w.t_s - t0, prob.dt, D, th, om, dth)
    return dth[:, 0]


def _drifts(sc: _Scorer, om: np.ndarray, t: np.ndarray, rows: slice, n: int, tc: float, rms_step: float) -> bool:
    """Whether a phase drift from ``tc`` (timing error growing with time) explains the residual at least
    as well as the stall's step: then it is a model's slow phase error, not a logger that lost time."""
    col = np.zeros(n)
    col[rows] = -om * np.clip(t - tc, 0.0, None)
    return sc.score(col)[3] <= rms_step


def asymmetry(w: DropWindow, centre_rad: float) -> dict[str, float] | None:
    """The swing's asymmetry about ``centre_rad``: amplitude and half-period, each side over the other.

    Per full swing, the extreme on the positive side over the geometric mean of the
    negative ones before and after it (the decay between them divided out), and the
    time spent above the centre over the time below. A linear sensor read about the rest
    gives 1 and 1 (to the friction's stick band); a sensor bent on one side does not.
    """
    dev = w.theta_rad - centre_rad
    sign = np.sign(dev)
    cross = np.flatnonzero(np.diff(sign) != 0) + 1
    if cross.size < 5:
        return None
    seg = list(zip(cross[:-1], cross[1:]))
    ext = [(float(dev[a:b][np.argmax(np.abs(dev[a:b]))]), float(w.t_s[b] - w.t_s[a])) for a, b in seg]
    ratios, times = [], []
    for k in range(1, len(ext) - 1):
        (p0, _), (p1, d1), (p2, _) = ext[k - 1], ext[k], ext[k + 1]
        if p1 > 0 > p0 and p2 < 0:
            ratios.append(p1 / math.sqrt(p0 * p2))
        if p1 > 0 and p0 < 0 and p2 < 0:
            times.append(d1 / (0.5 * (ext[k - 1][1] + ext[k + 1][1])))
    if not ratios or not times:
        return None
    return {"amplitude_ratio": float(np.median(ratios)), "half_period_ratio": float(np.median(times)),
            "swings": len(ratios)}


def find_faults(fit: Candidate, drops: list[DropWindow], min_lag_s: float, floor: float,
                expected_g_over_i: float | None, cov: np.ndarray, g_over_i_stderr: float) -> list[Finding]:
    """Every fault of the module docstring that the fit at its optimum shows, strongest first.

    The column faults are chosen one at a time (forward selection): the one that stands
    out and leaves the lowest residual is kept, its column joins the model, and the rest
    are tested again against what it leaves, so that one fault is not named twice under
    two names. A bent sensor too gross for one Gauss-Newton step (the fit itself thrown
    off) still shows in the data: the swing's asymmetry about the fitted centre.
    """
    prob, x = fit.prob, fit.x
    sc = _Scorer(fit, min_lag_s)
    rows = _rows(prob)
    n = fit.res.size
    n_shared = prob.n_shared
    devs = [centred(prob, x, i) for i in range(len(drops))]
    candidates: list[tuple[Finding, np.ndarray]] = []
    for kind, columns in (("angle_scale", devs), ("sensor_nonlinear", [d * d for d in devs])):
        col = np.zeros(n)
        for rs, d in zip(rows, columns):
            col[rs] = -d
        candidates.append((Finding(kind=kind, estimate=0.0), col))
    for i, (w, rs) in enumerate(zip(drops, rows)):
        _, om = prob.model_one(x, i)
        t = w.t_s
        best = None
        for tc in np.linspace(t[0], t[-1], 122)[11:-11]:
            col = np.zeros(n)
            col[rs] = -om * (t > tc)
            z = sc.score(col)[2]
            if best is None or abs(z) > abs(best[0]):
                best = (z, float(tc), col)
        if best and not _drifts(sc, om, t, rs, n, best[1], sc.score(best[2])[3]):
            candidates.append((Finding(kind="time_stall", estimate=0.0, drop=i, at_s=best[1]), best[2]))
        if w.from_rest:
            col = np.zeros(n)
            col[rs] = -_push_column(prob, x, i)
            candidates.append((Finding(kind="hand_push", estimate=0.0, drop=i, at_s=float(prob.unpack(x, i)[0])), col))
    found = _forward_select(sc, candidates, fit.rmse)
    kinds = {(f.kind, f.drop) for f in found}
    for i, w in enumerate(drops):
        off = float(prob.unpack(x, i)[3])
        k = n_shared + 3 * i
        if ("sensor_nonlinear", None) not in kinds and fit.rmse > 2 * floor:
            hang = math.pi * (2 * round((float(np.median(w.theta_rad)) - off - math.pi) / (2 * math.pi)) + 1)
            asym = asymmetry(w, hang + off)
            if asym and abs(math.log(asym["amplitude_ratio"])) > max(ASYMMETRY, 5 * floor / _median_amplitude(w)):
                found.append(Finding(kind="sensor_nonlinear", estimate=0.0, drop=i,
                                     evidence={**asym, "about": "the fitted centre"}))
                kinds.add(("sensor_nonlinear", None))
        if w.from_rest and ("hand_push", i) not in kinds:
            shift = float(prob.unpack(x, i)[1]) + off - (w.theta0_rad + w.offset_rad)
            se = math.sqrt(max(cov[k + 1, k + 1], 0.0))
            step = max(w.quantum_rad, w.noise_rad, 1e-9)
            if abs(shift) > max(4 * step, 5 * se):
                found.append(Finding(kind="hand_push", estimate=shift, estimate_stderr=se, drop=i,
                                     at_s=float(prob.unpack(x, i)[0]),
                                     evidence={"release_angle_shift_rad": shift, "by": "release angle"}))
        se_off = math.sqrt(max(cov[k + 2, k + 2], 0.0))
        if abs(math.degrees(off)) > OFFSET_NOTE_DEG and abs(off) > 5 * se_off:
            found.append(Finding(kind="angle_offset", estimate=off, estimate_stderr=se_off, drop=i, biases_fit=False))
    for j, f in enumerate(found):
        if f.kind == "sensor_nonlinear" and not f.evidence:
            w = drops[f.drop or 0]
            off = float(prob.unpack(x, f.drop or 0)[3])
            hang = math.pi * (2 * round((float(np.median(w.theta_rad)) - off - math.pi) / (2 * math.pi)) + 1)
            asym = asymmetry(w, hang + off)
            if asym:
                found[j] = replace(f, evidence={**asym, "about": "the fitted centre"})
    if expected_g_over_i:
        ratio = float(x[0]) / expected_g_over_i
        rel_se = g_over_i_stderr / float(x[0])
        if max(3 * rel_se, RATE_NOTE) < abs(ratio - 1.0) and abs(math.sqrt(ratio) - 1.0) < CLOCK_PLAUSIBLE:
            factor = math.sqrt(ratio)
            match = next((why for r, why in CLOCK_RATIOS.items()
                          if abs(factor - r) < 0.002 or abs(1 / factor - r) < 0.002), None)
            found.append(Finding(kind="time_rate", estimate=factor - 1.0, estimate_stderr=0.5 * rel_se * factor,
                                 z=(ratio - 1.0) / max(rel_se, 1e-300), biases_fit=False,
                                 evidence={"G_over_I": float(x[0]), "expected_G_over_I": expected_g_over_i,
                                           "clock": match}))
    return found


def _median_amplitude(w: DropWindow) -> float:
    return float(np.median(w.amplitudes_rad)) if w.amplitudes_rad.size else 1.0


def _forward_select(sc: _Scorer, candidates: list[tuple[Finding, np.ndarray]], rms0: float) -> list[Finding]:
    """The column faults that stand out, one at a time, each tested against the model with the ones
    before it (a Gauss-Newton step with the augmented Jacobian)."""
    chosen: list[Finding] = []
    Q, r = sc.Q, sc.r
    rms = rms0
    left = list(candidates)
    while left:
        best = None
        for k, (f, col) in enumerate(left):
            m = col - Q @ (Q.T @ col)
            den = float(m @ m)
            if not den > 1e-30 * max(float(col @ col), 1e-300):
                continue
            num = float(m @ r)
            beta = -num / den
            after = math.sqrt(max(float(r @ r) - num * num / den, 0.0) / r.size)
            if not after < (1.0 - MATERIAL) * rms or (best is not None and after >= best[3]):
                continue
            # Its standard error from the residual it leaves: a fault that explains the misfit is what
            # made the residual correlated, so the residual before it undercounts the samples.
            se = sc.stderr_after(r + m * beta, den)
            bar = Z_SCAN if f.kind == "time_stall" else Z_FAULT
            if abs(beta / se) > bar:
                best = (k, beta, se, after, m)
        if best is None:
            break
        k, beta, se, after, m = best
        f, _ = left.pop(k)
        chosen.append(Finding(kind=f.kind, estimate=beta, estimate_stderr=se, z=beta / se, rmse_after_rad=after, drop=f.drop,
                              at_s=f.at_s))
        q = m / math.sqrt(float(m @ m))
        Q = np.column_stack([Q, q])
        r = r - q * float(q @ r)
        rms = after
    return chosen
