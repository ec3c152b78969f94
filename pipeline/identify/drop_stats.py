"""How far to trust a friction fit: standard errors, the swing-by-swing residual pattern, the evidence.

Standard errors are the sandwich form with a Newey-West (Bartlett) estimate of the
residuals' correlation (:func:`pipeline.identify.hac.hac_meat`, statsmodels' ``S_hac_simple`` by FFT),
its window at least ``hac_lag_s`` and six times the residuals' own correlation length,
or, where larger, the covariance clustered by half swing, each half swing's residual
corrected for the fit's leverage there (CR2, see :func:`_cr2_residual`): a misfit's
slowly varying residual widens them. Where the solver's stop is not the optimum to a
negligible fraction of a standard error (a flat or rough valley), the distance left
and the spread of the restarts that ended as low are added in quadrature
(:func:`optimiser_spread`).

The residual pattern (:func:`swing_structure`) asks whether the amplitude error, swing
by swing, varies smoothly with the amplitude: a model whose damping has the wrong
amplitude dependence leaves such a pattern, a right one noise. Model comparison
(:func:`compare`) puts both candidates on the same samples and the same noise model.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.special import fdtrc

from pipeline.identify.hac import hac_meat
from pipeline.identify.drop_fit import SHARED, Candidate, DropProblem
from pipeline.identify.lsq import GAP_TOL, gauss_newton_gap

STRUCTURE_P = 1e-3    # a swing pattern this unlikely under white residuals is a misfit
HAC_CORR_LENGTHS = 6    # Bartlett window in residual correlation lengths (1/e): 2 undercovered (benchmark)
OPTIMISER_NEGLIGIBLE = 0.05   # the optimiser's own uncertainty is added once above this fraction of a stderr


def _hac(G: np.ndarray, res: np.ndarray, rate: float, min_lag_s: float) -> tuple[np.ndarray, int]:
    """Newey-West meat of one recording and its window [samples].

    The window covers ``min_lag_s`` and :data:`HAC_CORR_LENGTHS` times the lag at which
    the residuals' autocorrelation first falls below 1/e (at most a third of the record).
    """
    lags = correlation_window(res, rate, min_lag_s)
    return hac_meat(G, lags), lags


def correlation_window(res: np.ndarray, rate: float, min_lag_s: float) -> int:
    """The Bartlett window [samples] for residuals ``res`` sampled at ``rate`` [Hz]."""
    m = res.size
    r = res - res.mean()
    f = np.fft.rfft(r, 2 * m)
    acf = np.fft.irfft(f * np.conj(f))[:m]
    acf = acf / acf[0] if acf[0] > 0 else acf
    below = np.flatnonzero(acf < math.exp(-1))
    corr_len = int(below[0]) if below.size else m
    return int(min(max(1, round(min_lag_s * rate), HAC_CORR_LENGTHS * corr_len), max(1, m // 3)))


def effective_samples(prob: DropProblem, res: np.ndarray, min_lag_s: float) -> float:
    """Independent samples the residuals ``res`` amount to: ``n var / long-run variance``, per drop."""
    n_eff, row = 0.0, 0
    for w in prob.drops:
        m = w.t_s.size
        rate = (m - 1) / (w.t_s[-1] - w.t_s[0])
        r = res[row:row + m]
        lags = correlation_window(r, rate, min_lag_s)
        lrv = float(hac_meat(r - r.mean(), lags)[0, 0])
        n_eff += m * float(r @ r) / max(lrv, 1e-300) if lrv > 0 else m
        row += m
    return min(n_eff, float(res.size))


def covariance(fit: Candidate, min_lag_s: float) -> dict[str, Any]:
    """The iid, Newey-West and half-swing clustered covariances of ``fit``'s parameters."""
    prob, x, res, J = fit.prob, fit.x, fit.res, fit.sol.jac
    n, p = J.shape
    dof = max(n - p, 1)
    s2 = float(res @ res) / dof
    JtJ_inv = np.linalg.pinv(J.T @ J)
    meat = np.zeros((p, p))
    row = 0
    lags_used = []
    for w in prob.drops:
        m = w.t_s.size
        rate = (m - 1) / (w.t_s[-1] - w.t_s[0])
        r = res[row:row + m]
        S, lags = _hac(J[row:row + m] * r[:, None], r, rate, min_lag_s)
        meat += S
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
        for a, b in half_swings(prob, x, i):
            Jc = J[row + a:row + b]
            s_c = Jc.T @ _cr2_residual(Jc, JtJ_inv, res[row + a:row + b])
            meat_c += np.outer(s_c, s_c)
            n_clusters += 1
        row += m
    cov_cl = JtJ_inv @ meat_c @ JtJ_inv
    return {"iid": s2 * JtJ_inv, "hac": cov_hac, "cluster": cov_cl, "n_clusters": n_clusters,
            "n_eff": effective_samples(prob, res, min_lag_s), "lags": lags_used}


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
    adjusted: np.ndarray = r + W @ (proj * (1.0 / np.sqrt(1.0 - lam) - 1.0))
    return adjusted


