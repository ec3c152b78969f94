"""Benchmark: fitting three 30-s drop tests sampled at 500 Hz (target 5 s).

Recordings: the hidden truth in params.yaml's virtual_rig.truth (friction) and synth's drops (3-turn pot on 10 bits,
0.3 counts of noise), simulated in-process and fitted by the same function
``rwp fit friction`` calls. Numba compilation is excluded (one warm-up fit on
a short drop first); the figure is the best of three timed fits.

Usage: python benchmarks/bench_identify.py [--params params.yaml] [--smoke]
(``--smoke``: one drop, one fit, no warm-up: what the test tier runs, no target judged).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.identify.config import load_identify, load_synth  # noqa: E402
from pipeline.identify.friction import fit_friction  # noqa: E402
from pipeline.identify.fit_recordings import from_frame  # noqa: E402
from pipeline.sim.synthetic import synth_drop  # noqa: E402
from pipeline.model.params import params_from_dict, read_yaml  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 5.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default=str(ROOT / "params.yaml"))
    ap.add_argument("--smoke", action="store_true", help="one drop, one fit, no target judged")
    args = ap.parse_args(argv)
    starts_deg, repeats = ((90.0,), 1) if args.smoke else ((90.0, 75.0, 105.0), 3)
    raw = read_yaml(args.params)
    params, synth, settings = params_from_dict(raw), load_synth(raw), load_identify(raw).friction
    hidden = params.truth().friction           # virtual_rig.truth: the one hidden truth
    truth = params.replace(friction=dataclasses.replace(params.friction, Cv=hidden.Cv, Cc=hidden.Cc),
                           sensor=dataclasses.replace(params.sensor, pot_turns=synth.drops.pot_turns,
                                                      noise_counts=synth.drops.noise_counts))
    truth = truth.replace(motor=dataclasses.replace(truth.motor, b=0.0))
    recs = []
    for i, th0 in enumerate(starts_deg):
        frame, meta = synth_drop(truth, theta0_deg=th0, duration_s=30.0, rate_hz=500.0,
                                 t_release_s=0.5 + 0.0137 * i, offset_rad=math.radians(0.4), seed=i)
        recs.append(from_frame(frame, meta, f"bench_drop_{i + 1}.csv"))
    if not args.smoke:
        fit_friction(recs[:1], params, settings)   # warm-up (numba cache load)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fit_friction(recs, params, settings)
        times.append(time.perf_counter() - t0)
    best = min(times)
    print(json.dumps({
        "drops": len(recs), "fit_s": round(best, 3), "target_s": TARGET_S, "target_drops": 3,
        "all_runs_s": [round(t, 3) for t in times], "samples": sum(r.n for r in recs),
        "samples_used": out["n_samples"], "verdict": out["verdict"],
        "recovered": {"Cv": out["Cv"], "Cc": out["Cc"], "I": out["I"]},
        # the drops are synthesised from the hidden friction on the nominal plant (truth above)
        "truth": {"Cv": hidden.Cv, "Cc": hidden.Cc, "I": truth.plant.I_arm},
        "smoke": args.smoke, "pass": None if args.smoke else best <= TARGET_S,
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
