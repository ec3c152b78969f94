"""Simulator speed: one 10-s closed-loop SMC trajectory, and a batch of 1000.

Run: ``python benchmarks/bench_sim.py`` (prints JSON with the figures and the targets).
Targets on a 2-core machine: one trajectory <= 20 ms; a batch of
1000 <= 3 s.
"""

from __future__ import annotations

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
from pipeline.sim.runner import run_vector, simulate, simulate_batch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    params = load_params(ROOT / "params.yaml")
    simulate(params, "smc")  # warm-up: compile or load the cache
    single = []
    for _ in range(20):
        t0 = time.perf_counter()
        simulate(params, "smc")
        single.append(time.perf_counter() - t0)
    n = 1000
    rng = np.random.default_rng(0)
    P = np.stack([plant_vector(params)] * n)
    C = np.stack([control_vector(params, "smc")] * n)
    S = np.stack([run_vector(params, math.radians(th)) for th in rng.uniform(2, 10, n)])
    simulate_batch(P[:4], C[:4], S[:4])  # warm-up
    batch = []
    for _ in range(3):
        t0 = time.perf_counter()
        simulate_batch(P, C, S)
        batch.append(time.perf_counter() - t0)
    out = {
        "single_trajectory_ms": round(1e3 * statistics.median(single), 3),
        "single_trajectory_target_ms": 20.0,
        "batch_1000_s": round(min(batch), 3),
        "batch_1000_target_s": 3.0,
        "batch_per_trajectory_ms": round(1e3 * min(batch) / n, 3),
        "trajectory": "10 s SMC, lagrange, ideal sensing, dt 1 ms, 500 Hz controller, recorded",
    }
    out["pass"] = (out["single_trajectory_ms"] <= 20.0 and out["batch_1000_s"] <= 3.0)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
