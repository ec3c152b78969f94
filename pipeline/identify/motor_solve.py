"""One response model fitted jointly to voltage steps, to its optimum, with HAC standard errors.

The residual is the speed recorded minus the model's read through the sensor
(:mod:`pipeline.identify.motor_models`), over each step's used samples; ``K``, ``tau``,
the dead time (and the model's extra term, and a dead zone ``V0``) shared, ``w0`` per
step. The Jacobian is a complex step through the closed forms (every branch decided on
the real part): exact to rounding, so the solver (:func:`pipeline.identify.lsq.solve`)
stops at the optimum to machine precision and the test on the cost says it did;
a stop it does not accept is restarted from perturbed starts. A robust first pass
(``soft_l1``) comes first, so that outlier samples do not choose the basin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from pipeline.identify import lsq
from pipeline.identify import motor_models as mm
from pipeline.identify.hac import acf, hac_meat
from pipeline.identify.motor_prep import Step, smooth
from pipeline.model.params import IdentifyMotor as MotorSettings

CS_STEP = 1e-30    # complex step: far below any parameter's rounding, far above underflow
OPTIMISER_NEGLIGIBLE = 0.05   # the optimiser's own uncertainty counts once above this fraction of a stderr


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
    gap: float = 0.0                 # the cost test at the stop (lsq.gauss_newton_gap)
    converged: bool = True
    starts: int = 1                  # local solves run (restarts included)
    optimiser: np.ndarray | None = None   # the optimiser's own uncertainty, in cov already (0: negligible)

    def value(self, name: str) -> float:
        return float(self.x[self.names.index(name)])

    def se(self, name: str) -> float:
        i = self.names.index(name)
        return float(math.sqrt(max(self.cov[i, i], 0.0)))


class StepProblem:
    """Recorded minus modelled speed of every step, and its complex-step Jacobian."""

    def __init__(self, steps: list[Step], model: str, n_shared: int, with_v0: bool = False):
        self.model, self.n_shared, self.with_v0 = model, n_shared, with_v0
        self.prepared = []
        for s in steps:
            idx = np.flatnonzero(s.used)
            interval = s.interval[idx] if s.interval is not None else None
            self.prepared.append((s.t_s[idx] - s.t_step - s.edge_lag, s.omega[idx], interval, s.v_after))
        self.sizes = [p[1].size for p in self.prepared]

    def _one(self, x: np.ndarray, i: int) -> np.ndarray:
        u0, w, interval, V = self.prepared[i]
        K, tau, dead = x[0], x[1], x[2]
        extra = x[3] if mm.EXTRA[self.model] else 0.0
        V0 = x[self.n_shared - 1] if self.with_v0 else 0.0
        w0 = x[self.n_shared + i]
        residual: np.ndarray = w - mm.predict(self.model, u0 - dead, w0, K * (V - np.sign(V) * V0) - w0, tau, extra,
                                              interval)
        return residual

    def residuals(self, x: np.ndarray) -> np.ndarray:
        return np.concatenate([self._one(x, i) for i in range(len(self.prepared))])

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """``d residual / d x`` by complex steps; a step's ``w0`` moves only its own rows."""
        J = np.zeros((sum(self.sizes), x.size))
        rows = np.cumsum([0, *self.sizes])
        for j in range(x.size):
            z = x.astype(complex)
            z[j] += 1j * CS_STEP
            own = j - self.n_shared
            if own >= 0:
                J[rows[own]:rows[own + 1], j] = self._one(z, own).imag / CS_STEP
            else:
                J[:, j] = self.residuals(z).imag / CS_STEP
        return J


