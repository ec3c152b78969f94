"""Gain search: differential evolution over a law's gains and its estimator's tuning.

Every candidate of a generation is simulated over every Monte Carlo draw in
one batch call (scipy's ``vectorized=True``), so a generation costs one
parallel run of ``popsize x n_draws`` trajectories. Positive parameters are
searched in log10; the search is seeded and repeatable.

Two modes per law:
- ``tuned``: the law's gains, the SMC boundary layer and the estimator;
- ``paper``: the paper's gains held fixed, only the estimator (and the SMC's
  boundary layer) tuned, so a report can tell better gains from better
  estimation.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from scipy.optimize import differential_evolution

from pipeline.control.controller import control_vector
from pipeline.errors import UserError
from pipeline.model.params import Params, with_values  # noqa: F401 (with_values: the one override function)
from pipeline.tune.robust import Draws, Weights, cost_breakdown, evaluate

# (parameter path, log10 lower bound, log10 upper bound)
GAIN_SPACE = {
    "pd": [("control.pd.kp", math.log10(0.3), math.log10(60.0)),
           ("control.pd.kd", math.log10(0.02), math.log10(15.0))],
    "smc": [("control.smc.eta", math.log10(0.3), math.log10(60.0)),
            ("control.smc.gamma", math.log10(0.3), math.log10(30.0))],
    "pid": [("control.pid.kp", math.log10(0.3), math.log10(80.0)),
            ("control.pid.ki", math.log10(0.01), math.log10(50.0)),
            ("control.pid.kd", math.log10(0.02), math.log10(15.0))],
}
DELTA = ("control.smc.delta", math.log10(0.003), math.log10(2.0))
ESTIMATOR_SPACE = {
    "fd": [("control.fd_cutoff_hz", math.log10(1.0), math.log10(250.0))],
    "kalman": [("estimate.jerk_psd", 0.0, 9.0)],
    "kalman_model": [("estimate.bias_psd", -2.0, 8.0),
                     ("estimate.edge_var_ratio", -2.0, 0.5)],
}


def space(law: str, estimator: str, mode: str, sensing: str = "adc") -> list[tuple[str, float, float]]:
    """Decision variables of a search."""
    dims = list(GAIN_SPACE[law]) if mode == "tuned" else []
    if law == "smc":
        dims.append(DELTA)
    if sensing == "adc":
        if estimator not in ESTIMATOR_SPACE:
            raise UserError(f"control.estimator = {estimator!r}: cannot be tuned")
        dims += ESTIMATOR_SPACE[estimator]
    if not dims:
        raise UserError(f"nothing to tune for {law} in mode {mode!r} with ideal sensing")
    return dims


def candidate_row(params: Params, law: str, values: dict[str, float]) -> np.ndarray:
    """The controller vector of one candidate (its estimator gains computed from its noise)."""
    p = with_values(params, values)
    kalman = None
    if p.sim.sensing == "adc" and p.control.estimator != "fd":
        from pipeline.estimate.loop import fixed_gains

        kalman = fixed_gains(p, loop_only=True)
    return control_vector(p, law, kalman=kalman)


@dataclass(frozen=True)
class TuneResult:
    law: str
    mode: str
    values: dict[str, float]
    breakdown: dict[str, float]
    baseline: dict[str, float]
    n_evaluations: int
    generations: int
    seconds: float


def _decode(x: np.ndarray, dims: list[tuple[str, float, float]]) -> dict[str, float]:
    return {path: float(10.0 ** xi) for (path, _, _), xi in zip(dims, x)}


def tune(params: Params, law: str, draws: Draws, *, mode: str = "tuned", weights: Weights = Weights(),
         budget: int = 20, popsize: int = 8, seed: int = 0,
         progress: Callable[[int, float], None] | None = None) -> TuneResult:
    """Minimise the robust cost of ``law`` over ``draws``.

    Parameters
    ----------
    budget : int
        Generations of differential evolution (``maxiter``).
    popsize : int
        Population multiplier (scipy's ``popsize``: ``popsize x n_dims`` candidates).
    progress : callable(generation, best_cost), optional
    """
    dims = space(law, params.control.estimator, mode, params.sim.sensing)
    bounds = [(lo, hi) for _, lo, hi in dims]
    n_eval = 0

    def objective(X: np.ndarray) -> np.ndarray:
        nonlocal n_eval
        X = np.atleast_2d(X.T) if X.ndim == 2 else X[None, :]
        rows = np.stack([candidate_row(params, law, _decode(x, dims)) for x in X])
        n_eval += rows.shape[0]
        return cost_breakdown(evaluate(rows, draws), weights)["cost"]

    generation = 0

    def callback(intermediate_result: Any) -> None:
        nonlocal generation
        generation += 1
        if progress is not None:
            progress(generation, float(intermediate_result.fun))

    t0 = time.perf_counter()
    # paper's gains as one member of the initial population, so tuning can only improve on them
    init = _initial_population(params, dims, popsize, seed)
    res = differential_evolution(objective, bounds, maxiter=budget, popsize=popsize, seed=seed,
                                 vectorized=True, updating="deferred", polish=False, tol=1e-3,
                                 init=init, callback=callback, mutation=(0.5, 1.0), recombination=0.7)
    seconds = time.perf_counter() - t0
    values = _decode(res.x, dims)
    best = cost_breakdown(evaluate(candidate_row(params, law, values)[None, :], draws), weights)
    base = cost_breakdown(evaluate(candidate_row(params, law, {})[None, :], draws), weights)
    return TuneResult(law=law, mode=mode, values=values,
                      breakdown={k: float(v[0]) for k, v in best.items()},
                      baseline={k: float(v[0]) for k, v in base.items()},
                      n_evaluations=n_eval, generations=generation, seconds=seconds)


def _initial_population(params: Params, dims: list[tuple[str, float, float]], popsize: int,
                        seed: int) -> np.ndarray:
    """Latin hypercube in the bounds, with the current parameter values as the first member."""
    from scipy.stats import qmc

    n = popsize * len(dims)
    lo = np.array([d[1] for d in dims])
    hi = np.array([d[2] for d in dims])
    pop = qmc.scale(qmc.LatinHypercube(d=len(dims), seed=seed).random(n), lo, hi)
    current = []
    for path, a, b in dims:
        obj: Any = params
        for part in path.split("."):
            obj = getattr(obj, part)
        v = float(obj)
        current.append(min(max(math.log10(v), a), b) if v > 0 else a)
    pop[0] = current
    return pop
