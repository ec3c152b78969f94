"""Benchmark: fitting three 30-s drop tests sampled at 500 Hz (target 5 s).

Recordings: the hidden truth in params.yaml's virtual_rig.truth (friction) and synth's drops (3-turn pot on 10 bits,
0.3 counts of noise), simulated in-process and fitted by the same function
``rwp fit friction`` calls. Numba compilation is excluded (one warm-up fit on
a short drop first); the figure is the best of three timed fits.

Usage: PYTHONPATH=. python benchmarks/bench_identify.py [--params params.yaml]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time

from pipeline.identify.config import load_identify, load_synth
from pipeline.identify.friction import fit_friction
from pipeline.identify.recording import from_frame
from pipeline.sim.synthetic import synth_drop
from pipeline.model.params import params_from_dict, read_yaml


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--params", default="params.yaml")
    args = ap.parse_args()
    raw = read_yaml(args.params)
    params, vr, settings = params_from_dict(raw), load_synth(raw), load_identify(raw).friction
    hidden = params.truth().friction           # virtual_rig.truth: the one hidden truth
    truth = params.replace(friction=dataclasses.replace(params.friction, Cv=hidden.Cv, Cc=hidden.Cc),
                           sensor=dataclasses.replace(params.sensor, pot_turns=vr.drops.pot_turns,
                                                      noise_counts=vr.drops.noise_counts))
    truth = truth.replace(motor=dataclasses.replace(truth.motor, b=0.0))
    recs = []
    for i, th0 in enumerate((90.0, 75.0, 105.0)):
        frame, meta = synth_drop(truth, theta0_deg=th0, duration_s=30.0, rate_hz=500.0,
                                 t_release_s=0.5 + 0.0137 * i, offset_rad=math.radians(0.4), seed=i)
        recs.append(from_frame(frame, meta, f"bench_drop_{i + 1}.csv"))
    fit_friction(recs[:1], params, settings)   # warm-up (numba cache load)
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        out = fit_friction(recs, params, settings)
        times.append(time.perf_counter() - t0)
    print(json.dumps({
        "fit_three_30s_drops_s": round(min(times), 3), "target_s": 5,
        "all_runs_s": [round(t, 3) for t in times], "samples": sum(r.n for r in recs),
        "samples_used": out["n_samples"],
        "recovered": {"Cv": out["Cv"], "Cc": out["Cc"], "I": out["I"]},
        "truth": {"Cv": hidden.Cv, "Cc": hidden.Cc, "I": params.plant.I_arm},
    }))


if __name__ == "__main__":
    main()
