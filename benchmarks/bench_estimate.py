"""Benchmark: causal filter + RTS smoother over 60 000 samples (target: at most 3 s).

Prints JSON with the time of the compiled recursions (after a warm-up call that
compiles them) for both models, and, for reference, filterpy's step-by-step
loop timed on 2 000 samples and scaled to 60 000.

Run: ``python benchmarks/bench_estimate.py [--smoke]`` (``--smoke``: 2 000 samples, filterpy on
200, no target judged: what the test tier runs).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from filterpy.kalman import KalmanFilter

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.estimate import kalman, models  # noqa: E402
from pipeline.model.params import Params  # noqa: E402

N_SAMPLES = 60_000
TARGET_S = 3.0


def recording(n: int, ts: float, q: float, seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """A smooth seeded random swing, quantised to the ADC step ``q``, with its acceleration."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * ts
    f = rng.uniform(0.1, 1.5, 5)
    a = rng.uniform(0.05, 0.5, 5)
    ph = rng.uniform(0, 2 * np.pi, 5)
    theta = (a[:, None] * np.sin(2 * np.pi * f[:, None] * t + ph[:, None])).sum(0)
    thdd = (-a[:, None] * (2 * np.pi * f[:, None]) ** 2 * np.sin(2 * np.pi * f[:, None] * t + ph[:, None])).sum(0)
    return np.floor(theta / q + 0.5) * q, thdd


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="2 000 samples, no target judged")
    args = ap.parse_args(argv)
    n_samples, n_ref = (2000, 200) if args.smoke else (N_SAMPLES, 2000)
    params = Params()
    ts = 1.0 / params.control.rate_hz
    z, w = recording(n_samples, ts, params.sensor.rad_per_count)
    out = {"n_samples": n_samples, "target_s": TARGET_S, "target_samples": N_SAMPLES}
    for kind in ("kinematic", "model"):
        m = models.from_params(params, kind)
        wk = w if kind == "model" else None
        kalman.rts_smoother(m, z[:100], w=None if wk is None else wk[:100])  # compile / load cache
        t0 = time.perf_counter()
        kalman.rts_smoother(m, z, w=wk)
        out[f"{kind}_filter_smoother_s"] = time.perf_counter() - t0
    m = models.from_params(params, "kinematic")
    kf = KalmanFilter(dim_x=3, dim_z=1)
    kf.F, kf.Q, kf.R, kf.H = m.F, m.Q, np.array([[m.R]]), np.array([[1.0, 0.0, 0.0]])
    kf.x = np.array([z[0], 0.0, 0.0])
    t0 = time.perf_counter()
    for k in range(n_ref):
        kf.predict()
        kf.update(z[k])
    out["filterpy_step_loop_us_per_step"] = (time.perf_counter() - t0) / n_ref * 1e6
    out["filterpy_filter_only_60k_s_extrapolated"] = out["filterpy_step_loop_us_per_step"] * N_SAMPLES * 1e-6
    out["worst_s"] = max(out["kinematic_filter_smoother_s"], out["model_filter_smoother_s"])
    out["smoke"] = args.smoke
    out["ok"] = None if args.smoke else out["worst_s"] <= TARGET_S
    json.dump(out, sys.stdout, indent=2)
    print()
    return 0 if out["ok"] is not False else 1


if __name__ == "__main__":
    sys.exit(main())
