"""Bounded least squares carried to the optimum, with a test on the cost that says it got there.

Both fits (free swings, motor steps) solve ``min |r(x)|^2`` on a box with an exact
Jacobian (forward sensitivities, or a complex step). :func:`solve` runs scipy's
trust-region reflective solver (:func:`scipy.optimize.least_squares`, ``x_scale='jac'``)
and then Gauss-Newton steps until no step moves a parameter by more than ``1e-13`` of its
size or ``1e-11`` of its standard error (:func:`_polish`): the answer is written at eight
significant digits (``pipeline.precision.RESULT_DIGITS``), so the stop must sit far below that,
whatever a solver's relative tolerances would accept, and be pinned by the gradient, not
by cost differences.

The convergence test is on the cost (:func:`gauss_newton_gap`): the decrease a
projected Gauss-Newton step from the stop still predicts, in units of the residual
variance ``|r|^2 / (n - p)``; it is the squared distance to the optimum in standard
errors. A stop whose ``gap`` exceeds :data:`GAP_TOL` (a thousandth of a standard
error) has not reached the optimum, whatever the solver's message says.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from scipy.optimize import least_squares
from threadpoolctl import threadpool_limits

GAP_TOL = 1e-6        # a stop whose Gauss-Newton step still gains this many residual variances is not the optimum
POLISH_STEPS = 12     # Gauss-Newton steps after the trust-region solver, at most


@dataclass
class Solution:
    """Where one local solve stopped, and how sure it is that this is the optimum."""

    x: np.ndarray
    fun: np.ndarray
    jac: np.ndarray
    active: np.ndarray       # -1 / +1 on a lower / upper bound, else 0 (as scipy's active_mask)
    nfev: int
    njev: int
    message: str
    gap: float               # Gauss-Newton decrease still predicted, in residual variances
    ok: bool                 # finite, and the solver did not give up
    cost: float = field(init=False)   # |fun|^2

    def __post_init__(self) -> None:
        self.cost = float(np.dot(self.fun, self.fun))

    @property
    def rmse(self) -> float:
        return math.sqrt(self.cost / self.fun.size) if self.ok else math.inf

    @property
    def converged(self) -> bool:
        return self.ok and self.gap <= GAP_TOL


def active_bounds(x: np.ndarray, lo: np.ndarray, hi: np.ndarray, rtol: float = 1e-8) -> np.ndarray:
    """-1 / +1 where ``x`` sits on its lower / upper bound within ``rtol`` (of the bound, at least 1), else 0.

    scipy's ``active_mask`` rule (``find_active_constraints``) at its default ``xtol``: a
    trust-region reflective solver keeps the iterate strictly inside the box, so "on the
    bound" has to allow for the sliver it leaves.
    """
    lower, upper = x - lo, hi - x
    on_lo = np.isfinite(lo) & (lower <= np.minimum(upper, rtol * np.maximum(1.0, np.abs(lo))))
    on_hi = np.isfinite(hi) & (upper <= np.minimum(lower, rtol * np.maximum(1.0, np.abs(hi))))
    return np.where(on_lo, -1, np.where(on_hi, 1, 0))


def _free(x: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Parameters not held by a bound: off it, or on it with the gradient pointing inside."""
    return ~(((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0)))


def gauss_newton_gap(J: np.ndarray, r: np.ndarray, x: np.ndarray, lo: np.ndarray,
                     hi: np.ndarray) -> tuple[float, np.ndarray]:
    """The decrease of ``|r|^2`` a Gauss-Newton step over the free parameters predicts, in units of
    the residual variance ``|r|^2 / (n - p)``, and that step (0 on held parameters).

    A step that would carry a parameter across its bound stops it there, and the others
    are solved again with it held (projected Gauss-Newton: what a bounded solver can
    still gain).
    """
    g = J.T @ r
    free = _free(x, g, lo, hi)
    base = np.zeros(x.size)          # moves of parameters pinned onto a bound the step would cross
    r0 = r
    step = base.copy()
    for _ in range(x.size):
        step = base.copy()
        if not free.any():
            break
        Jf = J[:, free]
        scale = np.sqrt(np.maximum(np.sum(Jf * Jf, axis=0), 1e-300))
        d, *_ = np.linalg.lstsq(Jf / scale, -r0, rcond=None)
        step[free] = d / scale
        crossing = free & ((x + step < lo) | (x + step > hi))
        if not crossing.any():
            break
        base[crossing] = np.clip(x + step, lo, hi)[crossing] - x[crossing]
        r0 = r + J @ base
        free &= ~crossing
    Js = J @ step
    pred = float(-2.0 * (r @ Js) - Js @ Js)
    variance = float(r @ r) / max(r.size - x.size, 1)
    return max(pred, 0.0) / max(variance, 1e-300), step


