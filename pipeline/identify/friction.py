"""Friction and rod inertia from free swings (docs/model.md section 3, paper eq. 8-9, Fig. 2).

Several recordings are fitted jointly by bounded nonlinear least squares
(:func:`scipy.optimize.least_squares`, trust-region reflective,
``x_scale='jac'``): the shared ratios ``G/I``, ``Cv/I``, ``Cc/I`` (and
``Cq/I`` for the ``vcq`` model) of the free response, and for each recording
its start (a release instant from rest, or the angle and rate of a swing
already under way) and the sensor's angle offset. A decay recorded to rest has
one cost basin per half swing at which the model sticks; the fit tries the
neighbouring ones and keeps the lowest (see :func:`_other_stick_basins`). With ``G`` from the masses
(``params.plant``) the ratios give the rod's effective inertia ``I``, ``Cv``,
``Cc`` and ``Cq``; ``I`` is compared with ``I_arm`` (wheels free) and ``I_eq``
(wheels locked) to say which hypothesis the data support.

Two friction models are candidates: ``vc`` (viscous + Coulomb, the paper's)
and ``vcq`` (plus quadratic drag). ``auto`` fits both and keeps ``vcq`` only
if its BIC, counted on the residuals' effective number of independent samples,
is lower and ``Cq`` is above ``sqrt(ln n_eff)`` (at least 2) standard errors
(see :func:`_choose`), or if ``vc`` leaves a
structured residual that ``vcq`` removes. The structure check looks at the
amplitude error swing by swing: a model whose damping has the wrong amplitude
dependence leaves a smooth pattern there (see :func:`swing_structure`).

Standard errors are the sandwich form with a Newey-West (Bartlett) estimate of
the residuals' correlation (:func:`statsmodels.stats.sandwich_covariance.S_hac_simple`),
its window at least ``hac_lag_s`` and six times the residuals' own correlation
length, or, where larger, the covariance clustered by half swing, each half
swing's residual corrected for the fit's leverage there (CR2, see
:func:`_cr2_residual`): a misfit's slowly varying residual widens them. With
several recordings each is also fitted alone and the spread between them
(divided by sqrt(N)) is a floor under the joint stderr.

Verdicts: ``good``; ``misfit`` (exit 0, with the likely cause and remedy in one
line); ``unusable`` (:class:`~pipeline.errors.UserError`, exit 2, no output):
fewer than two full swings, no motion, not converged, ``G/I`` at its bound (an
artificial box edge), a stderr of 0. A friction term on its natural bound 0
("no such friction") is not a failure: it is listed in ``at_bounds`` with a
one-sided upper limit ``<name>_upper`` instead of a symmetric interval.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats
from scipy.optimize import least_squares
from statsmodels.stats.sandwich_covariance import S_hac_simple
from threadpoolctl import threadpool_limits

from pipeline.errors import UserError
from pipeline.identify.drop_model import free_response, scaled_plant, set_ratios
from pipeline.identify.drop_prep import MIN_SWINGS, DropWindow, prepare_drop
from pipeline.identify.recording import Recording
from pipeline.model.params import IdentifyFriction, Params

MODELS = ("vc", "vcq")
SHARED = {"vc": ("G_over_I", "Cv_over_I", "Cc_over_I"),
          "vcq": ("G_over_I", "Cv_over_I", "Cc_over_I", "Cq_over_I")}
N_PER_DROP = 3        # (t0 or theta0), (theta0 or omega0), offset
STRUCTURE_P = 1e-3    # a swing pattern this unlikely under white residuals is a misfit
HAC_CORR_LENGTHS = 6    # Bartlett window in residual correlation lengths (1/e): 2 undercovered (benchmark)
MISFIT_FLOOR_RATIO = 5.0    # a residual this many sensor floors above is a misfit whatever its shape

FrictionSettings = IdentifyFriction   # how the drop fit runs: the schema's identify.friction


@dataclass
class _Problem:
    drops: list[DropWindow]
    settings: FrictionSettings
    n_shared: int
    plant: np.ndarray

    def _unpack(self, x: np.ndarray, i: int) -> tuple[float, float, float, float]:
        """(t0, theta0, omega0, offset) of drop ``i``."""
        w = self.drops[i]
        p1, p2, off = x[self.n_shared + N_PER_DROP * i: self.n_shared + N_PER_DROP * (i + 1)]
        if w.from_rest:
            return p1, p2, 0.0, off
        return w.t0_s, p1, p2, off

    def _ratios(self, x: np.ndarray) -> tuple[float, float, float, float]:
        e = x[3] if self.n_shared == 4 else 0.0
        return x[0], x[1], x[2], e

    def model_one(self, x: np.ndarray, i: int, ratios=None) -> tuple[np.ndarray, np.ndarray]:
        w = self.drops[i]
        a, c, d, e = ratios if ratios is not None else self._ratios(x)
        set_ratios(self.plant, a, c, d, e)
        t0, th0, om0, off = self._unpack(x, i)
        theta = np.empty(w.t_s.size)
        omega = np.empty(w.t_s.size)
        free_response(self.plant, th0, om0, w.t_s - t0, self.settings.dt, theta, omega)
        return theta + off, omega

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """Recorded minus modelled angle of every drop in its window [rad]."""
        return np.concatenate([w.theta_rad - self.model_one(x, i)[0] for i, w in enumerate(self.drops)])

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """Forward differences; the release instant by the model's rate, the offset exactly."""
        n = sum(w.t_s.size for w in self.drops)
        J = np.zeros((n, x.size))
        rs = self.settings.rel_step
        a = max(abs(x[0]), 1e-9)
        scale = [a, math.sqrt(a), a, 1e-2][:self.n_shared]
        base = []
        row = 0
        for i, w in enumerate(self.drops):
            m = w.t_s.size
            th, om = self.model_one(x, i)
            base.append(th)
            col = self.n_shared + N_PER_DROP * i
            if w.from_rest:
                J[row:row + m, col] = om          # d(-theta(t - t0))/dt0 = +omega
                h = 1e-4
                xp = x.copy()
                xp[col + 1] += h
                J[row:row + m, col + 1] = -(self.model_one(xp, i)[0] - th) / h
            else:
                for k, h in ((0, 1e-4), (1, 1e-4 * math.sqrt(a))):
                    xp = x.copy()
                    xp[col + k] += h
                    J[row:row + m, col + k] = -(self.model_one(xp, i)[0] - th) / h
            J[row:row + m, col + 2] = -1.0
            row += m
        for k in range(self.n_shared):
            h = max(abs(x[k]), scale[k]) * rs
            xp = x.copy()
            xp[k] += h
            row = 0
            for i, w in enumerate(self.drops):
                m = w.t_s.size
                J[row:row + m, k] = -(self.model_one(xp, i)[0] - base[i]) / h
                row += m
        return J



