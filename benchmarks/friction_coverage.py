"""Benchmark: do the friction fit's standard errors cover the truth, and does a misfit show?

A known-truth suite of free swings simulated by the project's plant, the shapes
real rigs give: correlated sensor noise (first-order, 20 ms), logs truncated
while still swinging, logs that start mid-swing or hand-held, quadratic drag,
a 4000-count encoder and a 10-bit 3-turn potentiometer. Each recording is fitted
alone, twice:

- with the right model (``vcq`` where the truth has drag, ``vc`` where not):
  the share of true values (``Cv``, ``Cc``, ``I``, and ``Cq``) inside 2 stderr
  (below the one-sided limit for a term the fit puts on its bound 0), target >= 90%;
- with the wrong model (``vc`` on drag data): the share flagged ``misfit``,
  target >= 90%;

and ``auto``'s choice is counted too (the share that picks the truth's model).

Usage: python benchmarks/friction_coverage.py [--seeds 6] [--smoke]
Prints one JSON line: the figures and their targets. ``--smoke``: one seed of a drag case (all three
fits), no target judged (what the test tier runs).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.errors import UserError  # noqa: E402
from pipeline.identify.friction import fit_friction  # noqa: E402
from pipeline.identify.fit_recordings import from_frame  # noqa: E402
from pipeline.sim.synthetic import synth_drop  # noqa: E402
from pipeline.model.params import Friction, Params, Plant, Sensor  # noqa: E402

PLANT = Plant(m1=0.23, mp=0.18)          # not the paper's masses: G/I = 9.3 s^-2
CV, CC, CQ = 0.0045, 0.0070, 0.0012

# name: (sensor, Cq, synth_drop keywords)
SUITE = {
    "encoder-truncated-drag": ("encoder", CQ, dict(duration_s=12.0, theta0_deg=80.0)),
    "encoder-midswing-drag": ("encoder", CQ, dict(duration_s=14.0, theta0_deg=70.0, start_s=1.7)),
    "pot-handheld-drag": ("pot", CQ, dict(duration_s=14.0, theta0_deg=85.0, hand_s=0.5)),
    "pot-full-decay-vc": ("pot", 0.0, dict(duration_s=25.0, theta0_deg=95.0)),
    "encoder-truncated-vc": ("encoder", 0.0, dict(duration_s=12.0, theta0_deg=100.0)),
}


def recording(name: str, seed: int):
    sensor, cq, kw = SUITE[name]
    rng = np.random.default_rng(seed)
    truth = Params().replace(plant=PLANT, friction=Friction(Cv=CV, Cc=CC, Cq=cq),
                             sensor=Sensor(pot_turns=3.0, noise_counts=0.0))
    kw = dict(kw)
    kw["theta0_deg"] += rng.uniform(-8, 8)
    frame, meta = synth_drop(truth, rate_hz=500.0, t_release_s=rng.uniform(0.2, 0.5),
                             offset_rad=rng.uniform(-0.01, 0.01), noise_counts=0.5, noise_corr_s=0.02,
                             counts_per_rev=4000 if sensor == "encoder" else None, seed=seed, **kw)
    return from_frame(frame, meta, f"{name}_{seed}.csv"), {"Cv": CV, "Cc": CC, "Cq": cq,
                                                            "I": PLANT.I_arm}


SMOKE_CASE = "encoder-truncated-drag"   # all three fits: right model, wrong model, auto


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=6, help="recordings per suite case")
    ap.add_argument("--smoke", action="store_true", help=f"one seed of {SMOKE_CASE}, no target judged")
    args = ap.parse_args(argv)
    suite = [SMOKE_CASE] if args.smoke else list(SUITE)
    seeds = 1 if args.smoke else args.seeds
    told = Params().replace(plant=PLANT)
    hits = total = 0
    wrong_misfit = wrong_total = 0
    auto_right = auto_total = 0
    refused = []
    per_case: dict[str, dict[str, int]] = {}
    t0 = time.perf_counter()
    jobs = [(name, 100 * list(SUITE).index(name) + i) for name in suite for i in range(seeds)]
    for name, seed in tqdm(jobs, desc="coverage suite", unit="fit"):
        rec, truth = recording(name, seed)
        right = "vcq" if truth["Cq"] > 0 else "vc"
        case = per_case.setdefault(name, {"hits": 0, "values": 0})
        try:
            out = fit_friction([rec], told, model=right)
            keys = ("Cv", "Cc", "I") + (("Cq",) if right == "vcq" else ())
            for key in keys:
                if key in out["at_bounds"]:     # on its bound 0: the one-sided limit (the bound holds it above)
                    ok = truth[key] <= out[f"{key}_upper"]
                else:
                    ok = abs(out[key] - truth[key]) <= 2 * out[f"{key}_stderr"]
                hits += ok
                case["hits"] += ok
            total += len(keys)
            case["values"] += len(keys)
            if right == "vcq":
                wrong = fit_friction([rec], told, model="vc")
                wrong_total += 1
                wrong_misfit += wrong["verdict"] == "misfit"
            auto = fit_friction([rec], told, model="auto")
            auto_total += 1
            auto_right += auto["model"] == right
        except UserError as exc:
            refused.append(f"{rec.path}: {exc}")
    coverage = hits / total if total else math.nan
    flagged = wrong_misfit / wrong_total if wrong_total else math.nan
    print(json.dumps({
        "coverage_2se_right_model": round(coverage, 3), "coverage_target": 0.90,
        "values": total,
        "misfit_flagged_wrong_model": round(flagged, 3), "misfit_target": 0.90, "wrong_fits": wrong_total,
        "auto_picks_truth_model": round(auto_right / auto_total, 3) if auto_total else None,
        "per_case_coverage": {k: round(v["hits"] / v["values"], 3) if v["values"] else None
                              for k, v in per_case.items()},
        "refused": refused, "seconds": round(time.perf_counter() - t0, 1), "smoke": args.smoke,
        "pass": None if args.smoke else bool(coverage >= 0.90 and flagged >= 0.90 and not refused),
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
