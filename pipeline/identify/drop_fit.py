"""One friction model fitted to free swings until it reaches its optimum (docs/model.md section 3.3).

The problem (:class:`DropProblem`): the recorded angles of several drops minus the
model's (:mod:`pipeline.identify.drop_model`), in the shared ratios ``G/I``, ``Cv/I``,
``Cc/I`` (``Cq/I`` for ``vcq``) and each drop's start (a release instant and angle, or
the angle and rate of a swing under way) and sensor offset. Its Jacobian is exact: forward
sensitivities of the integrator (:mod:`pipeline.identify.drop_sensitivity`, held to a
complex step through the same arithmetic by a test), so the solver's steps and the
stationarity test see the model itself, not a finite difference across its kinks.

The solver (:func:`pipeline.identify.lsq.solve`) is scipy's bounded trust-region least
squares with that Jacobian, then Gauss-Newton steps that polish the stop to machine
precision, and a test on the cost: the decrease a Gauss-Newton step from the stop
still predicts, in units of the residual variance (``gap``; the squared distance to
the optimum in standard errors). A stop with ``gap`` above ``GAP_TOL`` is suspicious; the fit
then restarts from starts perturbed by a few standard errors along the least
determined directions and keeps the lowest cost (:func:`fit_candidate`). A decay
recorded to rest has one cost basin per half swing at which the model sticks; the
fit tries the neighbouring ones as well (:func:`_other_stick_basins`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from pipeline.errors import UserError
from pipeline.identify import lsq
from pipeline.identify.drop_model import response
from pipeline.identify.drop_sensitivity import free_response_grad
from pipeline.identify.lsq import Solution
from pipeline.identify.drop_prep import DropWindow
from pipeline.model.params import IdentifyFriction

MODELS = ("vc", "vcq")
SHARED = {"vc": ("G_over_I", "Cv_over_I", "Cc_over_I"),
          "vcq": ("G_over_I", "Cv_over_I", "Cc_over_I", "Cq_over_I")}
N_PER_DROP = 3        # (t0 or theta0), (theta0 or omega0), offset


@dataclass
class DropProblem:
    """Recorded minus modelled angle of every drop in its window, and its exact Jacobian."""

    drops: list[DropWindow]
    dt: float
    n_shared: int

    def unpack(self, x: np.ndarray, i: int) -> tuple[float, float, float, float]:
        """(t0, theta0, omega0, offset) of drop ``i``."""
        w = self.drops[i]
        p1, p2, off = x[self.n_shared + N_PER_DROP * i: self.n_shared + N_PER_DROP * (i + 1)]
        if w.from_rest:
            return p1, p2, 0.0, off
        return w.t0_s, p1, p2, off

    def ratios(self, x: np.ndarray) -> np.ndarray:
        """``(G/I, Cv/I, Cc/I, Cq/I)`` (``Cq/I = 0`` under ``vc``)."""
        return np.array([x[0], x[1], x[2], x[3] if self.n_shared == 4 else 0.0])

    def model_one(self, x: np.ndarray, i: int, ratios: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Drop ``i``'s modelled recorded angle [rad] (offset included) and rate [rad/s]."""
        w = self.drops[i]
        t0, th0, om0, off = self.unpack(x, i)
        theta, omega = response(self.ratios(x) if ratios is None else ratios, th0, om0, w.t_s - t0, self.dt)
        return theta + off, omega

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """Recorded minus modelled angle of every drop in its window [rad]."""
        return np.concatenate([w.theta_rad - self.model_one(x, i)[0] for i, w in enumerate(self.drops)])

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """``d residual / d x``, exact to rounding (forward sensitivities); the offset's column is -1."""
        n = sum(w.t_s.size for w in self.drops)
        J = np.zeros((n, x.size))
        a, c, d, e = self.ratios(x)
        row = 0
        for i, w in enumerate(self.drops):
            m = w.t_s.size
            t0, th0, om0, _ = self.unpack(x, i)
            col = self.n_shared + N_PER_DROP * i
            # Directions in (a, c, d, e, theta0, omega0, t0): the shared ratios, then the drop's start.
            starts = (6, 4) if w.from_rest else (4, 5)
            D = np.zeros((7, self.n_shared + 2))
            for j in range(self.n_shared):
                D[j, j] = 1.0
            D[starts[0], self.n_shared] = D[starts[1], self.n_shared + 1] = 1.0
            theta, omega = np.empty(m), np.empty(m)
            dtheta = np.empty((m, D.shape[1]))
            free_response_grad(a, c, d, e, th0, om0, w.t_s - t0, self.dt, D, theta, omega, dtheta)
            J[row:row + m, :self.n_shared] = -dtheta[:, :self.n_shared]
            J[row:row + m, col:col + 2] = -dtheta[:, self.n_shared:]
            J[row:row + m, col + 2] = -1.0
            row += m
        return J

    def size(self) -> int:
        return self.n_shared + N_PER_DROP * len(self.drops)


def solve(prob: DropProblem, x0: np.ndarray, lo: np.ndarray, hi: np.ndarray, max_nfev: int) -> Solution:
    """One local fit of ``prob`` from ``x0`` (:func:`pipeline.identify.lsq.solve`)."""
    return lsq.solve(prob.residuals, prob.jacobian, x0, lo, hi, max_nfev)


