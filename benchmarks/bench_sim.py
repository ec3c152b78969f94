"""Simulator speed: one 10-s closed-loop SMC trajectory, and a batch of 1000.

Run: ``python benchmarks/bench_sim.py [--smoke]`` (prints JSON with the figures and the targets;
``--smoke``: 1-s runs, a batch of 16, no target judged: what the test tier runs).
Targets on a 2-core machine: one trajectory <= 20 ms; a batch of
1000 <= 3 s. ``benchmarks/bench_sim_vs_c.py`` sets both against the same loop in C.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.control.controller import control_vector  # noqa: E402
from pipeline.model.params import load_params  # noqa: E402
from pipeline.model.plant import plant_vector  # noqa: E402
from pipeline.sim import core  # noqa: E402
from pipeline.sim.runner import run_vector, simulate, simulate_batch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SINGLE_TARGET_MS, BATCH_TARGET_S = 20.0, 3.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="1-s runs, a batch of 16, no target judged")
    args = ap.parse_args(argv)
    params = load_params(ROOT / "params.yaml")
    n, repeats_single, repeats_batch = (16, 3, 1) if args.smoke else (1000, 20, 3)
    if args.smoke:
        params = params.replace(sim=dataclasses.replace(params.sim, duration=1.0))
    simulate(params, "smc")  # warm-up: compile or load the cache
    single = []
    for _ in range(repeats_single):
        t0 = time.perf_counter()
        simulate(params, "smc")
        single.append(time.perf_counter() - t0)
    rng = np.random.default_rng(0)
    P = np.stack([plant_vector(params)] * n)
    C = np.stack([control_vector(params, "smc")] * n)
    S = np.stack([run_vector(params, math.radians(th)) for th in rng.uniform(2, 10, n)])
    simulate_batch(P[:4], C[:4], S[:4])  # warm-up
    batch = []
    for _ in range(repeats_batch):
        t0 = time.perf_counter()
        M = simulate_batch(P, C, S)
        batch.append(time.perf_counter() - t0)
    out = {
        "single_trajectory_ms": round(1e3 * statistics.median(single), 3),
        "single_trajectory_target_ms": SINGLE_TARGET_MS,
        "batch": n,
        "batch_s": round(min(batch), 3),
        "batch_1000_target_s": BATCH_TARGET_S,
        "batch_per_trajectory_ms": round(1e3 * min(batch) / n, 3),
        "batch_fell": int((M[:, core.FELL] > 0).sum()),
        "trajectory": f"{params.sim.duration:g} s SMC, lagrange, ideal sensing, dt 1 ms, 500 Hz controller, "
                      "recorded",
        "smoke": args.smoke,
    }
    out["pass"] = None if args.smoke else (out["single_trajectory_ms"] <= SINGLE_TARGET_MS
                                           and out["batch_s"] <= BATCH_TARGET_S)
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
