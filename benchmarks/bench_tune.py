"""Tuning speed: all three laws, robust cost over 64 Monte Carlo draws.

Run: ``python benchmarks/bench_tune.py`` (after ``dvc repro``, so the identified model and
the tuned estimator noise exist; without them the params.yaml prior is used). Prints JSON
with the wall time of tuning PD, SMC and PID in ``tuned`` mode with the ``tune`` section of
params.yaml, each law's robust-ITAE change against the paper's gains and its RMS voltage,
and the target (at most 120 s on this 2-core machine). ``--smoke``: 4 draws, one generation of a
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


TARGET_S = 120.0


def main(argv: list[str] | None = None) -> int:
    import dataclasses

    from pipeline.model.identified import read_fit
    from pipeline.tune.identified import identified_model
    from pipeline.tune.robust import Weights, make_draws
    from pipeline.tune.search import tune

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="4 draws, one small generation, no target judged")
    args = ap.parse_args(argv)
    est = ROOT / "data/processed/estimator.json"
    composed = compose_params(ROOT / "params.yaml", override_files=[est] if est.exists() else [])
    base = composed.params
    tcfg = base.to_file_dict()["tune"]
    fr, mo = ROOT / "data/processed/friction.json", ROOT / "data/processed/motor.json"
    params, unc, _ = identified_model(base, read_fit(fr) if fr.exists() else None,
                                      read_fit(mo) if mo.exists() else None, tcfg.get("prior", {}))
    params = params.replace(sim=dataclasses.replace(params.sim, sensing="adc"),
                            control=dataclasses.replace(params.control, estimator=tcfg["estimator"]))
    if args.smoke:
        tcfg.update(draws=4, budget=1, popsize=2)
    draws = make_draws(params, unc, int(tcfg["draws"]), int(tcfg["seed"]), tuple(tcfg["theta0_range_deg"]),
                       tuple(tcfg.get("noise_counts_range", (0.0, 0.0))))
    # warm-up: compile or load the cache outside the timing
    tune(params, "pd", draws, budget=1, popsize=2, seed=0)
    out = {"draws": draws.n, "budget": tcfg["budget"], "popsize": tcfg["popsize"], "laws": {}}
    t0 = time.perf_counter()
    for law in ("pd", "smc", "pid"):
        res = tune(params, law, draws, weights=Weights(**tcfg["weights"]), budget=int(tcfg["budget"]),
                   popsize=int(tcfg["popsize"]), seed=int(tcfg["seed"]))
        b, p = res.breakdown, res.baseline
        out["laws"][law] = {"seconds": round(res.seconds, 2), "evaluations": res.n_evaluations,
                            "robust_itae_change": round(b["robust_itae"] / p["robust_itae"] - 1, 3),
                            "rms_v": [round(p["rms_v_mean"], 3), round(b["rms_v_mean"], 3)],
                            "fell_fraction": b["fell_fraction"]}
    total = time.perf_counter() - t0
    out.update({"total_s": round(total, 1), "target_s": TARGET_S, "smoke": args.smoke,
                "pass": None if args.smoke else total <= TARGET_S})
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
