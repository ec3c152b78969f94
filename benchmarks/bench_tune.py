"""Tuning's CPU: the six tunes of ``dvc.yaml`` (three laws, modes tuned and paper), by phase.

Run: ``python benchmarks/bench_tune.py`` (after ``dvc repro``, so the identified model and the
tuned estimator noise exist; without them the params.yaml prior is used). Prints JSON with each
tune's CPU time (user + sys of this process, all threads) split into its phases (the global
search on the validation draws' first replicates, the settling on the validation draws, the check
search, the baselines), the trajectories each simulated, the answer's validation cost and
standard error, the total, and the target: at most the 296 s of CPU the six tunes of the search
this replaced took here (main at d701218, ``/usr/bin/time``, a loaded 2-core machine).
``--smoke``: the three laws in mode tuned on 4 draws and two validation draws per replicate, one generation of a
population of 2 per dimension, no target judged (what the test tier runs).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipeline.stages.common import compose_params  # noqa: E402

TARGET_CPU_S = 296.0


def main(argv: list[str] | None = None) -> int:
    import dataclasses

    from pipeline.tune.identified_model import identified_model
    from pipeline.tune.robust import make_draws
    from pipeline.tune.search import tune

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="3 tunes on 4 draws, one small generation, no target judged")
    args = ap.parse_args(argv)
    modes = ("tuned",) if args.smoke else ("tuned", "paper")
    proc = ROOT / "data/processed"
    fr, mo, est = proc / "friction.json", proc / "motor.json", proc / "estimator.json"
    out: dict = {"tunes": {}}
    total = 0.0
    for law in ("pd", "smc", "pid"):
        for mode in modes:
            c0 = compose_params(ROOT / "params.yaml")
            opts = {"sim.sensing": "adc", "control.estimator": c0.params.tune.estimator,
                    "control.rest.enabled": mode == "tuned"}
            composed = compose_params(ROOT / "params.yaml", fr if fr.exists() else None,
                                      mo if mo.exists() else None, [est] if est.exists() else [], options=opts)
            params, t = composed.params, composed.params.tune
            fits = composed.identified or {}
            _, unc, _ = identified_model(params, fits.get("friction"), fits.get("motor"),
                                         dataclasses.asdict(t.prior))
            ranges = (tuple(t.theta0_range_deg), tuple(t.noise_counts_range))
            if not out["tunes"]:      # warm-up: compile or load numba's cache outside the timing
                d = make_draws(params, unc, 4, 0, *ranges, replicates=2)
                tune(params, law, d, d, mode=mode, weights=t.weights, budget=1, popsize=2, shortlist=1)
            if args.smoke:   # two validation draws per replicate (make_draws splits them evenly)
                n, n_val, budget, popsize = 4, 2 * t.validation.replicates, 1, 2
            else:
                n, n_val, budget, popsize = t.draws, t.validation.draws, t.budget, t.popsize
            cpu0 = time.process_time()
            draws = make_draws(params, unc, n, t.seed, *ranges)
            val = make_draws(params, unc, n_val, t.validation.seed, *ranges, replicates=t.validation.replicates)
            res = tune(params, law, draws, val, mode=mode, weights=t.weights, budget=budget,
                       popsize=popsize, seed=t.seed, validation_seed=t.validation.seed,
                       shortlist=1 if args.smoke else t.validation.shortlist,
                       search_replicates=t.validation.search_replicates)
            cpu = time.process_time() - cpu0
            total += cpu
            out["tunes"][f"{law}_{mode}"] = {"cpu_s": round(cpu, 1), "by_phase_cpu_s": res.cpu_s,
                                             "simulations": res.simulations,
                                             "cost": round(res.breakdown["cost"], 2),
                                             "standard_error": round(res.pick_standard_error, 2),
                                             "values": {k: float(f"{v:.4g}") for k, v in res.values.items()}}
    out.update({"total_cpu_s": round(total, 1), "target_cpu_s": TARGET_CPU_S, "smoke": args.smoke,
                "pass": None if args.smoke else total <= TARGET_CPU_S})
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