@dataclass
class Candidate:
    """One friction model fitted: where it stopped, from which start, and what else was tried."""

    model: str
    prob: DropProblem
    sol: Solution
    start: str
    x0: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    tried: list[dict[str, Any]] = field(default_factory=list)   # every start: label, rmse, gap, x

    @property
    def x(self) -> np.ndarray:
        return self.sol.x

    @property
    def res(self) -> np.ndarray:
        return self.sol.fun

    @property
    def rmse(self) -> float:
        return self.sol.rmse


def initial_vector(drops: list[DropWindow], model: str, shared: np.ndarray | None = None) -> np.ndarray:
    """The data's first guesses: shared ratios (median over drops) and each drop's start and offset."""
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
    x0 = initial_vector(drops, model)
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


def _bounds(n_shared: int, size: int, a0: float) -> tuple[np.ndarray, np.ndarray]:
    lo = np.full(size, -np.inf)
    hi = np.full(size, np.inf)
    lo[:n_shared] = [1e-6 * a0] + [0.0] * (n_shared - 1)
    return lo, hi


def floor_rad(drops: list[DropWindow]) -> float:
    """The sensor's floor [rad]: quantisation (uniform over one step) and white noise."""
    return max(math.sqrt(np.mean([w.quantum_rad**2 / 12 + w.noise_rad**2 for w in drops])), 1e-9)


def fit_candidate(drops: list[DropWindow], model: str, settings: IdentifyFriction, prior: dict[str, np.ndarray],
                  names: str, x_start: np.ndarray | None = None, basins: bool = True) -> Candidate:
    """Fit ``model`` from the data's starts (or from ``x_start``) to its optimum.

    Raises
    ------
    UserError
        No start converges to a finite cost, or ``G/I`` ends on its bound.
    """
    n_shared = len(SHARED[model])
    prob = DropProblem(drops=drops, dt=settings.dt, n_shared=n_shared)
    floor = floor_rad(drops)
    starts = [("joint fit", x_start)] if x_start is not None else _starts(drops, model, prior)
    tried: list[dict[str, Any]] = []
    best: tuple[Solution, str, np.ndarray, np.ndarray, np.ndarray] | None = None
    for label, x0 in starts:
        lo, hi = _bounds(n_shared, prob.size(), x0[0])
        x0 = np.clip(x0, lo, hi)
        sol = solve(prob, x0, lo, hi, settings.max_nfev)
        tried.append(_tried(label, sol))
        if best is None or sol.rmse < best[0].rmse:
            best = (sol, label, x0, lo, hi)
        if math.isfinite(sol.rmse) and (sol.rmse <= 3 * floor or label.startswith("from vc") or x_start is not None):
            break           # at the sensor floor, or vcq refining vc: no other start does better
    sol, start, x0, lo, hi = cast(tuple[Solution, str, np.ndarray, np.ndarray, np.ndarray], best)  # starts is not empty
    if not math.isfinite(sol.rmse):
        raise UserError(f"{names}: the friction fit ({model}) did not converge ({sol.message}): "
                        "check the angle column's units (rad) and the sample times")
    if not sol.converged:
        sol, start = _restart(prob, sol, start, lo, hi, settings, tried)
    if basins and x_start is None:
        sol, start = _other_stick_basins(prob, sol, start, lo, hi, settings, tried)
    if sol.x[0] <= lo[0] * 1.0001:
        raise UserError(f"{names}: the friction fit ({model}) put G/I at its bound: no pendulum motion fits")
    return Candidate(model=model, prob=prob, sol=sol, start=start, x0=x0, lower=lo, upper=hi, tried=tried)


def _tried(label: str, sol: Solution) -> dict[str, Any]:
    """One start's record: its label, where it stopped (``x``, ``cost``: kept out of the output)."""
    return {"start": label, "rmse_deg": math.degrees(sol.rmse), "converged": bool(sol.converged),
            "x": sol.x.copy(), "cost": sol.cost if sol.ok else math.inf}


def _restart(prob: DropProblem, sol: Solution, start: str, lo: np.ndarray, hi: np.ndarray,
             settings: IdentifyFriction, tried: list[dict[str, Any]]) -> tuple[Solution, str]:
    """A suspicious stop restarted from perturbed starts (:func:`pipeline.identify.lsq.restarts`): the
    lowest cost is kept."""
    best, label = sol, start
    for how, s in lsq.restarts(prob.residuals, prob.jacobian, sol, lo, hi, settings.max_nfev):
        tried.append(_tried(how, s))
        if s.ok and s.cost < best.cost:
            best, label = s, f"{start}, {how}"
    return best, label


def _stick_counts(prob: DropProblem, x: np.ndarray) -> list[int]:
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


def _other_stick_basins(prob: DropProblem, sol: Solution, start: str, lo: np.ndarray, hi: np.ndarray,
                        settings: IdentifyFriction, tried: list[dict[str, Any]]) -> tuple[Solution, str]:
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
        return sol, start
    best = (sol, start)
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
            s_new = solve(prob, trial, lo, hi, settings.max_nfev)
            word = "earlier" if direction > 0 else "later"
            tried.append(_tried(f"stick one half swing {word}", s_new))
            if not (s_new.ok and s_new.cost < best[0].cost * (1 - 1e-9)):
                break
            best = (s_new, f"{best[1]}, then {word} stick")
    return best