def _sd(var: float, unit=float) -> float | None:
    """A nuisance parameter's standard error (in ``unit``), or None where rounding left its variance below 0."""
    return unit(math.sqrt(var)) if var >= 0 else None

def _x0(drops: list[DropWindow], model: str, shared: np.ndarray | None = None) -> np.ndarray:
    def med(values: list[float]) -> float:
        values = [v for v in values if math.isfinite(v)]
        return float(np.median(values)) if values else 0.0

    a = med([w.g_over_i for w in drops])
    if shared is None:
        c = max(med([w.cv_over_i for w in drops]), 1e-4 * math.sqrt(a))
        d = max(med([w.cc_over_i for w in drops]), 1e-4 * a)
        e = med([w.cq_over_i for w in drops])
        shared = np.array([a, c, d, e][:len(SHARED[model])])
    x0 = list(shared)
    for w in drops:
        if w.from_rest:
            x0 += [w.t0_s, w.theta0_rad, w.offset_rad]
        else:
            x0 += [w.theta0_rad, w.omega0_rad_s, w.offset_rad]
    return np.array(x0, dtype=float)


def _starts(drops: list[DropWindow], model: str, prior: dict[str, np.ndarray]) -> list[tuple[str, np.ndarray]]:
    """Starts: the decrement split, then all viscous, all Coulomb; vcq also from vc's answer."""
    x0 = _x0(drops, model)
    a = x0[0]
    out = [("decrement split", x0)]
    if model == "vcq" and "vc" in prior:
        # vc's answer with no drag, and with the decrements' drag: vcq can only do better than vc.
        x = np.insert(prior["vc"], 3, 0.0)
        out.insert(0, ("from vc", x))
        if x0[3] > 0:
            y = x.copy()
            y[3] = x0[3]
            out.insert(1, ("from vc, decrement drag", y))
    for label, c, d in (("all viscous", np.median([w.cv_only_over_i for w in drops]), 0.0),
                        ("all Coulomb", 0.0, np.median([w.cc_only_over_i for w in drops]))):
        x = x0.copy()
        x[1], x[2] = max(float(c), 1e-4 * math.sqrt(a)), max(float(d), 1e-4 * a)
        if model == "vcq":
            x[3] = 0.0
        out.append((label, x))
    return out


