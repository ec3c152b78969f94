"""``rwp tune``: robust gains for each law on the identified model with the rig's sensing."""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pipeline.stages import common
from pipeline.errors import UserError
from pipeline.model.params import PAPER_LAWS

if TYPE_CHECKING:
    from pipeline.tune.tuned_file import TunedGains


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("tune", help="robust gain tuning on the identified model",
                       description="Tune a law's gains, its estimator and the SMC boundary layer "
                                   "for a robust Monte Carlo cost: differential evolution, then the answer "
                                   "settled on validation draws (tune.validation) by a stated rule.")
    p.add_argument("--controller", required=True, choices=PAPER_LAWS)
    p.add_argument("--mode", choices=("tuned", "paper"), default="tuned",
                   help="tuned: gains + estimator; paper: the paper's gains fixed, estimator (and "
                        "SMC boundary layer) tuned")
    p.add_argument("--budget", type=common.positive_int,
                   help="generations of each search (default tune.budget)")
    p.add_argument("--draws", type=common.positive_int,
                   help="Monte Carlo draws of the check search (default tune.draws; the validation's: "
                        "tune.validation.draws)")
    common.add_identified_args(p)
    p.add_argument("--out", type=Path, help="write the gains and the cost breakdown (YAML)")
    common.add_progress_arg(p)
    common.add_params_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from pipeline.tune import tuned_file

    # what this command sets, under --set as every command's options: the rig's sensing, the
    # estimator tuned with the gains (tune.estimator), and the tuned configuration resting inside
    # the upright code (the paper's laws run as published)
    options = {**tune_options(common.compose(args, identified=False).params, args.mode),
               **{k: v for k, v in (("tune.draws", args.draws), ("tune.budget", args.budget)) if v is not None}}
    composed = common.compose(args, options)
    bar = tqdm(desc=f"tune {args.controller} ({args.mode})", unit="batch", file=sys.stderr,
               disable=common.bar_disable(args))

    def progress(phase: str, step: int, best: float) -> None:
        bar.update(1)
        bar.set_postfix(phase=phase, best=f"{best:.3g}")

    tuned_gains = tune_gains(composed, args.controller, args.mode, params_file=str(args.params), progress=progress)
    bar.close()
    if args.out:
        tuned_file.write(args.out, tuned_gains)
    params = composed.params
    summary, warning = describe(tuned_gains, recovery_s=params.sim.recovery_s, seed=params.tune.seed)
    print("\n".join(summary))
    if warning:
        print(warning, file=sys.stderr)
    return 0


def tune_options(params: Any, mode: str) -> dict[str, Any]:
    """What a tuning run sets over the parameters: the rig's sensing, the estimator tuned with the
    gains (``tune.estimator``), and rest inside the upright code in mode ``tuned`` only."""
    return {"sim.sensing": "adc", "control.estimator": params.tune.estimator,
            "control.rest.enabled": mode == "tuned"}


def tune_gains(composed: Any, controller: str, mode: str, *, params_file: str,
               progress: Any = None) -> TunedGains:
    """The tuning run ``rwp tune`` makes (and :func:`pipeline.api.tune`) on ``composed``'s parameters
    (:func:`tune_options` applied), as the file it writes: the search, the region of attraction,
    the paper's gains as configured and with raw differences (mode ``paper``)."""
    from pipeline.tune.identified_model import identified_model
    from pipeline.tune.robust import cost_breakdown, evaluate, make_draws
    from pipeline.tune.roa import region_of_attraction
    from pipeline.tune.search import candidate_row, tune, with_values

    params = composed.params
    tcfg = params.tune
    val = tcfg.validation
    if val.replicates < 2 or val.draws % val.replicates:
        raise UserError(f"tune.validation.draws = {val.draws}: must be a multiple of "
                        f"tune.validation.replicates = {val.replicates} (2 or more: the standard error)")
    # the uncertainty and provenance of the identification (its values are in `params` already,
    # from the fits compose_params read)
    fits = composed.identified or {}
    _, unc, model_info = identified_model(params, fits.get("friction"), fits.get("motor"),
                                          dataclasses.asdict(tcfg.prior))
    weights = tcfg.weights
    ranges = (tuple(tcfg.theta0_range_deg), tuple(tcfg.noise_counts_range))
    draws = make_draws(params, unc, tcfg.draws, tcfg.seed, *ranges)
    validation = make_draws(params, unc, val.draws, val.seed, *ranges, replicates=val.replicates)
    res = tune(params, controller, draws, validation, mode=mode, weights=weights,
               budget=tcfg.budget, popsize=tcfg.popsize, seed=tcfg.seed, validation_seed=val.seed,
               shortlist=val.shortlist, search_replicates=min(val.search_replicates, val.replicates),
               progress=progress)

    cpu0 = time.process_time()
    tuned = with_values(params, res.values)
    roa = region_of_attraction(tuned, candidate_row(params, controller, res.values))
    cost: dict[str, Any] = {"tuned": {**res.breakdown, "standard_error": res.pick_standard_error}}
    sims = {**res.simulations, "region_of_attraction": int(roa["starts"])}
    if mode == "paper":
        # the paper's rig as published: its gains with raw finite differences, on the same draws (mode
        # tuned never reads the paper's gains: its file does not change when they do)
        raw_fd = {"control.estimator": "fd", "control.fd_cutoff_hz": 0.0, "control.rest.enabled": False}
        raw = cost_breakdown(evaluate(candidate_row(params, controller, raw_fd)[None, :], validation), weights)
        cost["paper_gains_as_configured"] = res.baseline
        cost["paper_gains_raw_fd"] = {k: float(v[0]) for k, v in raw.items()}
        sims["region_of_attraction"] += validation.n
    cpu_s = {**res.cpu_s, "region_of_attraction": round(time.process_time() - cpu0, 2)}
    return _tuned_gains(controller, mode, params_file, composed, res, cost=cost, roa=roa, cpu_s=cpu_s, sims=sims,
                        draws={"validation": validation.info, "check": draws.info}, model_info=model_info)


