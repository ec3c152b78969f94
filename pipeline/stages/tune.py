"""``rwp tune``: robust gains for each law on the identified model with the rig's sensing."""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path
from typing import Any

import yaml

from pipeline.stages import common
from pipeline.errors import UserError
from pipeline.io import write_text
from pipeline.model.params import PAPER_LAWS


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("tune", help="robust gain tuning on the identified model",
                       description="Tune a law's gains, its estimator and the SMC boundary layer "
                                   "for a robust Monte Carlo cost (differential evolution).")
    p.add_argument("--controller", required=True, choices=PAPER_LAWS)
    p.add_argument("--mode", choices=("tuned", "paper"), default="tuned",
                   help="tuned: gains + estimator; paper: the paper's gains fixed, estimator (and "
                        "SMC boundary layer) tuned")
    p.add_argument("--budget", type=common.positive_int, help="generations (default tune.budget)")
    p.add_argument("--draws", type=common.positive_int, help="Monte Carlo draws (default tune.draws)")
    p.add_argument("--friction", type=Path, help="identified friction (fit friction's JSON)")
    p.add_argument("--motor", type=Path, help="identified motor (fit motor's JSON)")
    p.add_argument("--out", type=Path, help="write the gains and the cost breakdown (YAML)")
    common.add_progress_arg(p)
    common.add_params_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from pipeline.tune.identified import identified_model
    from pipeline.tune.robust import make_draws
    from pipeline.tune.roa import region_of_attraction
    from pipeline.tune.search import candidate_row, tune, with_values

    # what this command sets, under --set as every command's options: the rig's sensing, the
    # estimator tuned with the gains (tune.estimator), and the tuned configuration resting inside
    # the upright code (the paper's laws run as published)
    options = {"sim.sensing": "adc",
               "control.estimator": common.compose(args, identified=False).params.tune.estimator,
               "control.rest.enabled": args.mode == "tuned",
               **{k: v for k, v in (("tune.draws", args.draws), ("tune.budget", args.budget)) if v is not None}}
    composed = common.compose(args, options)
    params = composed.params
    tcfg = params.tune
    # the uncertainty and provenance of the identification (its values are in `params` already,
    # from the fits compose_params read)
    fits = composed.identified or {}
    _, unc, model_info = identified_model(params, fits.get("friction"), fits.get("motor"),
                                          dataclasses.asdict(tcfg.prior))
    weights = tcfg.weights
    n_draws, budget = tcfg.draws, tcfg.budget
    draws = make_draws(params, unc, n_draws, tcfg.seed, tuple(tcfg.theta0_range_deg),
                       tuple(tcfg.noise_counts_range))
    bar = tqdm(total=budget, desc=f"tune {args.controller} ({args.mode})", unit="gen",
               file=sys.stderr, disable=common.bar_disable(args))

    def progress(gen: int, best: float) -> None:
        bar.update(1)
        bar.set_postfix(best=f"{best:.3g}")

    res = tune(params, args.controller, draws, mode=args.mode, weights=weights, budget=budget,
               popsize=tcfg.popsize, seed=tcfg.seed, progress=progress)
    bar.close()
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
                   "popsize": tcfg.popsize, "seed": tcfg.seed},
        "draws": draws.info,
        "weights": dataclasses.asdict(weights),
        "provenance": {"source": "simulation (virtual rig model)", "model": params.sim.model,
                       "sensing": params.sim.sensing, "estimator": params.control.estimator,
                       "allocation": params.control.allocation, "rate_hz": params.control.rate_hz,
                       "identified": model_info, "params_file": str(args.params),
                       "parameters": composed.provenance,
                       "design_model": params.to_dict(("plant", "friction", "motor"))},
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
