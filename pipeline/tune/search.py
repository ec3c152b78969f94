"""Gain search: differential evolution over a law's gains and its estimator's tuning, then the
answer settled on validation draws (:mod:`pipeline.tune.settle`).

The search is global and seeded: differential evolution on the run's own
*search draws* (seeded by ``tune.seed``), every candidate of a generation
simulated over every draw in one batch call (scipy's ``vectorized=True``), in
``log10`` of every value, from a Latin hypercube in the bounds (the configured
gains play no part: the answer does not depend on where the search starts).
Its best candidates are then scored on *validation draws* of their own seed
(``tune.validation``), and the answer is settled there, on a fixed grid, by a
deterministic rule: the reported cost and the answer are functions of the
validation cost, not of the search's path.

Two modes per law:
- ``tuned``: the law's gains, the SMC boundary layer and the estimator;
- ``paper``: the paper's gains held fixed, only the estimator (and the SMC's
  boundary layer) tuned, so a report can tell better gains from better
  estimation.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from scipy.optimize import differential_evolution

from pipeline.control.controller import control_vector
from pipeline.errors import UserError
from pipeline.model.params import Params, with_values  # noqa: F401 (with_values: the one override function)
from pipeline.tune import settle as st
from pipeline.tune.robust import Draws, Weights, cost_breakdown, evaluate, influence, standard_error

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
# the direction (in log10) of a lower loop bandwidth: smaller gains, process noise and cut-off, a larger
# boundary layer and measurement variance; the equally good answer picked is the farthest that way
GENTLE = {"control.pd.kp": -1, "control.pd.kd": -1, "control.smc.eta": -1, "control.smc.gamma": -1,
          "control.smc.delta": 1, "control.pid.kp": -1, "control.pid.ki": -1, "control.pid.kd": -1,
          "control.fd_cutoff_hz": -1, "estimate.jerk_psd": -1, "estimate.bias_psd": -1,
          "estimate.edge_var_ratio": 1}


def WALK_PRIORITY(path: str) -> int:  # noqa: N802 (a fixed table, as a function)
    """The order the pick moves values in: the boundary layer, the law's gains, the estimator."""
    return 0 if path == DELTA[0] else 1 if path.startswith("control.") else 2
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
    """A tuning run's answer, its validation cost, the equally good set and where the time went.

    ``breakdown`` and ``baseline`` (the paper's gains as configured; mode ``paper`` only: mode
    ``tuned`` never reads the paper's gains) are cost terms on the validation draws;
    ``equally_good`` maps each tuned value to the range ``[lo, hi]`` of that value
    over the validated candidates whose cost is within ``standard_error`` of the best.
    """

    law: str
    mode: str
    values: dict[str, float]
    breakdown: dict[str, float]
    baseline: dict[str, float]
    standard_error: float                  # of the best validated cost
    best_cost: float
    pick_standard_error: float             # of the answer's cost
    equally_good: dict[str, list[float]]
    rule: str
    search: dict[str, Any]                 # the seeded search: generations, evaluations, best on its draws
    settle: dict[str, Any]                 # the settling: candidates validated, rounds, grid
    cpu_s: dict[str, float]                # CPU time [s] (user + sys, this process) by phase
    simulations: dict[str, int]            # trajectories simulated by phase
    seconds: float                         # wall time [s]


CHECK_SHORTLIST = 2   # the check search's best nodes validated
RESOLVE_Z = 2.0   # the check replaces the settled start only when better by this many paired standard errors
RULE = ("the gentlest equally good answer: from a local minimum of the validation cost on a fixed log10 grid of "
        f"{st.GRID_DECADES:g} decades, each value moved in turn toward a lower loop bandwidth (smaller gains, "
        "process noise and cut-off; larger boundary layer and measurement variance) while the cost stays "
        "within one Monte Carlo standard error of that minimum")


def _decode(x: np.ndarray, dims: list[tuple[str, float, float]]) -> dict[str, float]:
    return {path: float(10.0 ** xi) for (path, _, _), xi in zip(dims, x)}


def _node_values(node: st.Index, dims: list[tuple[str, float, float]]) -> dict[str, float]:
    return {path: float(10.0 ** (k * st.GRID_DECADES)) for (path, _, _), k in zip(dims, node)}