def centred(prob: DropProblem, x: np.ndarray, i: int) -> np.ndarray:
    """Drop ``i``'s modelled angle about hanging, offset removed [rad]."""
    th, _ = prob.model_one(x, i)
    dev = th - prob.unpack(x, i)[3]
    about_hanging: np.ndarray = dev - math.pi * (2 * round((float(np.median(dev)) - math.pi) / (2 * math.pi)) + 1)
    return about_hanging


def half_swings(prob: DropProblem, x: np.ndarray, i: int) -> list[tuple[int, int]]:
    """Sample ranges of drop ``i``'s half swings (split where the model crosses hanging)."""
    dev = centred(prob, x, i)
    edges = [0, *(np.flatnonzero(np.diff(np.sign(dev)) != 0) + 1).tolist(), dev.size]
    return [(a, b) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def swing_structure(prob: DropProblem, x: np.ndarray, res: np.ndarray) -> dict[str, Any]:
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
        dev = centred(prob, x, i)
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
    # scipy.stats.f.sf's own function, and its 1 at and below the support's edge
    p = 1.0 if F <= 0.0 else float(fdtrc(dfn, dfd, F))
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


def optimiser_spread(fit: Candidate, cov: np.ndarray) -> np.ndarray:
    """The optimiser's own uncertainty in each parameter (a vector; 0 where it is negligible).

    Two parts, in quadrature: the Gauss-Newton step still left at the stop (zero when the
    solver reached the optimum, ``gap`` below its tolerance), and half the spread of the
    other starts that ended within one residual variance of the lowest cost in another
    place (a valley so flat that where the solver stops depends on where it started).
    """
    sol = fit.sol
    gap, step = gauss_newton_gap(sol.jac, sol.fun, sol.x, fit.lower, fit.upper)
    left = np.abs(step) if gap > GAP_TOL else np.zeros(sol.x.size)
    spread = np.zeros(sol.x.size)
    variance = sol.cost / max(sol.fun.size - sol.x.size, 1)
    for t in fit.tried:
        x_t = t.get("x")
        if x_t is None or not math.isfinite(t.get("cost", math.inf)):
            continue
        if t["cost"] - sol.cost <= variance:
            spread = np.maximum(spread, 0.5 * np.abs(np.asarray(x_t) - sol.x))
    total = np.sqrt(left**2 + spread**2)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return np.where(total > OPTIMISER_NEGLIGIBLE * se, total, 0.0)


def values(fit: Candidate, cov: dict[str, Any], G: float,
           extra_var: np.ndarray | None = None) -> tuple[dict[str, float], dict[str, float], dict[str, np.ndarray]]:
    """Physical values, stderrs (the larger of HAC and clustered, plus ``extra_var``) and their gradients."""
    x = fit.x
    a, c, d = x[:3]
    e = x[3] if fit.model == "vcq" else 0.0
    I = G / a
    grads = {}
    g = np.zeros(x.size)
    g[0] = -G / a**2
    grads["I"] = g
    for name, k, v in (("Cv", 1, c), ("Cc", 2, d), ("Cq", 3, e)):
        g = np.zeros(x.size)
        if k < len(SHARED[fit.model]):
            g[0], g[k] = -v * G / a**2, G / a
        grads[name] = g
    vals = {"I": I, "Cv": c * I, "Cc": d * I, "Cq": e * I}
    hac, cl = cov["hac"], cov["cluster"]
    extra = np.diag(extra_var) if extra_var is not None else np.zeros((x.size, x.size))
    se = {k: float(math.sqrt(max(grads[k] @ hac @ grads[k], grads[k] @ cl @ grads[k], 0.0)
                             + grads[k] @ extra @ grads[k])) for k in vals}
    return vals, se, grads


def compare(fits: dict[str, Candidate], min_lag_s: float) -> dict[str, Any]:
    """Both candidates on the same samples and the same noise model: RMS, BIC, and their difference.

    The noise model is the larger model's residual (``vcq`` nests ``vc``, so its residual is
    the closer to the noise): its effective number of independent samples ``n_eff``
    (the residual's long-run variance) counts both candidates' evidence,
    ``BIC = n_eff ln(RSS / n) + p ln(n_eff)``, on the samples both fitted.
    """
    ref = fits["vcq"] if "vcq" in fits else next(iter(fits.values()))
    n = int(ref.res.size)
    assert all(f.res.size == n for f in fits.values()), "candidates fitted on different samples"
    n_eff = effective_samples(ref.prob, ref.res, min_lag_s)
    candidates: dict[str, dict[str, Any]] = {}
    out: dict[str, Any] = {"samples": n, "n_eff": n_eff,
           "noise_model": f"the {ref.model} residual's correlation (Newey-West long-run variance): "
                          f"{n_eff:.0f} effective samples of {n}, the same for every candidate",
           "candidates": candidates}
    for name, f in fits.items():
        rss = float(f.res @ f.res)
        out["candidates"][name] = {"rmse_deg": math.degrees(math.sqrt(rss / n)),
                                   "bic": n_eff * math.log(rss / n) + f.x.size * math.log(n_eff),
                                   "parameters": int(f.x.size)}
    if "vc" in fits and "vcq" in fits:
        out["delta_bic_vcq_minus_vc"] = out["candidates"]["vcq"]["bic"] - out["candidates"]["vc"]["bic"]
    return out
