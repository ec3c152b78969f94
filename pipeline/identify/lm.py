"""A small bounded Levenberg-Marquardt solver on the normal equations.

The fits here have many residuals (tens of thousands of samples) and few
parameters (a dozen). :func:`scipy.optimize.least_squares` factorises the
tall Jacobian (SVD or QR) at every iteration, which on a shared machine with a
multi-threaded BLAS costs far more than the model itself; the normal
equations ``(J^T J + lam D) dx = -J^T r`` with Marquardt's scaling
``D = diag(J^T J)`` cost a ``p x p`` solve. Bounds are kept by clipping the
step (projected LM), adequate for the few non-negativity bounds used here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class LMResult:
    x: np.ndarray
    fun: np.ndarray
    jac: np.ndarray
    nfev: int
    njev: int
    converged: bool
    message: str


def levenberg_marquardt(fun: Callable[[np.ndarray], np.ndarray], jac: Callable[[np.ndarray], np.ndarray],
                        x0: np.ndarray, lower: np.ndarray, upper: np.ndarray, *, max_nfev: int = 200,
                        xtol: float = 1e-9, ftol: float = 1e-12) -> LMResult:
    """Minimise ``|fun(x)|^2`` within ``lower <= x <= upper``.

    Converged when every step component is below ``xtol`` relative to the
    parameter's own size or below a thousandth of ``rms(r) / sqrt(D)`` (a
    lower bound of its standard error), or the cost falls by less than
    ``ftol`` relative in an accepted step.
    """
    x = np.clip(np.asarray(x0, dtype=float), lower, upper)
    r = fun(x)
    cost = float(r @ r)
    nfev, njev = 1, 0
    lam = 1e-3
    J = jac(x)
    njev += 1
    message = "maximum number of function evaluations reached"
    converged = False
    while nfev < max_nfev:
        A = J.T @ J
        g = J.T @ r
        D = np.maximum(np.diag(A), 1e-30 * max(np.max(np.diag(A)), 1e-300))
        accepted = False
        while nfev < max_nfev:
            try:
                dx = np.linalg.solve(A + lam * np.diag(D), -g)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            x_new = np.clip(x + dx, lower, upper)
            r_new = fun(x_new)
            nfev += 1
            cost_new = float(r_new @ r_new) if np.all(np.isfinite(r_new)) else np.inf
            if cost_new <= cost:
                step = x_new - x
                # Below xtol relative, or a thousandth of the (lower bound of the) parameter's stderr.
                floor = 1e-3 * np.sqrt(cost_new / r_new.size / D)
                small = np.all(np.abs(step) <= np.maximum(xtol * np.abs(x), floor))
                tiny_gain = (cost - cost_new) <= ftol * cost
                x, r, cost = x_new, r_new, cost_new
                lam = max(lam / 3.0, 1e-12)
                accepted = True
                if small or tiny_gain:
                    converged = True
                    message = "step below xtol" if small else "cost reduction below ftol"
                break
            lam *= 4.0
            if lam > 1e12:
                break
        J = jac(x)
        njev += 1
        if converged:
            break
        if not accepted:
            # No step lowers the cost. At the minimum (to the Jacobian's finite-difference precision)
            # if the Gauss-Newton step over the free parameters would lower the cost by under a
            # hundredth of the residual variance: a hundredth of one standard error squared.
            g = J.T @ r
            free = ~(((x <= lower) & (g > 0)) | ((x >= upper) & (g < 0)))
            A = (J.T @ J)[np.ix_(free, free)]
            try:
                gain = float(g[free] @ np.linalg.lstsq(A, g[free], rcond=None)[0])
            except np.linalg.LinAlgError:
                gain = np.inf
            variance = cost / max(r.size - x.size, 1)
            if gain <= 1e-2 * variance:
                converged, message = True, "no downhill step; at the minimum within 0.1 stderr"
            else:
                message = "no step lowers the cost"
            break
    return LMResult(x=x, fun=r, jac=J, nfev=nfev, njev=njev, converged=converged, message=message)