def tune(params: Params, law: str, draws: Draws, validation: Draws, **kw: Any) -> TuneResult:
    """:func:`_tune` with one BLAS thread: each candidate's estimator solves a 3 x 3 Riccati
    equation, a fraction of a millisecond on one thread, where a pool of threads on a shared
    machine took 50 ms each (half of a small tune's time); the simulations run in numba's threads."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, user_api="blas"):
        return _tune(params, law, draws, validation, **kw)


def _tune(params: Params, law: str, draws: Draws, validation: Draws, *, mode: str = "tuned",
          weights: Weights = Weights(), budget: int = 7, popsize: int = 4, seed: int = 0,
          validation_seed: int = 0, shortlist: int = 6, search_replicates: int = 1,
          progress: Callable[[str, int, float], None] | None = None) -> TuneResult:
    """Minimise the robust cost of ``law``: settle the answer on ``validation``, check it with a search on ``draws``.

    Two differential evolutions run: one on the validation draws'
    first ``search_replicates`` replicates, seeded by ``validation_seed``, whose best ``shortlist`` grid
    nodes start the settling (:func:`pipeline.tune.settle.settle`); and one on the
    search draws, seeded by ``seed``, whose best ``CHECK_SHORTLIST`` nodes are validated as a
    check. The check's best replaces the settled one's start only when it is *resolvably*
    better on the validation draws (by more than ``RESOLVE_Z`` paired standard
    errors): then the settled answer was not the problem's, and the output says so.
    So a change of ``seed`` changes the answer only when it finds a better one.

    Parameters
    ----------
    draws : Draws
        The check's search draws (seeded by ``seed``).
    validation : Draws
        The draws the answer is settled and its cost reported on (seeded by ``validation_seed``).
    budget : int
        Generations of the global differential evolution (``maxiter``); the check runs half as many.
    popsize : int
        Population multiplier (scipy's ``popsize``: ``popsize x n_dims`` candidates).
    shortlist : int
        The global search's best distinct grid nodes validated as starts of the settling.
    search_replicates : int
        The validation replicates the global search runs on.
    progress : callable, optional
        Called with (phase, step, best cost) after each generation or validation batch.
    """
    t_wall = time.perf_counter()
    run = _Tuning(params, law, validation, weights, mode, popsize, progress)
    glob = run.search(validation.first_replicates(search_replicates), "global", validation_seed, budget)
    ranked = np.argsort(glob.population_energies, kind="stable")
    starts = list(dict.fromkeys(st.to_node(glob.population[i]) for i in ranked))[:shortlist]
    s = run.settle_from(starts)

    chk = run.search(draws, "check", seed, max(1, budget // 2))
    t0 = time.process_time()
    ranked = np.argsort(chk.population_energies, kind="stable")
    checks = list(dict.fromkeys(tuple(int(v) for v in np.clip(st.to_node(chk.population[i]), run.lo, run.hi))
                                for i in ranked))[:CHECK_SHORTLIST]
    new = [n for n in checks if n not in run.phis]
    if new:
        run.scores.update(zip(new, run.score(new)))
    node = min(checks, key=lambda n: (run.scores[n][0], checks.index(n)))
    diff = run.phis[node] - run.phis[s.best]
    d_mean = float(diff.mean())
    d_se = float(standard_error(diff, validation.replicate)[0])
    resolved = d_mean < -RESOLVE_Z * d_se
    run.cpu["check"] += time.process_time() - t0
    if resolved:              # the check found a resolvably better basin: settle again from it
        s = run.settle_from([node])

    parts, pick_se, values = run.baselines(s)
    dims = run.dims
    equally = {p: [float(10.0 ** (a * st.GRID_DECADES)), float(10.0 ** (b * st.GRID_DECADES))]
               for (p, _, _), (a, b) in zip(dims, s.ranges)}
    inside = sum(1 for c, _ in s.scores.values() if c <= s.threshold)
    return TuneResult(
        law=law, mode=mode, values=values,
        breakdown={k: float(v[0]) for k, v in parts.items()},
        baseline={k: float(v[1]) for k, v in parts.items()} if mode == "paper" else {},
        standard_error=s.standard_error, best_cost=s.cost(s.best), pick_standard_error=pick_se,
        equally_good=equally, rule=RULE,
        search={"global": {"seed": validation_seed,
                           "draws": f"the validation draws' first {search_replicates} replicates",
                           "generations": glob.generations, "evaluations": int(glob.nfev),
                           "best_cost": float(glob.fun), "shortlist": shortlist},
                "check": {"seed": seed, "draws": draws.n, "generations": chk.generations,
                          "evaluations": int(chk.nfev), "best_on_its_draws": float(chk.fun),
                          "validated": len(checks), "best_validated": _node_values(node, dims),
                          "validation_cost": float(run.phis[node].mean()),
                          "minus_settled_best": d_mean, "standard_error": d_se,
                          "resolvably_better": bool(resolved)},
                "budget": budget, "popsize": popsize},
        settle={"validated": len(s.scores), "equally_good_validated": inside,
                "grid_decades": st.GRID_DECADES, "best_values": _node_values(s.best, dims),
                "lowest_cost_validated": s.cost(s.lowest)},
        cpu_s={k: round(v, 2) for k, v in run.cpu.items()}, simulations=run.sims,
        seconds=time.perf_counter() - t_wall)


class _Tuning:
    """One tune's search space, its validated nodes and its bookkeeping (CPU and simulations by phase)."""

    def __init__(self, params: Params, law: str, validation: Draws, weights: Weights, mode: str,
                 popsize: int, progress: Callable[[str, int, float], None] | None) -> None:
        self.params, self.law, self.validation, self.weights = params, law, validation, weights
        self.mode, self.popsize, self.progress = mode, popsize, progress
        self.dims = space(law, params.control.estimator, mode, params.sim.sensing)
        self.bounds = [(a, b) for _, a, b in self.dims]
        self.cpu: dict[str, float] = {}
        self.sims: dict[str, int] = {"global": 0, "settle": 0, "check": 0, "baselines": 0}
        self.phis: dict[st.Index, np.ndarray] = {}          # each validated node's influence values
        self.scores: dict[st.Index, tuple[float, float]] = {}   # each validated node's cost and its error
        self.batches = 0
        self.lo, self.hi = st.node_bounds(self.bounds)
        self.order = sorted(range(len(self.dims)), key=lambda j: (WALK_PRIORITY(self.dims[j][0]), j))
        self.gentle = [GENTLE[p] for p, _, _ in self.dims]

    def rows_of(self, X: np.ndarray) -> np.ndarray:
        return np.stack([candidate_row(self.params, self.law, _decode(x, self.dims)) for x in X])

    def search(self, on: Draws, phase: str, de_seed: int, generations: int) -> Any:
        """A seeded differential evolution of ``generations`` on the draws ``on``."""
        generation = 0

        def objective(X: np.ndarray) -> np.ndarray:
            X = np.atleast_2d(X.T) if X.ndim == 2 else X[None, :]
            self.sims[phase] += X.shape[0] * on.n
            return cost_breakdown(evaluate(self.rows_of(X), on), self.weights)["cost"]

        def callback(intermediate_result: Any) -> None:
            nonlocal generation
            generation += 1
            if self.progress is not None:
                self.progress(phase, generation, float(intermediate_result.fun))

        t0 = time.process_time()
        res = differential_evolution(objective, self.bounds, maxiter=generations, popsize=self.popsize,
                                     seed=de_seed, vectorized=True, updating="deferred", polish=False,
                                     tol=0.0, init=_initial_population(self.dims, self.popsize, de_seed),
                                     callback=callback, mutation=(0.5, 1.0), recombination=0.7)
        self.cpu[phase] = time.process_time() - t0
        res.generations = generation
        return res

    def score(self, nodes: list[st.Index]) -> list[tuple[float, float]]:
        """The validation cost and its standard error of each grid node."""
        X = np.array(nodes, dtype=float) * st.GRID_DECADES
        phi = influence(evaluate(self.rows_of(X), self.validation), self.weights)["cost"]
        self.sims["settle"] += len(nodes) * self.validation.n
        self.phis.update(zip(nodes, phi))
        self.batches += 1
        J, se = phi.mean(axis=1), standard_error(phi, self.validation.replicate)
        if self.progress is not None:
            self.progress("settle", self.batches, float(J.min()))
        return list(zip(J, se))

    def settle_from(self, starts: list[st.Index]) -> st.Settled:
        t0 = time.process_time()
        out = st.settle(self.score, starts, self.lo, self.hi, self.gentle, order=self.order, cache=self.scores)
        self.cpu["settle"] = self.cpu.get("settle", 0.0) + time.process_time() - t0
        return out

    def baselines(self, s: st.Settled) -> tuple[dict[str, np.ndarray], float, dict[str, float]]:
        """The answer's cost breakdown (and the paper's gains' beside it), its standard error, its values."""
        t0 = time.process_time()
        values = _node_values(s.pick, self.dims)
        rows = [candidate_row(self.params, self.law, values)]
        if self.mode == "paper":       # the paper's gains as configured, beside their tuned estimator
            rows.append(candidate_row(self.params, self.law, {}))
        M = evaluate(np.stack(rows), self.validation)
        self.sims["baselines"] += len(rows) * self.validation.n
        parts = cost_breakdown(M, self.weights)
        pick_se = float(standard_error(influence(M[:1], self.weights)["cost"], self.validation.replicate)[0])
        self.cpu["baselines"] = time.process_time() - t0
        return parts, pick_se, values


def _initial_population(dims: list[tuple[str, float, float]], popsize: int, seed: int) -> np.ndarray:
    """A seeded Latin hypercube in the bounds (``popsize x dims`` members)."""
    from scipy.stats import qmc

    n = max(popsize * len(dims), 5)          # scipy's differential evolution needs 5 members or more
    lo = np.array([d[1] for d in dims])
    hi = np.array([d[2] for d in dims])
    return qmc.scale(qmc.LatinHypercube(d=len(dims), seed=seed).random(n), lo, hi)