def _hac(G: np.ndarray, res: np.ndarray, rate: float, min_lag_s: float) -> tuple[np.ndarray, int]:
    """Newey-West meat of one recording and its window [samples].

    The window covers ``min_lag_s`` and twice the lag at which the residuals'
    autocorrelation first falls below 1/e (at most a third of the record).
    """
    m = res.size
    r = res - res.mean()
    f = np.fft.rfft(r, 2 * m)
    acf = np.fft.irfft(f * np.conj(f))[:m]
    acf = acf / acf[0] if acf[0] > 0 else acf
    below = np.flatnonzero(acf < math.exp(-1))
    corr_len = int(below[0]) if below.size else m
    lags = int(min(max(1, round(min_lag_s * rate), HAC_CORR_LENGTHS * corr_len), max(1, m // 3)))
    return S_hac_simple(G, nlags=lags), lags


def _covariance(prob: _Problem, x: np.ndarray, res: np.ndarray) -> dict[str, Any]:
    J = prob.jacobian(x)
    n, p = J.shape
    dof = max(n - p, 1)
    s2 = float(res @ res) / dof
    JtJ_inv = np.linalg.pinv(J.T @ J)
    meat = np.zeros((p, p))
    row = 0
    n_eff = 0.0
    lags_used = []
    for w in prob.drops:
        m = w.t_s.size
        rate = (m - 1) / (w.t_s[-1] - w.t_s[0])
        r = res[row:row + m]
        S, lags = _hac(J[row:row + m] * r[:, None], r, rate, prob.settings.hac_lag_s)
        meat += S
        lrv = float(S_hac_simple(r - r.mean(), nlags=lags)[0, 0])
        n_eff += m * float(r @ r) / max(lrv, 1e-300) if lrv > 0 else m
        lags_used.append(lags)
        row += m
    cov_hac = JtJ_inv @ meat @ JtJ_inv * (n / dof)
    # Clustered by half swing: the residual's correlation within a swing (quantisation at a slow
    # turning point, a misfit's pattern) taken whole, swings independent. The larger of the two
    # variances is the stderr: Newey-West's Bartlett window undercounts slow correlation.
    meat_c = np.zeros((p, p))
    row = 0
    n_clusters = 0
    for i, w in enumerate(prob.drops):
        m = w.t_s.size
        for a, b in _half_swings(prob, x, i):
            Jc = J[row + a:row + b]
            s_c = Jc.T @ _cr2_residual(Jc, JtJ_inv, res[row + a:row + b])
            meat_c += np.outer(s_c, s_c)
            n_clusters += 1
        row += m
    cov_cl = JtJ_inv @ meat_c @ JtJ_inv
    return {"iid": s2 * JtJ_inv, "hac": cov_hac, "cluster": cov_cl, "n_clusters": n_clusters,
            "n_eff": min(n_eff, float(n)), "lags": lags_used}


def _cr2_residual(Jc: np.ndarray, JtJ_inv: np.ndarray, r: np.ndarray) -> np.ndarray:
    """One cluster's residual undone from the fit's shrinkage: ``(I - H_cc)^(-1/2) r`` (Bell-McCaffrey CR2).

    A half swing holds a large share of the fit's leverage (seven parameters
    over about twelve half swings in a 12-s log: ``trace H_cc`` near 0.6), and
    the fitted residual there is smaller than the error by ``I - H_cc``; the
    plain clustered sandwich (CR1, ``k/(k-1)``) then understates the variance
    by a fifth to a third (benchmarks/friction_coverage.py). CR2 rescales the
    residual along each leverage direction, exact for independent errors.
    """
    U, sv, Vt = np.linalg.svd(Jc, full_matrices=False)
    # H_cc = Jc A Jc' = U (S V' A V S) U': its eigenvectors lie in span(U).
    core = (sv[:, None] * Vt) @ JtJ_inv @ (Vt.T * sv[None, :])
    lam, Q = np.linalg.eigh(0.5 * (core + core.T))
    W = U @ Q
    lam = np.clip(lam, 0.0, 1.0 - 1e-6)
    proj = W.T @ r
    return r + W @ (proj * (1.0 / np.sqrt(1.0 - lam) - 1.0))


def _half_swings(prob: _Problem, x: np.ndarray, i: int) -> list[tuple[int, int]]:
    """Sample ranges of drop ``i``'s half swings (split where the model crosses hanging)."""
    th, _ = prob.model_one(x, i)
    dev = th - prob._unpack(x, i)[3]
    dev = dev - math.pi * (2 * round((float(np.median(dev)) - math.pi) / (2 * math.pi)) + 1)
    edges = [0, *(np.flatnonzero(np.diff(np.sign(dev)) != 0) + 1).tolist(), dev.size]
    return [(a, b) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def swing_structure(prob: _Problem, x: np.ndarray, res: np.ndarray) -> dict[str, Any]:
    """Is the residual structured swing by swing? (an amplitude pattern a right model leaves as noise)

    For each half swing the residual near its extremum, signed outward, is the
    amplitude error ``delta_n``. A model with the wrong amplitude dependence of
    its damping leaves ``delta_n`` varying smoothly with the amplitude; a right
    one, noise. The test regresses ``delta_n`` on ``(1, A, A^2)`` and asks how
    likely so large a fit would be by chance (F-test, p-value).
    """
    deltas, amps = [], []
    row = 0
    for i, w in enumerate(prob.drops):
        m = w.t_s.size
        th, _ = prob.model_one(x, i)
        off = prob._unpack(x, i)[3]
        dev = th - off - math.pi * (2 * round((float(np.median(th - off)) - math.pi) / (2 * math.pi)) + 1)
        r = res[row:row + m]
        row += m
        sign = np.sign(dev)
        change = np.flatnonzero(np.diff(sign) != 0) + 1
        edges = [0, *change.tolist(), m]
        for k0, k1 in zip(edges[:-1], edges[1:]):
            if k1 - k0 < 5:
                continue
            seg = np.abs(dev[k0:k1])
            peak = float(seg.max())
            near = seg >= 0.8 * peak
            if peak <= 3 * max(w.threshold_rad, 1e-9) or np.count_nonzero(near) < 2:
                continue
            deltas.append(float(np.mean(r[k0:k1][near] * sign[k0:k1][near])))
            amps.append(peak)
    k = len(deltas)
    out = {"half_swings": k, "p_value": 1.0, "pattern_deg": 0.0, "structured": False, "slope_sign": 0}
    if k < 6:
        return out
    d, A = np.array(deltas), np.array(amps)
    X = np.column_stack([np.ones(k), A, A**2])
    coef, *_ = np.linalg.lstsq(X, d, rcond=None)
    fit = X @ coef
    rss1 = float(np.sum((d - fit) ** 2))
    rss0 = float(np.sum(d**2))
    dfn, dfd = 3, k - 3
    F = ((rss0 - rss1) / dfn) / max(rss1 / dfd, 1e-300)
    p = float(stats.f.sf(F, dfn, dfd))
    pattern = float(np.sqrt(np.mean(fit**2)))
    floor = float(np.mean([math.sqrt(w.quantum_rad**2 / 12 + w.noise_rad**2) for w in prob.drops]))
    # The data's damping grows faster with amplitude than the model's: the big swings come out
    # smaller than modelled (negative delta at large A relative to small A).
    order = np.argsort(A)
    trend = float(np.mean(fit[order[-k // 3:]]) - np.mean(fit[order[:k // 3]]))
    out.update(p_value=p, pattern_deg=math.degrees(pattern),
               structured=bool(p < STRUCTURE_P and pattern > 0.5 * floor),
               slope_sign=int(np.sign(trend)))
    return out


def _find_release(w: DropWindow, settings: FrictionSettings, names: str) -> DropWindow:
    """Where a log that opens moving really starts: its first sample, or a turning point.

    Candidates: the first sample (the log opens mid-swing, the rod free), the
    first turning point (a hand carried the rod there), and the next two (the
    hand let go later). Each is fitted (vcq) and judged on the samples they all
    share, after the latest start: the earliest start whose fit there is within
    half again of the best one's RMS, and whose own lead (the samples before the
    next candidate's start) fits as well, is the release. A hand on the rod makes
    the fit from before its release contort and miss the later swings, or leaves
    the carry itself misfitted.
    """
    if w.start != "first turning point":
        return w
    cands = []
    for kw in ({"from_first_sample": True}, {}, {"skip_half_swings": 1}, {"skip_half_swings": 2}):
        try:
            cands.append(prepare_drop(w.rec, settle_margin_s=settings.settle_margin_s, **kw))
        except UserError:
            break
    if len(cands) < 2:
        return w
    t_common = max(c.t_s[0] for c in cands)
    rms, rms_lead = [], []
    for k, c in enumerate(cands):
        try:
            f = _fit_model([c], "vcq", settings, {}, names)
        except UserError:
            rms.append(math.inf)
            rms_lead.append(math.inf)
            continue
        keep = c.t_s >= t_common
        rms.append(math.sqrt(float(np.mean(f["res"][keep] ** 2))))
        # Its own lead: the samples before the next candidate's start.
        lead = c.t_s < (cands[k + 1].t_s[0] if k + 1 < len(cands) else c.t_s[0])
        rms_lead.append(math.sqrt(float(np.mean(f["res"][lead] ** 2))) if lead.any() else 0.0)
    best = min(rms)
    for c, r, r_lead in zip(cands, rms, rms_lead):
        # As good on the shared swings, and its own lead as well fitted as they are.
        if r <= 1.5 * best and r_lead <= 1.5 * max(r, _floor([c])):
            return c
    return w


def _fit_model(drops: list[DropWindow], model: str, settings: FrictionSettings,
               prior: dict[str, np.ndarray], names: str, x_start: np.ndarray | None = None) -> dict[str, Any]:
    n_shared = len(SHARED[model])
    prob = _Problem(drops=drops, settings=settings, n_shared=n_shared, plant=scaled_plant(1.0, 0.0, 0.0))
    lo = np.full(n_shared + N_PER_DROP * len(drops), -np.inf)
    hi = np.full(lo.size, np.inf)
    best = None
    floor = _floor(drops)
    starts = [("joint fit", x_start)] if x_start is not None else _starts(drops, model, prior)
    for label, x0 in starts:
        lo[:n_shared] = [1e-6 * x0[0]] + [0.0] * (n_shared - 1)
        x0 = np.clip(x0, lo, hi)
        sol, rmse, msg = _solve(prob, x0, lo, hi, settings)
        if best is None or rmse < best[1]:
            best = (sol, rmse, x0, label)
        if math.isfinite(rmse) and (rmse <= 3 * floor or label.startswith("from vc") or x_start is not None):
            break           # at the sensor floor, or vcq refining vc: no other start does better
    sol, rmse, x0, start = best
    if not math.isfinite(rmse):
        why = sol.message if sol is not None else msg
        raise UserError(f"{names}: the friction fit ({model}) did not converge ({why}): "
                        "check the angle column's units (rad) and the sample times")
    lo[:n_shared] = [1e-6 * x0[0]] + [0.0] * (n_shared - 1)
    if x_start is None:
        sol, rmse, start = _other_stick_basins(prob, sol, rmse, start, lo, hi, settings)
    if sol.x[0] <= lo[0] * 1.0001:
        raise UserError(f"{names}: the friction fit ({model}) put G/I at its bound: no pendulum motion fits")
    x, res = sol.x, sol.fun
    cov = _covariance(prob, x, res)
    n, p = res.size, x.size
    rss = float(res @ res)
    n_eff = cov["n_eff"]
    bic = n_eff * math.log(rss / n) + p * math.log(n_eff)
    return {"model": model, "prob": prob, "x": x, "res": res, "rmse": rmse, "cov": cov, "bic": bic,
            "structure": swing_structure(prob, x, res), "sol": sol, "start": start, "x0": x0}


def _solve(prob: _Problem, x0: np.ndarray, lo: np.ndarray, hi: np.ndarray,
           settings: FrictionSettings) -> tuple[Any, float, str]:
    """One local least-squares fit from ``x0``: the solution, its RMS (inf if it failed) and why."""
    try:
        # The trust-region step is an SVD of a tall, narrow Jacobian: one BLAS thread does it
        # in a millisecond; many, on a shared machine, ten times slower (benchmarks/fit_speed.py).
        with threadpool_limits(1, user_api="blas"):
            sol = least_squares(prob.residuals, x0, jac=lambda x, *_: prob.jacobian(x), bounds=(lo, hi),
                                x_scale="jac", method="trf", max_nfev=settings.max_nfev,
                                xtol=1e-10, ftol=1e-12, gtol=1e-10)
    except ValueError as exc:   # non-finite residuals at the start
        return None, math.inf, str(exc)
    ok = sol.status > 0 and np.all(np.isfinite(sol.x)) and np.all(np.isfinite(sol.fun))
    return sol, (math.sqrt(float(sol.fun @ sol.fun) / sol.fun.size) if ok else math.inf), sol.message


def _stick_counts(prob: _Problem, x: np.ndarray) -> list[int]:
    """Turning points each drop's model passes before it sticks for good (-1: it never sticks)."""
    out = []
    for i in range(len(prob.drops)):
        _, om = prob.model_one(x, i)
        moving = np.flatnonzero(om != 0.0)
        if moving.size == 0 or moving[-1] == om.size - 1:
            out.append(-1)
            continue
        s = np.sign(om[:moving[-1] + 1])
        s = s[s != 0]
        out.append(int(np.count_nonzero(np.diff(s) != 0)))
    return out


def _other_stick_basins(prob: _Problem, sol: Any, rmse: float, start: str, lo: np.ndarray, hi: np.ndarray,
                        settings: FrictionSettings) -> tuple[Any, float, str]:
    """The best fit over the half swing at which the model sticks, where it sticks inside the window.

    A decay recorded to rest makes the cost multimodal: the Karnopp stick ends
    the model's motion at a turning point, and parameters that stick one half
    swing earlier or later form another basin, separated by a ridge where the
    extra half swing appears. A local solver stays in the basin of its start,
    which the decrement guesses can miss by one half swing; the fit is then
    biased by many stderrs (Cv up, Cc down) while the truth has the lower cost
    (benchmarks/friction_coverage.py, the full decay on the potentiometer). So
    the friction ratios are scaled until the model sticks one half swing
    earlier (larger) or later (smaller), refitted from there, and the lowest
    cost kept, walking on while it falls.
    """
    n_shared = prob.n_shared
    counts = _stick_counts(prob, sol.x)
    if max(counts) < 0:
        return sol, rmse, start
    best = (sol, rmse, start)
    for direction in (+1, -1):
        for _ in range(3):          # a few half swings either way at most
            x = best[0].x
            ref = _stick_counts(prob, x)
            n = max(max(ref), 2)
            trial = None
            for k in (1.0, 2.0, 4.0):
                f = 1.0 + direction * k / n
                if f <= 0:
                    break
                x_try = x.copy()
                x_try[1:n_shared] = x[1:n_shared] * f
                got = _stick_counts(prob, x_try)
                if got != ref and all(g >= 0 for g in got):
                    trial = np.clip(x_try, lo, hi)
                    break
            if trial is None:
                break
            s_new, r_new, _ = _solve(prob, trial, lo, hi, settings)
            if not r_new < best[1] * (1 - 1e-9):
                break
            best = (s_new, r_new, f"{best[2]}, then {'earlier' if direction > 0 else 'later'} stick")
    return best


def _floor(drops: list[DropWindow]) -> float:
    """The sensor's floor [rad]: quantisation (uniform over one step) and white noise."""
    return max(math.sqrt(np.mean([w.quantum_rad**2 / 12 + w.noise_rad**2 for w in drops])), 1e-9)


def _values(fit: dict[str, Any], G: float) -> tuple[dict[str, float], dict[str, float], dict[str, np.ndarray]]:
    """Physical values, HAC stderrs and their gradients in the fitted vector."""
    x, cov = fit["x"], fit["cov"]["hac"]
    a, c, d = x[:3]
    e = x[3] if fit["model"] == "vcq" else 0.0
    I = G / a
    grads = {}
    g = np.zeros(x.size)
    g[0] = -G / a**2
    grads["I"] = g
    for name, k, v in (("Cv", 1, c), ("Cc", 2, d), ("Cq", 3, e)):
        g = np.zeros(x.size)
        if k < len(SHARED[fit["model"]]):
            g[0], g[k] = -v * G / a**2, G / a
        grads[name] = g
    vals = {"I": I, "Cv": c * I, "Cc": d * I, "Cq": e * I}
    cl = fit["cov"]["cluster"]
    se = {k: float(math.sqrt(max(grads[k] @ cov @ grads[k], grads[k] @ cl @ grads[k], 0.0))) for k in vals}
    return vals, se, grads


def _choose(fits: dict[str, dict[str, Any]], G: float) -> tuple[str, str]:
    """Which candidate ``auto`` keeps and why (one line).

    Besides a lower BIC, ``Cq`` must stand out of its robust stderr by Schwarz's
    penalty for one parameter, ``z^2 > ln(n_eff)`` (BIC on the Wald statistic,
    at least 2): the RSS-based BIC takes the residual for Gaussian white noise,
    and a deterministic quantisation residual makes its gap hundreds where the
    robust z is 2-3. Kept at ``z > 2``, a noiseless pot log of a rod without
    drag chose vcq one time in nine, and Cv, Cc came out selection-biased by
    2.4 stderr (tests/test_identify_uncertainty.py, 3turn-clean).
    """
    vc, vcq = fits["vc"], fits["vcq"]
    vals, se, _ = _values(vcq, G)
    z = vals["Cq"] / se["Cq"] if se["Cq"] > 0 else 0.0
    z_min = max(2.0, math.sqrt(math.log(max(vcq["cov"]["n_eff"], 1.0))))
    dbic = vcq["bic"] - vc["bic"]
    if vc["structure"]["structured"] and not vcq["structure"]["structured"]:
        return "vcq", (f"vc leaves a structured swing pattern (p = {vc['structure']['p_value']:.1g}) that vcq "
                       f"removes; BIC {dbic:+.1f}, Cq = {z:.1f} stderr")
    if vc["structure"]["structured"] and vcq["structure"]["structured"] and dbic < 0 and z > z_min:
        return "vcq", f"both leave a swing pattern; vcq has the lower BIC ({dbic:+.1f}), Cq {z:.1f} stderr"
    if dbic < 0 and z > z_min:
        return "vcq", f"vcq has the lower BIC ({dbic:+.1f}) and Cq is {z:.1f} stderr above 0 (> {z_min:.1f})"
    if dbic < 0:
        return "vc", (f"Cq is only {z:.1f} stderr above 0, below sqrt(ln n_eff) = {z_min:.1f} "
                      f"(BIC {dbic:+.1f}): no drag shows; vc kept")
    return "vc", f"vc has the lower BIC (vcq {dbic:+.1f}); Cq = {z:.1f} stderr"


def _drag_shows(fits: dict[str, dict[str, Any]], G: float) -> tuple[bool, float, float]:
    """Does vcq beat vc clearly? (BIC lower by over 10, Cq over 3 stderr); with the BIC gap and z."""
    if "vcq" not in fits or "vc" not in fits:
        return False, 0.0, 0.0
    vals, se, _ = _values(fits["vcq"], G)
    z = vals["Cq"] / se["Cq"] if se["Cq"] > 0 else 0.0
    dbic = fits["vcq"]["bic"] - fits["vc"]["bic"]
    return bool(dbic < -10 and z > 3), dbic, z


def _verdict(chosen: dict[str, Any], fits: dict[str, dict[str, Any]], floor: float, G: float) -> tuple[str, str]:
    """``good`` or ``misfit`` with the likely cause and the remedy (one line)."""
    st = chosen["structure"]
    ratio = chosen["rmse"] / floor if floor > 0 else math.inf
    drag, dbic, z = _drag_shows(fits, G)
    if chosen["model"] == "vc" and drag:
        other = fits["vcq"]
        return "misfit", ("damping grows with speed: the vcq model fits better "
                          f"(RMS {math.degrees(other['rmse']):.3g} vs {math.degrees(chosen['rmse']):.3g} deg, "
                          f"BIC {dbic:+.0f}, Cq {z:.0f} stderr above 0): use --model vcq or auto")
    if st["structured"]:
        return "misfit", (f"structured residual under {chosen['model']} (swing pattern "
                          f"{st['pattern_deg']:.2g} deg, p = {st['p_value']:.1g}): check the sample times and the "
                          "angle scale (sensor counts per unit), or look for a hand or cable touching the rod")
    if ratio > MISFIT_FLOOR_RATIO:
        return "misfit", (f"residual {math.degrees(chosen['rmse']):.3g} deg, {ratio:.0f} x the sensor floor, "
                          "without a friction pattern: check the time stamps (a logger that stalls), the angle "
                          "scale, or something touching the rod")
    return "good", (f"residual {math.degrees(chosen['rmse']):.3g} deg ({ratio:.1f} x the sensor floor), "
                    f"no swing pattern (p = {st['p_value']:.2g} over {st['half_swings']} half swings)")


def _between(drops: list[DropWindow], model: str, settings: FrictionSettings, G: float,
             names: str, x: np.ndarray) -> dict[str, Any] | None:
    """Each recording fitted alone (from the joint answer): the spread of the values between them."""
    if len(drops) < 2:
        return None
    per = []
    ns = len(SHARED[model])
    for i, w in enumerate(drops):
        x_i = np.concatenate([x[:ns], x[ns + N_PER_DROP * i: ns + N_PER_DROP * (i + 1)]])
        f = _fit_model([w], model, settings, {}, names, x_start=x_i)
        per.append(_values(f, G)[0])
    keys = ("I", "Cv", "Cc") + (("Cq",) if model == "vcq" else ())
    return {k: {"values": [float(v[k]) for v in per], "std": float(np.std([v[k] for v in per], ddof=1))}
            for k in keys}


def fit_friction(recordings: list[Recording], params: Params,
                 settings: FrictionSettings = FrictionSettings(), model: str | None = None) -> dict[str, Any]:
    """Fit the friction and the rod's inertia to free-swing recordings, jointly.

    Parameters
    ----------
    recordings : free swings (``t`` [s], ``theta`` [rad, 0 = upright])
    params : Params
        ``plant`` supplies ``G`` (assumed exact) and the two inertia hypotheses;
        ``friction`` only the paper's values for comparison.
    model : ``auto`` (default ``settings.model``), ``vc`` or ``vcq``

    Returns
    -------
    dict
        JSON-ready: ``model``, ``Cv``, ``Cc``, ``Cq`` [N m s^2/rad^2], ``I``
        with their ``*_stderr``; ``verdict`` and ``verdict_reason``;
        ``candidates`` (every model fitted: values, stderr, rmse_deg, bic);
        ``choice`` (why); ``at_bounds`` (friction terms at 0) with
        ``<name>_upper`` (one-sided 2-stderr limit) for each; ``swings_used``; the ratios; ``wheels``;
        ``correlation``; ``rmse_deg``; ``drops`` (per recording); ``sources``.

    Raises
    ------
    UserError
        Unusable: no recordings, no motion, fewer than two full swings, not
        converged, ``G/I`` at its bound.
    """
    model = model or settings.model
    if model not in ("auto", *MODELS):
        raise UserError(f"fit friction: --model {model!r}: must be auto, vc or vcq")
    if not recordings:
        raise UserError("fit friction: no drop recordings given")
    params = _masses_only(params)
    names = ", ".join(str(r.path) for r in recordings)
    drops = [_find_release(prepare_drop(r, settle_margin_s=settings.settle_margin_s), settings, str(r.path))
             for r in recordings]
    G = params.plant.G
    fits: dict[str, dict[str, Any]] = {}
    prior: dict[str, np.ndarray] = {}
    # Both candidates, whichever is told: the verdict on one needs the other's figures.
    for m in MODELS:
        try:
            fits[m] = _fit_model(drops, m, settings, prior, names)
        except UserError:
            if m == model or (model == "auto" and m == "vc"):
                raise
            continue
        prior[m] = fits[m]["x"]
    if model == "auto" and "vcq" in fits:
        chosen_name, why = _choose(fits, G)
    elif model == "auto":
        chosen_name, why = "vc", "the vcq fit failed; vc kept"
    else:
        chosen_name, why = model, f"--model {model} (told)"
    fit = fits[chosen_name]
    floor = _floor(drops)
    verdict, reason = _verdict(fit, fits, floor, G)
    x, res, cov = fit["x"], fit["res"], fit["cov"]
    vals, se, grads = _values(fit, G)
    se_hac = dict(se)
    between = _between(drops, chosen_name, settings, G, names, x)
    if between:
        n_rec = len(drops)
        for k, b in between.items():
            se[k] = max(se[k], b["std"] / math.sqrt(n_rec))
    a, c, d = x[:3]
    e = x[3] if chosen_name == "vcq" else 0.0
    I = vals["I"]
    hyp = wheel_hypothesis(I, se["I"], params)
    cov_hac = cov["hac"]
    keys = ("Cv", "Cc", "I") + (("Cq",) if chosen_name == "vcq" else ())
    corr = {}
    for i1, p1 in enumerate(keys):
        for p2 in keys[i1 + 1:]:
            s12 = se_hac[p1] * se_hac[p2]
            corr[f"{p1}_{p2}"] = float(grads[p1] @ cov_hac @ grads[p2] / s12) if s12 > 0 else 0.0
    bounded, upper = _at_natural_bound(keys, fit["sol"].active_mask, vals, se, names, chosen_name)
    for k in keys:
        if not se[k] > 0.0:
            raise UserError(f"{names}: the friction fit ({chosen_name}) gives {k} a standard error of 0: "
                            "the recordings do not constrain it (a Jacobian blind to it); no value can be trusted")
    notes = _notes(vals, se, corr, hyp, chosen_name, bounded)
    if verdict == "misfit":
        notes.insert(0, f"misfit: {reason}")
    per_drop = []
    row = 0
    prob = fit["prob"]
    n_shared = len(SHARED[chosen_name])
    for i, w in enumerate(drops):
        m = w.t_s.size
        r_i = res[row:row + m]
        row += m
        t0, th0, om0, off = prob._unpack(x, i)
        k = n_shared + N_PER_DROP * i
        per_drop.append({
            **w.rec.source(),
            "samples_used": m, "window_s": [float(w.t_s[0]), float(w.t_s[-1])],
            "start": w.start, "settled": w.settled, "swings": w.swings,
            "t_release_s": float(t0),
            "t_release_stderr_s": _sd(cov_hac[k, k]) if w.from_rest else None,   # None: fixed at the window's start, not fitted
            "theta0_deg": math.degrees(th0), "omega0_deg_s": math.degrees(om0),
            "offset_deg": math.degrees(off),
            "offset_stderr_deg": _sd(cov_hac[k + 2, k + 2], math.degrees),
            "rmse_deg": math.degrees(math.sqrt(float(r_i @ r_i) / m)),
            "quantum_deg": math.degrees(w.quantum_rad), "noise_deg": math.degrees(w.noise_rad),
            "hac_lag_samples": cov["lags"][i],
            "initial_guess": {"G_over_I": w.g_over_i, "Cv_over_I": w.cv_over_i, "Cc_over_I": w.cc_over_i,
                              "Cq_over_I": w.cq_over_i},
        })
    candidates = []
    for m_name, f in fits.items():
        v, s, _ = _values(f, G)
        candidates.append({
            "model": m_name,
            "values": {k: v[k] for k in ("Cv", "Cc", "I")} | ({"Cq": v["Cq"]} if m_name == "vcq" else {}),
            "stderr": {k: s[k] for k in ("Cv", "Cc", "I")} | ({"Cq": s["Cq"]} if m_name == "vcq" else {}),
            "rmse_deg": math.degrees(f["rmse"]), "bic": f["bic"], "n_eff": f["cov"]["n_eff"],
            "structure": f["structure"],
        })
    sol = fit["sol"]
    x0 = fit["x0"]
    return {
        "model": chosen_name, "verdict": verdict, "verdict_reason": reason,
        "choice": why, "candidates": candidates,
        "Cv": float(vals["Cv"]), "Cv_stderr": se["Cv"], "Cc": float(vals["Cc"]), "Cc_stderr": se["Cc"],
        "Cq": float(vals["Cq"]), "Cq_stderr": se["Cq"] if chosen_name == "vcq" else None,
        "I": float(I), "I_stderr": se["I"],
        "G_over_I": float(a), "G_over_I_stderr": float(math.sqrt(cov_hac[0, 0])),
        "Cv_over_I": float(c), "Cc_over_I": float(d), "Cq_over_I": float(e),
        "swings_used": float(sum(w.swings for w in drops)),
        "wheels": hyp["supported"], "wheels_verdict": hyp["verdict"], "wheel_hypotheses": hyp,
        "rmse_deg": math.degrees(fit["rmse"]), "sensor_floor_deg": math.degrees(floor),
        "n_samples": int(res.size), "n_drops": len(drops), "n_eff": cov["n_eff"],
        **_adc_noise(fit["rmse"], drops),
        "stderr_method": ("the larger of two sandwich covariances: Newey-West (Bartlett) estimate of the residual "
                          f"correlation (statsmodels S_hac_simple; window >= {settings.hac_lag_s:g} s and "
                          f">= {HAC_CORR_LENGTHS} residual correlation lengths) and clustered by half swing, CR2 leverage "
                          "correction)"
                          + ("; floored by the spread between recordings / sqrt(N)" if between else "")),
        "stderr_hac": {k: se_hac[k] for k in keys},
        "stderr_iid": {k: float(math.sqrt(max(grads[k] @ cov["iid"] @ grads[k], 0.0))) for k in keys},
        "between_recordings": between,
        "assumptions": {
            "G": G, "G_from": "params.plant masses: (m1 - m2) g l / 2, taken as exact",
            "model": "free response I thdd = G sin(theta) - sgn(thd)(Cv |thd| + Cq thd^2 + Cc), Karnopp stick "
                     "zone, RK4 at dt (pipeline.model.plant.step)" + ("; Cq = 0" if chosen_name == "vc" else ""),
            "dt": settings.dt,
        },
        "correlation": corr,
        "at_bounds": bounded,
        **{f"{k}_upper": u for k, u in upper.items()},
        "notes": notes,
        "solver": {"method": "scipy.optimize.least_squares (trf, x_scale='jac', bounds)",
                   "nfev": int(sol.nfev), "njev": int(sol.njev or 0), "message": sol.message,
                   "start": fit["start"],
                   "initial": dict(zip(SHARED[chosen_name], map(float, x0[:n_shared])))},
        "paper": {"Cv": params.friction.Cv, "Cc": params.friction.Cc},
        "drops": per_drop,
        "sources": [{"file": str(r.path), "sha256": r.sha256} for r in recordings],
    }


def _at_natural_bound(keys: tuple[str, ...], active: np.ndarray, vals: dict[str, float],
                      se: dict[str, float], names: str, model: str) -> tuple[list[str], dict[str, float]]:
    """Friction terms on their bound 0, and a one-sided upper limit for each.

    ``Cv = 0``, ``Cc = 0`` or ``Cq = 0`` is a physical answer ("no such
    friction"), not a solver stuck on a box edge: the term is listed in
    ``at_bounds`` and given ``<name>_upper``, the one-sided 97.7% limit (2
    stderr above the bound, the stderr from the unconstrained problem's
    Jacobian there; conservative when the unconstrained optimum lies below 0).
    A bounded term whose stderr is 0 (a Jacobian blind to it) cannot be judged
    at all: unusable. ``I`` has no natural bound (``G/I`` at its bound is
    refused in the fit). On the bound: the solver's active mask says so, or the
    value is within a thousandth of its stderr of 0 (the trust-region
    reflective solver stays strictly inside and may not flag it).
    """
    bounded, upper = [], {}
    for k, name in enumerate(("Cv", "Cc", "Cq"), start=1):
        if name not in keys or not (active[k] != 0 or vals[name] <= 1e-3 * se[name]):
            continue
        if not se[name] > 0.0:
            raise UserError(f"{names}: {name} sits on its bound 0 with no measurable effect on the fit ({model}): "
                            "the recordings cannot bound it")
        bounded.append(name)
        upper[name] = float(vals[name] + 2.0 * se[name])
    return bounded, upper


def _notes(vals: dict[str, float], se: dict[str, float], corr: dict[str, float], hyp: dict[str, Any],
           model: str, bounded: list[str]) -> list[str]:
    """What a user should know before trusting the numbers (empty when nothing stands out)."""
    notes = []
    for name in ("Cv", "Cc") + (("Cq",) if model == "vcq" else ()):
        value = vals[name]
        if name in bounded:
            notes.append(f"{name} is at its bound 0: the recordings show no {name} (or cannot tell it apart); "
                         f"{name} < {2 * se[name]:.3g} (one-sided, 2 stderr: {name}_upper)")
        elif se[name] > 0.25 * value:
            size = f"{100 * se[name] / value:.0f}% of it" if se[name] < value else "larger than the value"
            notes.append(f"{name} is poorly determined (stderr {size}): "
                         "record more swings, from larger angles, or until the rod rests")
    if abs(corr.get("Cv_Cc", 0.0)) > 0.98:
        notes.append(f"Cv and Cc are nearly inseparable in these recordings (correlation {corr['Cv_Cc']:+.3f}); "
                     "their stderrs say how much each could trade for the other")
    if hyp["verdict"] == "undetermined":
        notes.append("the recordings cannot tell free from locked wheels (both inertias within 2 stderr)")
    if hyp["verdict"] == "neither":
        notes.append("the inertia matches neither wheel hypothesis within their difference: "
                     "check the masses in params.plant (G = (m1 - m2) g l / 2 is taken as exact)")
    return notes


def _adc_noise(rmse_rad: float, drops: list) -> dict[str, Any]:
    """The ADC's noise before quantisation [counts, 1 sigma] from the fit's residual.

    A swinging rod's quantisation error is uniform over one step, variance
    ``q^2/12``; what the residual has beyond it is taken as noise. An upper
    bound: model error counts as noise. ``nan`` without a quantised sensor.
    """
    q = float(np.mean([w.quantum_rad for w in drops]))
    if q <= 0:
        return {"adc_noise_counts": math.nan}
    excess = max(rmse_rad**2 - q**2 / 12, 0.0)
    return {"adc_noise_counts": math.sqrt(excess) / q,
            "adc_noise_from": "sqrt(rmse^2 - q^2/12) / q: the residual beyond quantisation (an upper bound)"}


def _masses_only(params: Params) -> Params:
    """``params`` with any identified rod inertia removed: the hypotheses come from the masses."""
    if getattr(params.plant, "I_arm_fit", 0.0):
        return params.replace(plant=dataclasses.replace(params.plant, I_arm_fit=0.0))
    return params


def wheel_hypothesis(I: float, I_stderr: float, params: Params) -> dict[str, Any]:
    """Which drop-test hypothesis (docs/model.md section 3) the fitted inertia ``I`` supports.

    ``free``: wheels keep their orientation, ``I = I_arm``; ``locked``: they
    turn with the rod, ``I = I_eq``. ``supported`` is the nearer one; its
    ``verdict`` is ``supported`` if the other lies beyond 2 stderr,
    ``undetermined`` if not, and ``neither`` if ``I`` is farther from both
    than they are from each other (the masses in ``params.plant`` are then
    suspect).
    """
    pl = _masses_only(params).plant
    cand = {"free": pl.I_arm, "locked": pl.I_eq}
    dist = {k: abs(I - v) for k, v in cand.items()}
    best = min(dist, key=dist.get)
    other = "locked" if best == "free" else "free"
    gap = abs(pl.I_eq - pl.I_arm)
    if dist[best] > gap:
        verdict = "neither"
    elif dist[other] <= 2 * I_stderr:
        verdict = "undetermined"   # the other hypothesis lies within 2 stderr too
    else:
        verdict = "supported"
    return {
        "supported": best, "verdict": verdict,
        "I_free": pl.I_arm, "I_locked": pl.I_eq,
        "rel_dev_free": (I - pl.I_arm) / pl.I_arm, "rel_dev_locked": (I - pl.I_eq) / pl.I_eq,
        "z_free": (I - pl.I_arm) / I_stderr if I_stderr > 0 else math.inf,
        "z_locked": (I - pl.I_eq) / I_stderr if I_stderr > 0 else math.inf,
    }