def solve(fun: Callable[[np.ndarray], np.ndarray], jac: Callable[[np.ndarray], np.ndarray], x0: np.ndarray,
          lo: np.ndarray, hi: np.ndarray, max_nfev: int, **robust: Any) -> Solution:
    """One local least-squares fit from ``x0``, polished to machine precision and tested on its cost.

    ``robust`` (``loss``, ``f_scale``) makes it a robust first pass: scipy's solver only,
    no polishing (the covariance and the test belong to the plain least-squares problem).
    """
    try:
        # The trust-region step is an SVD of a tall, narrow Jacobian: one BLAS thread does it in a
        # millisecond; many, on a shared machine, ten times slower.
        with threadpool_limits(1, user_api="blas"):
            sol = least_squares(fun, x0, jac=lambda x, *_: jac(x), bounds=(lo, hi), x_scale="jac", method="trf",
                                max_nfev=max_nfev, xtol=1e-12, ftol=1e-14, gtol=1e-12, **robust)
    except ValueError as exc:   # non-finite residuals at the start
        nan = np.full(1, np.nan)
        return Solution(x=np.asarray(x0, float), fun=nan, jac=np.zeros((1, len(x0))),
                        active=np.zeros(len(x0), int), nfev=0, njev=0, message=str(exc), gap=math.inf, ok=False)
    x, r = sol.x, sol.fun
    ok = bool(sol.status > 0 and np.all(np.isfinite(x)) and np.all(np.isfinite(r)))
    nfev, njev = int(sol.nfev), int(sol.njev or 0)
    message = str(sol.message)
    gap = math.inf
    J = sol.jac
    if ok and not robust:
        with threadpool_limits(1, user_api="blas"):
            x, r, J, gap, n_f, n_j, polished = _polish(fun, jac, x, r, J, lo, hi)
        nfev += n_f
        njev += n_j
        if polished:
            message += f"; then {polished} Gauss-Newton step{'s' if polished > 1 else ''}"
    return Solution(x=x, fun=r, jac=J, active=active_bounds(x, lo, hi), nfev=nfev, njev=njev, message=message, gap=gap, ok=ok)


def _polish(fun: Callable[[np.ndarray], np.ndarray], jac: Callable[[np.ndarray], np.ndarray], x: np.ndarray,
            r: np.ndarray, J: np.ndarray, lo: np.ndarray,
            hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, int, int, int]:
    """Gauss-Newton steps from the trust-region solver's stop until the step is at rounding level.

    Near the optimum a Gauss-Newton step is exact to rounding while the cost it changes
    moves by less than its own rounding, so inside the quadratic basin a step is taken if
    it does not raise the cost beyond that noise (``1e-9`` relative; outside, ``1e-13``; a
    step that does is halved, six times at most):
    the stop is then pinned by the gradient, to about ``1e-14`` of a standard error,
    where a test on cost differences could pin it only to ``1e-8``. Carried on until no
    parameter moves by more than ``1e-13`` of its size or ``1e-11`` of its standard error
    (the residual's own rounding moves the optimum by about ``1e-12`` of it), at most
    :data:`POLISH_STEPS` times. Returns the point, its residual, Jacobian, gap,
    evaluations and steps taken.
    """
    nfev = njev = taken = 0
    cost = float(np.dot(r, r))
    gap, step = gauss_newton_gap(J, r, x, lo, hi)
    for _ in range(POLISH_STEPS):
        variance = cost / max(r.size - x.size, 1)
        se = np.sqrt(variance / np.maximum(np.sum(J * J, axis=0), 1e-300))
        if np.all(np.abs(step) <= np.maximum(1e-13 * np.abs(x), 1e-11 * se)):
            break
        # Inside the quadratic basin (gap below tolerance) the step is trusted up to the cost's own
        # rounding noise (a residual computed to 1e-11 of its size moves the cost by 1e-12 of itself);
        # outside it, only a step that does not raise the cost.
        slack = 1e-9 if gap <= GAP_TOL else 1e-13
        lam, accepted = 1.0, False
        for _ in range(6):
            x_new = np.clip(x + lam * step, lo, hi)
            r_new = fun(x_new)
            nfev += 1
            c_new = float(np.dot(r_new, r_new)) if np.all(np.isfinite(r_new)) else math.inf
            if c_new <= cost * (1.0 + slack):
                accepted = True
                break
            lam *= 0.5
        if not accepted:
            break
        x, r, cost = x_new, r_new, c_new
        J = jac(x)
        njev += 1
        taken += 1
        gap, step = gauss_newton_gap(J, r, x, lo, hi)
    return x, r, J, gap, nfev, njev, taken


RESTART_SIGMAS = 3.0  # perturbed restarts: this many standard errors along the weakest directions


def restarts(fun: Callable[[np.ndarray], np.ndarray], jac: Callable[[np.ndarray], np.ndarray], sol: Solution,
             lo: np.ndarray, hi: np.ndarray, max_nfev: int) -> list[tuple[str, Solution]]:
    """Fits restarted from a suspicious stop moved :data:`RESTART_SIGMAS` standard errors either way
    along the two least determined directions (the covariance's largest axes), each labelled."""
    J, r = sol.jac, sol.fun
    variance = sol.cost / max(r.size - sol.x.size, 1)
    A = J.T @ J
    scale = np.sqrt(np.maximum(np.diag(A), 1e-300))
    lam, vec = np.linalg.eigh(A / np.outer(scale, scale))
    out = []
    for k in range(min(2, lam.size)):
        axis = vec[:, k] / scale * math.sqrt(variance / max(lam[k], 1e-300))
        for sign in (+1.0, -1.0):
            x0 = np.clip(sol.x + sign * RESTART_SIGMAS * axis, lo, hi)
            out.append((f"restart {'+-'[sign < 0]}{RESTART_SIGMAS:g} sd on axis {k + 1}",
                        solve(fun, jac, x0, lo, hi, max_nfev)))
    return out
