"""Motor constants from clamped-rod voltage steps (docs/model.md section 4, paper section II).

A voltage step ``V0 -> V1`` at ``t_s`` gives, to first order, the response

    w(t) = w0 + (K V1 - w0) (1 - exp(-(t - t_s - L) / tau))     for t > t_s + L

(``w0`` the speed before, ``L`` a dead time), fitted jointly over several
steps (:func:`scipy.optimize.least_squares`, bounded, ``x_scale='jac'``, a
robust first pass against outlier samples) with ``K``, ``tau``, ``L`` shared
and ``w0`` per step. Two second-order alternatives are fitted beside it
(:mod:`pipeline.identify.motor_models`: an electrical time constant, a current
limit) and the information criterion (BIC, on the effective number of
independent samples) says which the data support. From ``K`` and ``tau``
(section 4):

    Kt / Ra = K J / tau,   Kt = Kv (rated no-load speed),
    Ra = Kt tau / (K J),   b = (J / tau)(1 - K Kv)

with ``J`` the tested wheel's inertia from ``params.plant``; a measured ``Ra``
gives ``Kt`` and ``b`` instead. Derived values carry the fit's covariance
through (the ``uncertainties`` package).

The fit knows when it is wrong. It reads a pulse tachometer as one (the mean
speed over each pulse interval, held), cuts a step where the speed falls
against the step (a slip, a brown-out, a corrupt log), leaves out a plateau
that the speed reaches too abruptly (a saturating sensor), and warns, each
warning naming its cause: a parameter at a bound, those three, structured
residuals (a second-order model fits better), a gain ``K`` that depends on the
voltage (a dead zone: ``w_ss = K (V - V0)``), steps that disagree, a negative
derived ``b`` or ``Ra`` and the assumption that makes it so. Standard errors
are HAC (Newey-West, :mod:`statsmodels`) over each step's residuals, widened
by the scatter between steps when they disagree. A result with no value to
trust (no usable step, ``K`` or ``tau`` at a bound, no convergence) is a
:class:`~pipeline.errors.UserError` (exit 2, nothing written); otherwise the
result carries ``verdict`` ``good`` or ``misfit`` and its ``warnings``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import chi2 as chi2_dist

from pipeline.errors import UserError
from pipeline.identify import motor_models as mm
from pipeline.identify.recording import Recording
from pipeline.model.motor import kv_from_no_load
from pipeline.model.params import IdentifyMotor as MotorSettings  # how the step fit runs: identify.motor
from pipeline.model.params import Params

BIC_DECISIVE = 10.0      # a BIC difference above this is "very strong" evidence (Kass & Raftery 1995)
# The solver's stopping rule and Jacobian. The fit's outputs are written at 8 significant digits
# (pipeline.io.RESULT_DIGITS) and must not move when the inputs or the CPU change the last bits: with
# least_squares' defaults (ftol = xtol = gtol = 1e-8, a forward-difference Jacobian, whose rounding
# error is ~1e-8 of the residual's scale) K, tau and Ra moved in the 7th digit and the dead time by
# percents under a 1e-12 change of the speeds. Central differences and 1e-12 bring K, tau, Ra to
# ~1e-13 and the dead time to ~1e-7 of its standard error, and still stop on one test (the evaluation
# count repeats); 1e-15 stops on noise, wherever it happens to be.
SOLVER = {"jac": "3-point", "ftol": 1e-12, "xtol": 1e-12, "gtol": 1e-12}
Z_WARN = 3.0             # a discrepancy beyond this many standard errors is reported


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
    used: np.ndarray = None              # samples in the fit
    interval: np.ndarray | None = None   # pulse tachometer: each sample's pulse interval [s]
    edge_lag: float = 0.0                # pulse tachometer: mean lag of a sample behind its pulse [s]
    step_rad: float | None = None        # pulse tachometer: angle between pulses [rad]
    t_cut: float | None = None           # speed falls after this [s]
    plateau: float | None = None         # saturating sensor's plateau [rad/s]
    warnings: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        return str(self.rec.path)

    @property
    def dt(self) -> float:
        return float(np.median(np.diff(self.t_s)))


# ----------------------------------------------------------------------------- preparation
def _smooth(x: np.ndarray, width: int) -> np.ndarray:
    from scipy.ndimage import median_filter

    return median_filter(x, size=max(1, width), mode="nearest")


def _hf_noise(w: np.ndarray) -> float:
    """Sample-to-sample noise [1 sigma] from the median absolute second difference (robust to the trend)."""
    if w.size < 5:
        return 0.0
    d2 = np.diff(w, 2)
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6))


def _pulse_angle(t: np.ndarray, w: np.ndarray) -> float | None:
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
    finite = np.isfinite(w)
    if np.count_nonzero(finite[k_s:]) < 10:
        raise UserError(f"{path}: omega has fewer than 10 readings after the step")
    w0 = float(np.median(w[:k_s][finite[:k_s]])) if finite[:k_s].any() else 0.0
    step_rad = _pulse_angle(t[finite], w[finite])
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
    s.noise = _hf_noise(w_post[w_post.size // 2:])
    end_guess = float(np.median(w_post[int(0.9 * w_post.size):]))
    sign = 1.0 if end_guess >= w0 else -1.0
    # A fall against the step: the smoothed speed drops from its running extreme by over a tenth of the
    # rise (and 8 sigma of the noise); the step is cut at that extreme.
    width = max(5, post.size // 200)
    sm = sign * _smooth(w_post, width)
    run = np.maximum.accumulate(sm)
    rise = max(run[-1] - sign * w0, 1e-12)
    threshold = max(0.1 * rise, 8 * s.noise)
    below = np.flatnonzero(run - sm > threshold)
    if below.size:
        k_peak = int(np.argmax(sm[:below[0] + 1]))
        s.t_cut = float(t[post[k_peak]])
        low = float(sign * np.min(sm[below[0]:]))
        s.warnings.append(f"{path}: the speed falls from {sign * sm[k_peak]:.4g} to {low:.4g} rad/s after "
                          f"t = {s.t_cut:.4g} s, during the step (a slip, a brown-out or a corrupt log): "
                          f"the samples after it are left out")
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
    if after < settings.min_settle_taus * tau:
        why = "its speed falls" if s.t_cut is not None else "the recording ends"
        raise UserError(f"{path}: {why} {after:.3g} s after the step, before the wheel settles "
                        f"(time constant about {tau:.3g} s; record at least "
                        f"{settings.min_settle_taus:g} time constants)")
    s.K, s.tau, s.dead = (w0 + change) / v_after, float(tau), float(dead)
    return s


# ----------------------------------------------------------------------------- the fit
@dataclass
class Fit:
    model: str
    x: np.ndarray
    names: list[str]
    lower: np.ndarray
    upper: np.ndarray
    resid: list[np.ndarray]          # per step, over its used samples
    jac: np.ndarray
    cov: np.ndarray                  # HAC
    cov_iid: np.ndarray
    rss: float
    n: int
    nfev: int
    message: str
    success: bool
    lags: list[int]
    active: np.ndarray

    def value(self, name: str) -> float:
        return float(self.x[self.names.index(name)])

    def se(self, name: str) -> float:
        i = self.names.index(name)
        return float(math.sqrt(max(self.cov[i, i], 0.0)))


def _residual_fn(steps: list[Step], model: str, n_shared: int, with_v0: bool = False):
    prepared = []
    for s in steps:
        idx = np.flatnonzero(s.used)
        interval = s.interval[idx] if s.interval is not None else None
        prepared.append((s.t_s[idx] - s.t_step - s.edge_lag, s.omega[idx], interval, s.v_after))

    def fun(x: np.ndarray) -> np.ndarray:
        K, tau, dead = x[0], x[1], x[2]
        extra = x[3] if mm.EXTRA[model] else 0.0
        V0 = x[n_shared - 1] if with_v0 else 0.0
        out = []
        for i, (u0, w, interval, V) in enumerate(prepared):
            w0 = x[n_shared + i]
            out.append(w - mm.predict(model, u0 - dead, w0, K * (V - math.copysign(V0, V)) - w0, tau, extra,
                                      interval))
        return np.concatenate(out)

    return fun, [p[1].size for p in prepared]


def _acf_lag(r: np.ndarray) -> tuple[int, float]:
    """HAC window [samples] and integrated autocorrelation time of residuals ``r``.

    The correlation has died out at the lag beyond which no autocorrelation
    reaches 0.05 in magnitude, or 4/sqrt(n) (four times the estimate's own
    noise for white residuals), whichever is larger (an envelope: a pulse
    timer's quantum beats with the pulse interval and gives an oscillating,
    slowly decaying correlation); the Bartlett window is twice that (its weights fall
    linearly), at least the Newey-West rule ``4 (n/100)^(2/9)``, at most n/4.
    """
    from statsmodels.tsa.stattools import acf

    n = r.size
    nlags = max(1, min(n // 4, 5000))
    rho = acf(r - r.mean(), nlags=nlags, fft=True)
    envelope = np.maximum.accumulate(np.abs(rho[::-1]))[::-1]
    below = np.flatnonzero(envelope[1:] < max(0.05, 4.0 / math.sqrt(n)))
    last = int(below[0]) + 1 if below.size else nlags
    tau_int = float(max(1.0, 1.0 + 2.0 * np.sum(rho[1:last])))
    nw = int(math.floor(4 * (n / 100.0) ** (2.0 / 9.0)))
    return int(min(n // 4, max(nw, 2 * last))), tau_int


def _hac_cov(J: np.ndarray, resid: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Sandwich ``H^-1 S H^-1`` with ``S`` each step's HAC sum of scores (steps independent), and
    the textbook ``s^2 (J^T J)^-1`` beside it.

    Prewhitened (Andrews & Monahan 1992): where the residuals are positively
    correlated from one sample to the next (``phi``, their lag-1
    autocorrelation), the scores ``g_t = J_t r_t`` are whitened to
    ``g_t - phi g_{t-1}``, summed with a Bartlett window (statsmodels
    ``S_hac_simple``) and recoloured by ``1/(1 - phi)^2``. A long window on raw
    scores is biased low (at the solution the scores sum to zero), a short one
    misses slow noise; whitening needs only a short window.
    """
    from statsmodels.stats.sandwich_covariance import S_hac_simple

    H_inv = np.linalg.pinv(J.T @ J)
    S = np.zeros((J.shape[1], J.shape[1]))
    row, lags = 0, []
    for r in resid:
        m = r.size
        g = J[row:row + m] * r[:, None]
        row += m
        phi = float(np.clip((r[1:] @ r[:-1]) / max(r @ r, 1e-300), 0.0, 0.98)) if m > 2 else 0.0
        e_r = r[1:] - phi * r[:-1]
        e_g = g[1:] - phi * g[:-1]
        lag, _ = _acf_lag(e_r)
        S += S_hac_simple(e_g, nlags=lag) / (1.0 - phi) ** 2
        lags.append(lag)
    r_all = np.concatenate(resid)
    s2 = float(r_all @ r_all) / max(r_all.size - J.shape[1], 1)
    hac, iid = H_inv @ S @ H_inv, s2 * H_inv
    # A Bartlett HAC is biased low in short records (a few hundred samples: 20% in stderr for white
    # residuals); no parameter's stderr is let below the textbook one (correlations kept). A step's
    # offset w0 acts on few samples whose scores sum to zero inside one window: its HAC variance
    # vanishes (to rounding, either sign), and it takes the textbook row and column.
    flat = ~(np.diag(hac) > 1e-12 * np.diag(iid))
    hac[flat, :], hac[:, flat] = iid[flat, :], iid[:, flat]
    d_hac = np.diag(hac)
    scale = np.sqrt(np.maximum(1.0, np.divide(np.diag(iid), d_hac, out=np.ones_like(d_hac), where=d_hac > 0)))
    return hac * np.outer(scale, scale), iid, lags