def acf_lag(r: np.ndarray) -> tuple[int, float]:
    """HAC window [samples] and integrated autocorrelation time of residuals ``r``.

    The correlation has died out at the lag beyond which no autocorrelation
    reaches 0.05 in magnitude, or 4/sqrt(n) (four times the estimate's own
    noise for white residuals), whichever is larger (an envelope: a pulse
    timer's quantum beats with the pulse interval and gives an oscillating,
    slowly decaying correlation); the Bartlett window is twice that (its weights fall
    linearly), at least the Newey-West rule ``4 (n/100)^(2/9)``, at most n/4.
    """
    n = r.size
    nlags = max(1, min(n // 4, 5000))
    rho = acf(r - r.mean(), nlags=nlags)
    envelope = np.maximum.accumulate(np.abs(rho[::-1]))[::-1]
    below = np.flatnonzero(envelope[1:] < max(0.05, 4.0 / math.sqrt(n)))
    last = int(below[0]) + 1 if below.size else nlags
    tau_int = float(max(1.0, 1.0 + 2.0 * np.sum(rho[1:last])))
    nw = int(math.floor(4 * (n / 100.0) ** (2.0 / 9.0)))
    return int(min(n // 4, max(nw, 2 * last))), tau_int


def hac_cov(J: np.ndarray, resid: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Sandwich ``H^-1 S H^-1`` with ``S`` each step's HAC sum of scores (steps independent), and
    the textbook ``s^2 (J^T J)^-1`` beside it.

    Prewhitened (Andrews & Monahan 1992): where the residuals are positively
    correlated from one sample to the next (``phi``, their lag-1
    autocorrelation), the scores ``g_t = J_t r_t`` are whitened to
    ``g_t - phi g_{t-1}``, summed with a Bartlett window (statsmodels'
    ``S_hac_simple``, by FFT: :func:`pipeline.identify.hac.hac_meat`) and recoloured by
    ``1/(1 - phi)^2``. A long window on raw scores is biased low (at the solution the
    scores sum to zero), a short one misses slow noise; whitening needs only a short window.
    """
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
        lag, _ = acf_lag(e_r)
        S += hac_meat(e_g, lag) / (1.0 - phi) ** 2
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
    names, n_shared, x0, lo, hi, A0 = _start_vector(steps, model, with_v0, x_start)
    prob = StepProblem(steps, model, n_shared, with_v0)
    # First pass with a robust loss (outlier samples weigh little), then the plain least-squares fit the
    # covariance belongs to, started there.
    scale = max(3 * float(np.median([s.noise for s in steps])), 1e-6 * max(1.0, A0))
    starts = [x0]
    if model == "current_limit":
        starts.append(_ramp_start(steps, x0, lo, hi))
    sol, nfev, runs = _solve(prob, starts, lo, hi, settings.max_nfev, scale)
    r = sol.fun
    resid, row = [], 0
    for m in prob.sizes:
        resid.append(r[row:row + m])
        row += m
    cov, cov_iid, lags = hac_cov(sol.jac, resid)
    # A stop that failed the cost test even after the restarts: the Gauss-Newton step still left is the
    # optimiser's own uncertainty, added to the covariance where it is not negligible.
    left = np.zeros(sol.x.size)
    if sol.ok and not sol.converged:
        _, step = lsq.gauss_newton_gap(sol.jac, sol.fun, sol.x, lo, hi)
        left = np.where(np.abs(step) > OPTIMISER_NEGLIGIBLE * np.sqrt(np.maximum(np.diag(cov), 0.0)),
                        np.abs(step), 0.0)
        cov = cov + np.diag(left**2)
    return Fit(model=model, x=sol.x, names=names, lower=lo, upper=hi, resid=resid, jac=sol.jac, cov=cov,
               cov_iid=cov_iid, rss=sol.cost, n=int(r.size), nfev=int(nfev), message=sol.message,
               success=sol.ok, lags=lags, active=sol.active, gap=sol.gap, converged=sol.converged, starts=runs,
               optimiser=left)


def _start_vector(steps: list[Step], model: str, with_v0: bool, x_start: dict[str, float] | None
                  ) -> tuple[list[str], int, np.ndarray, np.ndarray, np.ndarray, float]:
    """The parameters' names, how many are shared, their start and bounds from the steps' guesses,
    and the guessed largest speed change ``A0`` [rad/s] (the scale of the robust first pass)."""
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
    x, lower, upper = np.array(x0), np.array(lo), np.array(hi)
    if x_start:
        for k, v in x_start.items():
            if k in names:
                x[names.index(k)] = v
    return names, n_shared, np.clip(x, lower, upper), lower, upper, A0


def _ramp_start(steps: list[Step], x0: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The current-limit model's second start: a ramp, its steepest smoothed slope the limit."""
    slopes = []
    for s in steps:
        k = np.flatnonzero(s.used & (s.t_s >= s.t_step))
        sm = smooth(s.omega[k], max(5, k.size // 100))
        slopes.append(np.max(np.abs(np.gradient(sm, s.t_s[k]))))
    x1 = x0.copy()
    x1[3] = 1.0 / max(float(np.max(slopes)), 1e-12)
    x1[1] = float(np.median([s.tau for s in steps])) / 2
    return np.asarray(np.clip(x1, lo, hi), dtype=float)


def _solve(prob: StepProblem, starts: list[np.ndarray], lo: np.ndarray, hi: np.ndarray, max_nfev: int,
           scale: float) -> tuple[lsq.Solution, int, int]:
    """The best plain least-squares solution from ``starts`` (each first polished with a robust loss),
    restarted where it failed the cost test; with the evaluations and runs it took."""
    sol, nfev, runs = None, 0, 0
    for xs in starts:
        first = lsq.solve(prob.residuals, prob.jacobian, xs, lo, hi, max_nfev, loss="soft_l1", f_scale=scale)
        trial = lsq.solve(prob.residuals, prob.jacobian, first.x if first.ok else xs, lo, hi, max_nfev)
        nfev += first.nfev + trial.nfev
        runs += 1
        if trial.ok and (sol is None or trial.cost < sol.cost):
            sol = trial
        elif sol is None:
            sol = trial
    sol = cast(lsq.Solution, sol)   # starts holds x0 at least: the loop set it
    if sol.ok and not sol.converged:
        for _, s in lsq.restarts(prob.residuals, prob.jacobian, sol, lo, hi, max_nfev):
            nfev += s.nfev
            runs += 1
            if s.ok and s.cost < sol.cost:
                sol = s
    return sol, nfev, runs


def collapse_extra(first: Fit, fit: Fit) -> Fit:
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

    def insert(a: ArrayLike, value: float, axis: int = 0) -> np.ndarray:
        return np.insert(np.asarray(a, dtype=float), i, value, axis=axis)

    cov, cov_iid = (np.insert(insert(c, 0.0, 0), i, 0.0, axis=1) for c in (first.cov, first.cov_iid))
    return Fit(model=fit.model, x=insert(first.x, 0.0), names=list(fit.names), lower=fit.lower,
               upper=fit.upper, resid=first.resid, jac=np.insert(first.jac, i, 0.0, axis=1), cov=cov,
               cov_iid=cov_iid, rss=first.rss, n=first.n, nfev=first.nfev, message=first.message,
               success=first.success, lags=first.lags, active=np.insert(first.active, i, -1),
               gap=first.gap, converged=first.converged, starts=first.starts,
               optimiser=None if first.optimiser is None else insert(first.optimiser, 0.0))


def bic(fit: Fit, n_eff: float) -> float:
    """BIC on ``n_eff`` independent samples: ``n_eff ln(RSS/n) + p ln(n_eff)``."""
    return float(n_eff * math.log(max(fit.rss, 1e-300) / fit.n) + len(fit.x) * math.log(n_eff))


def at_bound(fit: Fit, name: str) -> bool:
    """At its bound, and held there: freed, the Gauss-Newton step would carry it beyond the bound by
    more than 2 stderr (a parameter that merely touches its bound within its noise is not pinned)."""
    i = fit.names.index(name)
    if fit.active[i] == 0:
        return False
    r = np.concatenate(fit.resid)
    step = -(np.linalg.pinv(fit.jac.T @ fit.jac) @ (fit.jac.T @ r))[i]
    outward = step * fit.active[i] > 0
    return bool(outward and abs(step) > 2 * max(fit.se(name), 1e-300)) or fit.se(name) == 0


def undetermined(fit: Fit, name: str) -> bool:
    """No standard error can be trusted: none at all, or the value sits on its bound (the solver's
    active set, or within 1e-6 of the bound's range: TRF keeps a term just inside its box), where
    the linearised covariance does not hold (a one-sided question, not a symmetric error)."""
    i = fit.names.index(name)
    se = fit.se(name)
    if not (se > 0 and math.isfinite(se)) or fit.active[i] != 0:
        return True
    lo, hi = fit.lower[i], fit.upper[i]
    if math.isfinite(lo) and math.isfinite(hi):
        near_bound: bool = min(fit.x[i] - lo, hi - fit.x[i]) < 1e-6 * (hi - lo)
        return near_bound
    return False