def _tuned_gains(controller: str, mode: str, params_file: str, composed: Any, res: Any, *, cost: dict[str, Any],
                 roa: dict[str, Any],
                 cpu_s: dict[str, float], sims: dict[str, int], draws: dict[str, Any],
                 model_info: dict[str, Any]) -> TunedGains:
    """The tuning run's file: the search's answer (``res``), its costs, region of attraction, record
    of work, draws, weights and the provenance of the model it was tuned on."""
    from pipeline.tune.tuned_file import TunedGains

    params = composed.params
    return TunedGains(
        controller=controller, mode=mode, values=res.values,
        # what `--overrides FILE` applies: the tuned values and the estimator they were tuned with
        overrides={**res.values, "control.estimator": params.control.estimator,
                   "control.rest.enabled": params.control.rest.enabled},
        # the cost on the validation draws (tune.validation), and its Monte Carlo standard error
        cost=cost,
        # every tuned value's range over the validated candidates within one standard error of the
        # descent's minimum (best_cost; the walk to the pick may pass lower: search.settle)
        equally_good=res.equally_good, standard_error=res.standard_error, best_cost=res.best_cost,
        rule=res.rule, at_search_bound=_at_bound(res.values, res.equally_good, controller, params, mode),
        region_of_attraction=roa,
        search={**res.search, "settle": res.settle, "seconds": round(res.seconds, 2),
                "cpu_s": cpu_s, "simulations": sims},
        draws=draws,
        weights=dataclasses.asdict(params.tune.weights),
        provenance={"source": "simulation (virtual rig model)", "model": params.sim.model,
                    "sensing": params.sim.sensing, "estimator": params.control.estimator,
                    "allocation": params.control.allocation, "rate_hz": params.control.rate_hz,
                    "identified": model_info, "params_file": params_file,
                    "parameters": composed.provenance,
                    "design_model": params.to_dict(("plant", "friction", "motor"))})


def describe(tuned: TunedGains, *, recovery_s: float, seed: int) -> tuple[list[str], str | None]:
    """The words of a tuning run (its summary lines, and the one warning line or None), from its file."""
    cost = tuned.cost["tuned"]
    baseline = tuned.cost.get("paper_gains_as_configured")
    search, roa = tuned.search, tuned.region_of_attraction
    law = f"{tuned.controller} ({tuned.mode})"
    was = "" if not baseline else f"the paper's estimator {baseline['cost']:.3g} -> "
    lines = [f"{law}: cost {was}{cost['cost']:.3g} +- {cost['standard_error']:.2g} "
             f"(the descent's minimum {tuned.best_cost:.3g} +- {tuned.standard_error:.2g}), ITAE mean "
             f"{cost['itae_mean']:.3g}, tail {cost['itae_tail']:.3g}, RMS V {cost['rms_v_mean']:.3g}, fell "
             f"{cost['fell_fraction']:.0%}, ROA {roa['roa_deg']:g} deg, {search['seconds']:.1f} s, "
             f"{sum(search['cpu_s'].values()):.0f} s CPU; from {recovery_s:g} s: RMS V "
             f"{cost['rms_v_after_recovery']:.3g}, relay {cost['relay_switches_per_s']:.3g}/s, upright code "
             f"{cost['upright_code_frac']:.1%}"]
    flat = ", ".join(f"{k} {lo:.3g}-{hi:.3g}" for k, (lo, hi) in tuned.equally_good.items() if hi > lo * 1.1)
    if flat:
        lines.append(f"  equally good within {tuned.standard_error:.2g} of that minimum: {flat}")
    check = search["check"]
    warning = None
    if check["resolvably_better"]:
        warning = (f"rwp: warning: tune {law}: the check search (tune.seed = {seed}) found a cost lower by "
                   f"{-check['minus_settled_best']:.2g} +- {check['standard_error']:.2g} than the global "
                   f"search: settled again from it")
    return lines, warning


def _at_bound(values: dict[str, float], equally_good: dict[str, list[float]], law: str, params: Any,
              mode: str) -> list[str]:
    """The tuned values that sit at (one grid node of) their search bound: the cost is flat to there."""
    from pipeline.tune.search import space
    from pipeline.tune.settle import GRID_DECADES

    out = []
    for path, lo, hi in space(law, params.control.estimator, mode, params.sim.sensing):
        x = math.log10(values[path])
        if x - lo < GRID_DECADES or hi - x < GRID_DECADES:
            out.append(path)
    return out