def fit_steps(steps: list[Step], model: str, settings: MotorSettings = MotorSettings(),
              x_start: dict[str, float] | None = None, with_v0: bool = False) -> Fit:
    """Joint least-squares fit of ``model`` to ``steps``: ``K``, ``tau``, dead time (and the
    model's extra parameter, and with ``with_v0`` a dead zone ``V0``: ``w_ss = K (V - V0)``)
    shared, ``w0`` per step. The current-limit model also starts from the data's steepest slope
    and keeps the better of the two fits."""
    extra = mm.EXTRA[model]
    names = (["K", "tau", "dead_time"] + ([extra] if extra else []) + (["V0"] if with_v0 else [])
             + [f"w0_{i}" for i in range(len(steps))])
    n_shared = 3 + bool(extra) + with_v0
    K0 = float(np.median([s.K for s in steps]))
    tau0 = float(np.median([s.tau for s in steps]))
    dead0 = float(np.median([s.dead for s in steps]))
    dt = min(s.dt for s in steps)
    span = max(s.t_s[-1] - s.t_s[0] for s in steps)
    A0 = max(abs(K0 * s.v_after - s.w0) for s in steps)
    x0 = [K0, tau0, dead0]
    lo = [0.0 if K0 > 0 else -np.inf, dt / 10, -dt]
    hi = [np.inf if K0 > 0 else 0.0, 100 * span, span / 2]
    if model == "electrical":
        x0.append(0.1)
        lo.append(0.0)
        hi.append(0.9)
    elif model == "current_limit":
        x0.append(0.7 * tau0 / A0)           # a limit at 1.4 times the first-order initial slope
        lo.append(0.0)
        hi.append(100 * span / A0)
    if with_v0:
        x0.append(0.0)
        lo.append(-np.inf)
        hi.append(np.inf)
    for s in steps:
        x0.append(s.w0)
        lo.append(-np.inf)
        hi.append(np.inf)
    x0, lo, hi = np.array(x0), np.array(lo), np.array(hi)
    if x_start:
        for k, v in x_start.items():
            if k in names:
                x0[names.index(k)] = v
    x0 = np.clip(x0, lo, hi)
    fun, sizes = _residual_fn(steps, model, n_shared, with_v0)
    # First pass with a robust loss (outlier samples weigh little), then the plain least-squares fit the
    # covariance belongs to, started there.
    scale = max(3 * float(np.median([s.noise for s in steps])), 1e-6 * max(1.0, A0))
    starts = [x0]
    if model == "current_limit":
        # A ramp: the steepest smoothed slope is the limit; the end speed is a floor for K V.
        slopes = []
        for s in steps:
            k = np.flatnonzero(s.used & (s.t_s >= s.t_step))
            sm = _smooth(s.omega[k], max(5, k.size // 100))
            slopes.append(np.max(np.abs(np.gradient(sm, s.t_s[k]))))
        x1 = x0.copy()
        x1[3] = 1.0 / max(float(np.max(slopes)), 1e-12)
        x1[1] = tau0 / 2
        starts.append(np.clip(x1, lo, hi))
    sol, nfev = None, 0
    for xs in starts:
        first = least_squares(fun, xs, bounds=(lo, hi), x_scale="jac", loss="soft_l1", f_scale=scale,
                              max_nfev=settings.max_nfev, **SOLVER)
        trial = least_squares(fun, first.x, bounds=(lo, hi), x_scale="jac", max_nfev=settings.max_nfev, **SOLVER)
        nfev += first.nfev + trial.nfev
        if sol is None or trial.cost < sol.cost:
            sol = trial
    r = sol.fun
    resid, row = [], 0
    for m in sizes:
        resid.append(r[row:row + m])
        row += m
    cov, cov_iid, lags = _hac_cov(sol.jac, resid)
    return Fit(model=model, x=sol.x, names=names, lower=lo, upper=hi, resid=resid, jac=sol.jac, cov=cov,
               cov_iid=cov_iid, rss=float(r @ r), n=int(r.size), nfev=int(nfev),
               message=str(sol.message), success=bool(sol.status > 0), lags=lags, active=sol.active_mask)


def _collapsed(first: Fit, fit: Fit) -> Fit:
    """``fit`` of a model that holds the first-order one (the extra term at 0 is first order), or,
    when its extra term lowers the residual sum of squares by less than one residual variance, the
    first-order fit itself with that term at 0 and no standard error.

    Such a term is not determined by the steps: on a first-order motor a small electrical time
    constant trades off against the dead time, and a current limit that never binds changes
    nothing, so the solver stops anywhere along a valley whose floor is flat to the last digit
    (a 1e-12 change of the data moved them by 10 %). The first-order point is the one answer the
    data give, and the same on every machine.
    """
    extra = mm.EXTRA[fit.model]
    if extra is None or fit.rss < first.rss - first.rss / max(first.n - len(first.x), 1):
        return fit
    i = fit.names.index(extra)

    def insert(a, value, axis=0):
        return np.insert(np.asarray(a, dtype=float), i, value, axis=axis)

    cov, cov_iid = (np.insert(insert(c, 0.0, 0), i, 0.0, axis=1) for c in (first.cov, first.cov_iid))
    return Fit(model=fit.model, x=insert(first.x, 0.0), names=list(fit.names), lower=fit.lower,
               upper=fit.upper, resid=first.resid, jac=np.insert(first.jac, i, 0.0, axis=1), cov=cov,
               cov_iid=cov_iid, rss=first.rss, n=first.n, nfev=first.nfev, message=first.message,
               success=first.success, lags=first.lags, active=np.insert(first.active, i, -1))


def bic(fit: Fit, n_eff: float) -> float:
    """BIC on ``n_eff`` independent samples: ``n_eff ln(RSS/n) + p ln(n_eff)``."""
    return float(n_eff * math.log(max(fit.rss, 1e-300) / fit.n) + len(fit.x) * math.log(n_eff))


def _at_bound(fit: Fit, name: str) -> bool:
    """At its bound, and held there: freed, the Gauss-Newton step would carry it beyond the bound by
    more than 2 stderr (a parameter that merely touches its bound within its noise is not pinned)."""
    i = fit.names.index(name)
    if fit.active[i] == 0:
        return False
    r = np.concatenate(fit.resid)
    step = -(np.linalg.pinv(fit.jac.T @ fit.jac) @ (fit.jac.T @ r))[i]
    outward = step * fit.active[i] > 0
    return bool(outward and abs(step) > 2 * max(fit.se(name), 1e-300)) or fit.se(name) == 0


def _undetermined(fit: Fit, name: str) -> bool:
    """No standard error can be trusted: none at all, or the value sits on its bound (the solver's
    active set, or within 1e-6 of the bound's range: TRF keeps a term just inside its box), where
    the linearised covariance does not hold (a one-sided question, not a symmetric error)."""
    i = fit.names.index(name)
    se = fit.se(name)
    if not (se > 0 and math.isfinite(se)) or fit.active[i] != 0:
        return True
    lo, hi = fit.lower[i], fit.upper[i]
    if math.isfinite(lo) and math.isfinite(hi):
        return min(fit.x[i] - lo, hi - fit.x[i]) < 1e-6 * (hi - lo)
    return False


# ----------------------------------------------------------------------------- checks
def _saturation(s: Step, fit: Fit, index: int) -> None:
    """A plateau the speed reaches too abruptly for a lag: a saturating sensor. Leaves it out."""
    sign = 1.0 if fit.value("K") * s.v_after >= s.w0 else -1.0
    post = np.flatnonzero(s.used & (s.t_s >= s.t_step))
    w = sign * s.omega[post]
    t = s.t_s[post]
    sm = _smooth(w, max(5, post.size // 200))
    top = float(np.max(sm))
    rise = top - sign * fit.value(f"w0_{index}")
    band = max(5 * s.noise, 0.005 * abs(rise))
    near = sm >= top - band
    k_hit = int(np.argmax(near))
    tau = fit.value("tau")
    dwell = 0.3 * tau
    k_before = int(np.searchsorted(t, t[k_hit] - dwell))
    if k_before <= 0 or np.count_nonzero(near) < 10:
        return
    approach = (top - sm[k_before]) / band   # a lag's approach: exp(0.3) = 1.35 bands in 0.3 tau
    if approach < 3.0:
        return
    # Left out from two smoothing windows before the smoothed speed first comes within two bands of the
    # plateau: cut in time, not by value, and clear of the window whose noise decided the cut, so that
    # the noise of the samples kept is not selected.
    width = max(5, post.size // 200)
    plateau_idx = post[max(int(np.argmax(sm >= top - 2 * band)) - 2 * width, 0):]
    censored = Step(**{**s.__dict__, "used": s.used.copy(), "warnings": []})
    censored.used[plateau_idx] = False
    try:
        cf = fit_steps([censored], "first")
    except (ValueError, np.linalg.LinAlgError):
        return
    w_inf = sign * cf.value("K") * s.v_after
    if w_inf - top < 2 * band + 2 * abs(s.v_after) * cf.se("K"):
        return
    s.plateau = sign * top
    s.used[plateau_idx] = False
    beyond = (w_inf - top) / max(rise, 1e-12)
    extrapolated = (f"; K V lies {beyond:.0%} beyond the last speed seen, so K rests on the shape of the rise "
                    f"alone (step below the plateau to measure it)") if beyond > 0.2 else ""
    s.warnings.append(f"{s.name}: the speed stops at a plateau of {sign * top:.4g} rad/s below K V = "
                      f"{sign * w_inf:.4g} rad/s, reached at full slope: the speed sensor saturates; "
                      f"its {plateau_idx.size} samples there are left out{extrapolated}")


def _derived(K_u, tau_u, Jw: float, Kv: float, ra_measured: float | None, wheel: int, mo) -> dict[str, Any]:
    """Ra, Kt, b, K Kv with propagated uncertainty, and the assumption each rests on."""
    k_kv = K_u * Kv
    Ra = Kv * tau_u / (K_u * Jw)
    b = (Jw / tau_u) * (1 - k_kv)
    emf = Kv * Kv / Ra
    rated = (f"Kt = Kv = v_rated / no-load speed ({mo.no_load_rpm:g} rpm at {mo.v_rated:g} V), "
             f"J = J{wheel} from params.plant")
    no_load = {"Kt": Kv, "Kv": Kv, "Ra": Ra.n, "Ra_stderr": Ra.s, "b": b.n, "b_stderr": b.s,
               "drag_ratio": (b / emf).n, "assumption": rated}
    measured = None
    if ra_measured is not None:
        Kt_m = K_u * Jw * ra_measured / tau_u
        b_m = Jw / tau_u - Kt_m**2 / ra_measured
        measured = {"Kt": Kt_m.n, "Kt_stderr": Kt_m.s, "Kv": Kt_m.n, "Ra": ra_measured, "b": b_m.n,
                    "b_stderr": b_m.s, "drag_ratio": (b_m / (Kt_m**2 / ra_measured)).n,
                    "Kt_over_rated_Kv": (Kt_m / Kv).n,
                    "assumption": f"Ra measured ({ra_measured:g} ohm), Kv = Kt (SI), J = J{wheel} from params.plant"}
    return {"K_Kv": k_kv, "no_load": no_load, "measured": measured}


def _ufloats(fit: Fit):
    from uncertainties import correlated_values, ufloat

    x = [fit.value("K"), fit.value("tau")]
    c = fit.cov[:2, :2]
    try:
        return correlated_values(x, c)
    except Exception:   # a singular covariance: no correlation to carry
        return ufloat(x[0], math.sqrt(max(c[0, 0], 0))), ufloat(x[1], math.sqrt(max(c[1, 1], 0)))


def _voltage_check(per_step: list[dict[str, Any]]) -> dict[str, Any] | None:
    """``w_ss = K (V - V0)`` over the steps' own steady states, weighted; None below two voltages."""
    V = np.array([p["v_after_V"] for p in per_step])
    if np.unique(np.round(V, 6)).size < 2:
        return None
    wss = np.array([p["w_ss_rad_s"] for p in per_step])
    se = np.array([max(p["w_ss_stderr"], 1e-12) for p in per_step])
    A = np.column_stack([V, -np.ones_like(V)]) / se[:, None]
    coef, *_ = np.linalg.lstsq(A, wss / se, rcond=None)
    cov = np.linalg.pinv(A.T @ A)
    dof = V.size - 2
    chi2 = float(np.sum(((wss - (coef[0] * V - coef[1])) / se) ** 2))
    if dof > 0:
        cov = cov * max(1.0, chi2 / dof)
    K1, KV0 = coef
    V0 = KV0 / K1
    # delta method for V0 = (K V0) / K
    g = np.array([-KV0 / K1**2, 1.0 / K1])
    se_V0 = float(math.sqrt(max(g @ cov @ g, 0.0)))
    return {"K": float(K1), "K_stderr": float(math.sqrt(cov[0, 0])), "V0": float(V0), "V0_stderr": se_V0,
            "chi2": chi2, "dof": dof}


# ----------------------------------------------------------------------------- the command's core
def fit_motor(recordings: list[Recording], params: Params, wheel: int, *, ra_measured: float | None = None,
              settings: MotorSettings = MotorSettings()) -> dict[str, Any]:
    """See :func:`_fit_motor`; BLAS runs on one thread (on a shared 2-core machine a threaded SVD of
    the tall Jacobian costs five times more than one thread: benchmarks/coverage_motor.py)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _fit_motor(recordings, params, wheel, ra_measured=ra_measured, settings=settings)


def _fit_motor(recordings: list[Recording], params: Params, wheel: int, *, ra_measured: float | None = None,
               settings: MotorSettings = MotorSettings()) -> dict[str, Any]:
    """Fit ``K``, ``tau``, dead time to step responses of one wheel, then derive ``Kt``, ``Ra``, ``b``.

    Parameters
    ----------
    recordings : steps (``t_s`` [s], ``voltage_V`` [V], ``omega_rad_s`` [rad/s])
    params : Params
        ``plant`` gives the wheel's inertia ``J``; ``motor`` the rated no-load
        speed (``Kv``) and the paper's values for comparison.
    wheel : 1 or 2
    ra_measured : armature resistance measured across the terminals [ohm], optional

    Raises
    ------
    UserError
        When no value of the result can be trusted (exit 2, nothing written).
    """
    if not recordings:
        raise UserError("fit motor: no step recordings given")
    if wheel not in (1, 2):
        raise UserError(f"--wheel {wheel}: must be 1 or 2")
    if ra_measured is not None and not ra_measured > 0:
        raise UserError(f"--ra-measured {ra_measured!r}: must be a positive resistance [ohm]")
    if settings.model not in ("auto",) + mm.MODELS:
        raise UserError(f"identify.motor.model = {settings.model!r}: must be auto, {', '.join(mm.MODELS)}")
    warnings: list[str] = []
    steps: list[Step] = []
    refused: list[str] = []
    for r in recordings:
        try:
            steps.append(prepare_step(r, settings))
        except UserError as exc:
            if len(recordings) == 1:
                raise
            refused.append(str(exc))
    if not steps:
        raise UserError("fit motor: no step is usable: " + "; ".join(refused))
    for msg in refused:
        warnings.append(f"{msg}: the step is left out")
    names = ", ".join(s.name for s in steps)

    # Saturation: judged on a first-order fit of each step, which then leaves the plateau out.
    pre = fit_steps(steps, "first", settings)
    for i, s in enumerate(steps):
        _saturation(s, pre, i)
    for s in steps:
        warnings.extend(s.warnings)

    models = mm.MODELS if settings.model == "auto" else (settings.model,)
    start = {"K": pre.value("K"), "tau": pre.value("tau"), "dead_time": pre.value("dead_time")}
    fits = {m: fit_steps(steps, m, settings, start) for m in models}
    if "first" in fits:
        fits = {m: _collapsed(fits["first"], f) for m, f in fits.items()}
    best_rss = min(fits.values(), key=lambda f: f.rss)     # "first" on a tie (a collapsed candidate)
    tau_int = float(np.mean([_acf_lag(r)[1] for r in best_rss.resid]))
    n_eff = float(max(round(best_rss.n / tau_int), 10))    # whole samples: no last-digit noise in the BICs
    bics = {m: bic(f, n_eff) for m, f in fits.items()}
    chosen = "first" if "first" in fits else models[0]
    alt = min((m for m in fits if m != chosen), key=lambda m: bics[m], default=None)
    if alt is not None and bics[chosen] - bics[alt] > BIC_DECISIVE:
        warnings.append(f"{names}: the residuals of the first-order fit are structured (not first order): "
                        f"the {mm.DESCRIBE[alt]} fits better (BIC lower by {bics[chosen] - bics[alt]:.0f} on "
                        f"{n_eff:.0f} effective samples); K and tau are that model's")
        chosen = alt
    fit = fits[chosen]
    if not fit.success or not np.all(np.isfinite(fit.x)):
        raise UserError(f"{names}: the step fit did not converge ({fit.message})")
    for key, why in (("K", "the speed does not follow the voltage"),
                     ("tau", "the response is a jump, faster than the samples can show (a corrupt log, "
                             "or the speed sensor's own filter)")):
        below_sample = key == "tau" and fit.value(key) < min(x.dt for x in steps)
        pinned = _at_bound(fit, key) or fit.se(key) == 0 or below_sample
        if pinned:
            raise UserError(f"{names}: {key} = {fit.value(key):.4g} is pinned at its bound (or below one "
                            f"sample): {why}; "
                            f"no value of the fit can be trusted")
    if _at_bound(fit, "dead_time") and fit.value("dead_time") > 0:
        warnings.append(f"{names}: the dead time is pinned at its upper bound {fit.value('dead_time'):.4g} s: "
                        f"the speed barely moves in the record")
    elif _at_bound(fit, "dead_time") and fit.value("dead_time") < 0:
        warnings.append(f"{names}: the dead time is pinned at its lower bound (-1 sample): the speed moves "
                        f"before the log shows the voltage (misaligned columns?)")

    # Per-step fits and the scatter between them.
    per_step_fits = [fit] if len(steps) == 1 else [fit_steps([s], chosen, settings, start) for s in steps]
    per_step = []
    for i, s in enumerate(steps):
        f1 = per_step_fits[i]
        wi = 0 if len(steps) > 1 else i
        r_i = fit.resid[i]
        Ki, se_Ki = f1.value("K"), f1.se("K")
        per_step.append({
            **s.rec.source(), "t_step_s": s.t_step, "v_before_V": s.v_before, "v_after_V": s.v_after,
            "w0_rad_s": float(fit.value(f"w0_{i}")), "w0_stderr": fit.se(f"w0_{i}"),
            "K": Ki, "K_stderr": se_Ki, "tau": f1.value("tau"), "tau_stderr": f1.se("tau"),
            "dead_time": f1.value("dead_time"), "dead_time_stderr": f1.se("dead_time"), "w_ss_rad_s": Ki * s.v_after, "w_ss_stderr": abs(se_Ki * s.v_after),
            "rmse_rad_s": float(math.sqrt(r_i @ r_i / max(r_i.size, 1))), "noise_rad_s": s.noise,
            "samples_used": int(r_i.size), "hac_lag_samples": f1.lags[wi],
            "sensor": (f"pulse tachometer, {s.step_rad:.4g} rad per pulse (from the hold times)"
                       if s.step_rad else "speed read as sampled"),
            "t_cut_s": s.t_cut, "plateau_rad_s": s.plateau, "warnings": s.warnings,
        })
    inflate = {"K": 1.0, "tau": 1.0}
    spread = None
    vcheck = _voltage_check(per_step) if len(steps) >= 2 else None
    dead_zone = bool(vcheck and abs(vcheck["V0"]) > Z_WARN * vcheck["V0_stderr"])
    if dead_zone:
        fit_v0 = fit_steps(steps, chosen, settings, start, with_v0=True)
        # The steps' own steady speeds said V0; the joint fit with V0 must say it too.
        dead_zone = abs(fit_v0.value("V0")) > Z_WARN * fit_v0.se("V0")
    if dead_zone:
        fit = fit_v0
        warnings.append(f"{names}: K depends on the voltage: the steady speeds follow w_ss = K (V - V0) with "
                        f"V0 = {fit.value('V0'):.3g} +- {fit.se('V0'):.2g} V (a dead zone, or Coulomb friction "
                        f"in the motor), not K V; K and tau are from the fit with V0")
    if len(steps) >= 2:
        spread = {}
        for key in ("K", "tau"):
            vals = np.array([p[key] for p in per_step])
            ses = np.array([max(p[f"{key}_stderr"], 1e-300) for p in per_step])
            chi2 = float(np.sum(((vals - fit.value(key)) / ses) ** 2))
            birge = math.sqrt(chi2 / (len(steps) - 1))
            p_value = float(chi2_dist.sf(chi2, len(steps) - 1))
            spread[key] = {"std": float(np.std(vals, ddof=1)), "chi2": chi2, "dof": len(steps) - 1,
                           "birge_ratio": birge, "p_value": p_value}
            if p_value < 0.01 and not (key == "K" and dead_zone):
                inflate[key] = birge
                warnings.append(f"{names}: the steps disagree on {key} ({', '.join(f'{v:.4g}' for v in vals)}; "
                                f"{birge:.1f} times their standard errors, p = {p_value:.2g}): its stderr is "
                                f"widened by that ratio")

    # The result: K, tau with HAC stderr (widened by the steps' scatter), the derived values.
    cov = fit.cov.copy()
    for j, key in enumerate(("K", "tau")):
        cov[j, :] *= inflate[key]
        cov[:, j] *= inflate[key]
    fit.cov = cov
    K, tau, dead = fit.value("K"), fit.value("tau"), fit.value("dead_time")
    se_K, se_tau, se_dead = fit.se("K"), fit.se("tau"), fit.se("dead_time")
    pl, mo = params.plant, params.motor
    Jw = pl.J1 if wheel == 1 else pl.J2
    Kv = kv_from_no_load(mo.no_load_rpm, mo.v_rated)
    K_u, tau_u = _ufloats(fit)
    d = _derived(K_u, tau_u, Jw, Kv, ra_measured, wheel, mo)
    no_load, measured = d["no_load"], d["measured"]
    k_kv, k_kv_se = d["K_Kv"].n, d["K_Kv"].s
    notes = []
    if k_kv > 1 + 2 * k_kv_se:
        warnings.append(f"{names}: K Kv = {k_kv:.4f} > 1 makes the drag b = {no_load['b']:.3g} N m s/rad negative "
                        f"under the assumption Kt = Kv from the rated no-load speed ({mo.no_load_rpm:g} rpm at "
                        f"{mo.v_rated:g} V): the wheel outruns it; check motor.no_load_rpm or the speed's scale")
    elif k_kv > 1:
        notes.append(f"K Kv = {k_kv:.4f} exceeds 1 by less than 2 stderr: drag consistent with zero")
    if measured and measured["b"] < -2 * measured["b_stderr"]:
        warnings.append(f"{names}: b = {measured['b']:.3g} N m s/rad < 0 under the measured Ra = {ra_measured:g} "
                        f"ohm (--ra-measured): with it Kt^2/Ra exceeds J/tau; the ohmmeter reading is too high "
                        f"(the leads' or a driver's resistance included?) or J is off")
    derived = measured or no_load
    if derived["Ra"] <= 0:
        warnings.append(f"{names}: Ra = {derived['Ra']:.3g} ohm <= 0 under the assumption {derived['assumption']}")
    extra = mm.EXTRA[chosen]
    extra_se = fit.se(extra) if extra else None
    if extra and _undetermined(fit, extra):
        warnings.append(f"{names}: {extra} = {fit.value(extra):.3g} has no standard error (at its bound): "
                        f"the {chosen} model's extra term is not determined by these steps; compare the "
                        f"first-order candidate")
        extra_se = None
    candidates = [{"model": m, "values": {k: f.value(k) for k in f.names if not k.startswith("w0_")},
                   "stderr": {k: (f.se(k) or None) for k in f.names if not k.startswith("w0_")},
                   "rmse_rad_s": math.sqrt(f.rss / f.n), "bic": bics[m]} for m, f in fits.items()]
    verdict = "misfit" if warnings else "good"
    out = {
        "wheel": wheel,
        "verdict": verdict,
        "verdict_reason": warnings[0] if warnings else (f"first-order fit within its residuals; "
                                                        f"RMS {math.sqrt(fit.rss / fit.n):.3g} rad/s"),
        "warnings": warnings,
        "model": chosen, "model_description": mm.DESCRIBE[chosen],
        "K": K, "K_stderr": se_K, "tau": tau, "tau_stderr": se_tau,
        "dead_time": dead, "dead_time_stderr": se_dead,
        "Kt": derived["Kt"], "Kv": derived["Kv"], "Ra": derived["Ra"], "b": derived["b"],
        "b_stderr": derived["b_stderr"], "drag_ratio": derived["drag_ratio"],
        "K_Kv": k_kv, "K_Kv_stderr": k_kv_se,
        "J": Jw, "J_assumption": f"J{wheel} = m r^2 / 2 from params.plant, taken as exact",
        "basis": "measured Ra" if measured else "rated no-load speed",
        "assumption": derived["assumption"],
        "from_no_load_speed": no_load,
        "from_measured_Ra": measured,
        "rmse_rad_s": float(math.sqrt(fit.rss / fit.n)), "n_samples": fit.n,
        "n_effective": n_eff,
        "stderr_method": ("HAC (AR(1)-prewhitened Newey-West, Bartlett window per step from the residuals' "
                          "autocorrelation, statsmodels S_hac_simple) sandwich on the Jacobian, never below the "
                          "textbook s^2 (J^T J)^-1 one, widened by the Birge ratio "
                          "of the steps' scatter when they disagree (chi-square p < 0.01); derived values by the "
                          "uncertainties package"),
        "stderr_iid": {k: float(math.sqrt(max(fit.cov_iid[i, i], 0))) for i, k in enumerate(fit.names[:3])},
        "hac_lag_samples": fit.lags,
        "notes": notes,
        "candidates": candidates,
        "between_steps": spread,
        "voltage_check": vcheck,
        "solver": {"method": "scipy.optimize.least_squares (trf, x_scale='jac', central differences, "
                             "ftol = xtol = gtol = 1e-12; soft_l1 first pass)",
                   # no evaluation count: it is the search's path, not its answer, and moves with
                   # the data's last bits where the answer does not
                   "converged": fit.success, "message": fit.message,
                   "initial": {"K": float(np.median([s.K for s in steps])),
                               "tau": float(np.median([s.tau for s in steps])),
                               "dead_time": float(np.median([s.dead for s in steps]))}},
        "paper": {"K": mo.K, "tau": mo.tau, "Kt": mo.Kt, "Kv": mo.Kv, "Ra": mo.Ra},
        "steps": per_step,
        "sources": [{"file": str(s.rec.path), "sha256": s.rec.sha256} for s in steps],
    }
    if dead_zone:
        out["V0"], out["V0_stderr"] = fit.value("V0"), fit.se("V0")
    if extra:
        out[extra] = fit.value(extra)
        out[extra + "_stderr"] = extra_se      # None, never 0, when the term sits at its bound
    if measured:
        out["Kt_stderr"] = measured["Kt_stderr"]
        out["Ra_assumption"] = "measured"
        out["Kv_assumption"] = "Kv = Kt in SI units"
    else:
        out["Ra_stderr"] = no_load["Ra_stderr"]
        out["Kt_assumption"] = out["Kv_assumption"] = no_load["assumption"]
    return out
