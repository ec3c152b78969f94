"""``rwp tune``: robust gains for each law on the identified model with the rig's sensing."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import yaml

from pipeline import cliutil
from pipeline.errors import UserError
from pipeline.io import write_text
from pipeline.model.params import CONTROLLERS, Params


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("tune", help="robust gain tuning on the identified model",
                       description="Tune a law's gains, its estimator and the SMC boundary layer "
                                   "for a robust Monte Carlo cost (differential evolution).")
    p.add_argument("--controller", required=True, choices=CONTROLLERS)
    p.add_argument("--mode", choices=("tuned", "paper"), default="tuned",
                   help="tuned: gains + estimator; paper: the paper's gains fixed, estimator (and "
                        "SMC boundary layer) tuned")
    p.add_argument("--budget", type=cliutil.positive_int, help="generations (default tune.budget)")
    p.add_argument("--draws", type=cliutil.positive_int, help="Monte Carlo draws (default tune.draws)")
    p.add_argument("--friction", type=Path, help="identified friction (fit friction's JSON)")
    p.add_argument("--motor", type=Path, help="identified motor (fit motor's JSON)")
    p.add_argument("--out", type=Path, help="write the gains and the cost breakdown (YAML)")
    cliutil.add_params_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from pipeline.tune.identified import identified_model
    from pipeline.tune.robust import Weights, make_draws
    from pipeline.tune.roa import region_of_attraction
    from pipeline.tune.search import candidate_row, tune

    raw = cliutil.load_raw(args)
    tcfg = raw.get("tune")
    if not isinstance(tcfg, dict):
        raise UserError(f"{args.params}: no `tune` section")
    base = cliutil.load(args)
    from pipeline.identify.apply import read_fit

    friction, motor = read_fit(args.friction), read_fit(args.motor)
    params, unc, model_info = identified_model(base, friction, motor, tcfg.get("prior", {}))
    params = params.replace(sim=_rig_sim(params))
    estimator = tcfg.get("estimator", params.control.estimator)
    if estimator not in ("fd", "kalman", "kalman_model"):
        raise UserError(f"tune.estimator = {estimator!r}: must be fd, kalman or kalman_model")
    import dataclasses

    params = params.replace(control=dataclasses.replace(params.control, estimator=estimator))
    # the tuned configuration rests inside the upright code; the paper's laws run as published
    params = params.replace(control=dataclasses.replace(
        params.control, rest=dataclasses.replace(params.control.rest, enabled=args.mode == "tuned")))
    try:
        weights = Weights(**tcfg.get("weights", {}))
    except TypeError as exc:
        raise UserError(f"tune.weights: {exc}") from None
    n_draws = args.draws or int(tcfg.get("draws", 64))
    budget = args.budget or int(tcfg.get("budget", 15))
    draws = make_draws(params, unc, n_draws, int(tcfg.get("seed", 1)),
                       tuple(tcfg.get("theta0_range_deg", (2.0, 10.0))),
                       tuple(tcfg.get("noise_counts_range", (0.0, 0.0))))
    bar = tqdm(total=budget, desc=f"tune {args.controller} ({args.mode})", unit="gen",
               file=sys.stderr, disable=None)

    def progress(gen: int, best: float) -> None:
        bar.update(1)
        bar.set_postfix(best=f"{best:.3g}")

    res = tune(params, args.controller, draws, mode=args.mode, weights=weights, budget=budget,
               popsize=int(tcfg.get("popsize", 6)), seed=int(tcfg.get("seed", 1)), progress=progress)
    bar.close()
    from pipeline.tune.search import with_values

    from pipeline.tune.robust import cost_breakdown, evaluate

    tuned = with_values(params, res.values)
    roa = region_of_attraction(tuned, candidate_row(params, args.controller, res.values))
    # the paper's rig as published: its gains with raw finite differences, on the same draws
    raw_fd = {"control.estimator": "fd", "control.fd_cutoff_hz": 0.0, "control.rest.enabled": False}
    as_published = cost_breakdown(evaluate(candidate_row(params, args.controller, raw_fd)[None, :], draws),
                                  weights)
    as_published = {k: float(v[0]) for k, v in as_published.items()}
    out = {
        "controller": args.controller,
        "mode": args.mode,
        "values": res.values,
        # what `--overrides FILE` applies: the tuned values and the estimator they were tuned with
        "overrides": {**res.values, "control.estimator": params.control.estimator,
                      "control.rest.enabled": params.control.rest.enabled},
        "cost": {"tuned": res.breakdown, "paper_gains_as_configured": res.baseline,
                 "paper_gains_raw_fd": as_published},
        "improvement_robust_itae": 1 - res.breakdown["robust_itae"] / res.baseline["robust_itae"],
        "improvement_itae_mean": 1 - res.breakdown["itae_mean"] / res.baseline["itae_mean"],
        "region_of_attraction": roa,
        "search": {"generations": res.generations, "evaluations": res.n_evaluations,
                   "seconds": round(res.seconds, 2), "budget": budget,
                   "popsize": int(tcfg.get("popsize", 6)), "seed": int(tcfg.get("seed", 1))},
        "draws": draws.info,
        "weights": weights.__dict__,
        "provenance": {"source": "simulation (virtual rig model)", "model": params.sim.model,
                       "sensing": params.sim.sensing, "estimator": params.control.estimator,
                       "allocation": params.control.allocation, "rate_hz": params.control.rate_hz,
                       "identified": model_info, "params_file": str(args.params)},
    }
    text = "# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)\n" + \
        yaml.safe_dump(_plain(out), sort_keys=False)
    if args.out:
        write_text(args.out, text)
    b, p0 = res.breakdown, res.baseline
    print(f"{args.controller} ({args.mode}): cost {p0['cost']:.3g} -> {b['cost']:.3g}, "
          f"ITAE mean {p0['itae_mean']:.3g} -> {b['itae_mean']:.3g}, worst {p0['itae_worst']:.3g} -> "
          f"{b['itae_worst']:.3g}, RMS V {p0['rms_v_mean']:.3g} -> {b['rms_v_mean']:.3g}, "
          f"fell {b['fell_fraction']:.0%}, ROA {roa['roa_deg']:g} deg, {res.seconds:.1f} s; from "
          f"{params.sim.recovery_s:g} s: RMS V {b['rms_v_after_recovery']:.3g}, relay "
          f"{b['relay_switches_per_s']:.3g}/s, upright code {b['upright_code_frac']:.1%}")
    return 0


def _rig_sim(params: Params):
    import dataclasses

    return dataclasses.replace(params.sim, sensing="adc")


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, float):
        return None if not math.isfinite(obj) else obj
    if hasattr(obj, "item"):
        return _plain(obj.item())
    return obj
