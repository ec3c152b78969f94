"""Coverage of the motor fit's standard errors, and its misfit verdicts, on a known-truth suite.

Right-model cases (the truth is the first-order motor the fit assumes; the
sensor and the log misbehave): white noise, AR(1)-correlated noise, a pulse
tachometer, two voltages, a saturating sensor, a log whose speed collapses.
Target: at least 90% of true K and tau within 2 standard errors, per case
and overall.

Wrong-model cases (the truth has what the first-order model lacks): an
electrical time constant, a current limit, Coulomb torque (a dead zone) across
voltages. Target: the misfit verdict with the right warning in at least 90%
of runs.

Usage: python benchmarks/coverage_motor.py [--runs N] [--smoke]
(``--smoke``: one seed of one right-model and one wrong-model case, no target judged: what the
test tier runs).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.errors import UserError  # noqa: E402
from pipeline.identify.motor_fit import fit_motor  # noqa: E402
from pipeline.sim.synthetic_steps import MotorTruth, synth_motor_step  # noqa: E402
from pipeline.identify.fit_recordings import from_frame  # noqa: E402
from pipeline.model.params import Params  # noqa: E402

BASE = MotorTruth(Ra=1.2, b=6.0e-5)
RIGHT = {
    "white noise": dict(volts=(9.0,), noise_rad_s=1.0),
    "AR(1) noise, 0.5 s": dict(volts=(9.0,), noise_rad_s=0.3, ar_noise_rad_s=2.0, ar_time_s=0.5),
    "pulse tachometer 16/rev, 500 Hz": dict(volts=(6.0,), sensor="tach", rate_hz=500.0, duration_s=30.0),
    "two voltages, AR(1) noise": dict(volts=(6.0, 9.0), noise_rad_s=0.3, ar_noise_rad_s=1.5, ar_time_s=0.3),
    "saturating sensor": dict(volts=(9.0,), noise_rad_s=1.0, saturate_rad_s=420.0),
    "corrupt log (collapse)": dict(volts=(9.0,), noise_rad_s=1.0, collapse_at_s=28.0),
}
WRONG = {
    "electrical lag tau_e = 0.5 s": (MotorTruth(Ra=1.2, b=6.0e-5, La=0.6), dict(volts=(9.0,), noise_rad_s=1.0),
                                     "electrical"),
    "current limit 15 A": (MotorTruth.from_K_tau(72.4, 0.5, Kt=0.012, i_max=15.0),
                           dict(volts=(7.0,), noise_rad_s=1.0, duration_s=8.0), "current limit"),
    "dead zone Tc = 4 mN m": (MotorTruth(Ra=1.2, b=6.0e-5, Tc=0.004),
                              dict(volts=(4.0, 8.0, 12.0), noise_rad_s=1.0), "K depends on the voltage"),
}


def _recs(truth: MotorTruth, spec: dict, seed: int):
    spec = dict(spec)
    volts = spec.pop("volts")
    spec.setdefault("rate_hz", 25.0)
    spec.setdefault("duration_s", 40.0)
    rng = np.random.default_rng(seed)
    out = []
    for i, v in enumerate(volts):
        frame, meta = synth_motor_step(truth, volts=v, seed=seed * 10 + i,
                                       dead_time_s=float(rng.uniform(0, 0.05)), **spec)
        out.append(from_frame(frame, meta, f"bench_{seed}_{v:g}V.csv"))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20, help="seeds per case (default 20)")
    ap.add_argument("--smoke", action="store_true", help="one seed of one case of each kind")
    args = ap.parse_args(argv)
    n = 1 if args.smoke else args.runs
    right = dict(list(RIGHT.items())[:1]) if args.smoke else RIGHT
    wrong = dict(list(WRONG.items())[:1]) if args.smoke else WRONG
    params = Params()
    t0 = time.perf_counter()
    hits = total = 0
    print(f"right model: |estimate - truth| < 2 stderr (target >= 90%), {n} seeds per case")
    for name, spec in right.items():
        h = {"K": 0, "tau": 0}
        misfits = refused = 0
        for seed in range(n):
            try:
                out = fit_motor(_recs(BASE, spec, seed), params, 2)
            except UserError:
                refused += 1
                continue
            misfits += out["verdict"] == "misfit"
            for key, truth in (("K", BASE.K), ("tau", BASE.tau)):
                h[key] += abs(out[key] - truth) < 2 * out[f"{key}_stderr"]
        fitted = n - refused
        hits += h["K"] + h["tau"]
        total += 2 * fitted
        print(f"  {name:34s} K {h['K']}/{fitted}  tau {h['tau']}/{fitted}  misfit verdicts {misfits}"
              f"  refused {refused}")
    print(f"  overall coverage {hits}/{total} = {hits / max(total, 1):.1%} (target >= 90%)")
    print("wrong model: misfit verdict with the warning naming the cause (target >= 90%)")
    for name, (truth, spec, key) in wrong.items():
        flagged = 0
        for seed in range(n):
            out = fit_motor(_recs(truth, spec, seed), params, 2)
            flagged += out["verdict"] == "misfit" and any(key in w for w in out["warnings"])
        print(f"  {name:34s} flagged {flagged}/{n} = {flagged / n:.0%}")
    print(f"time {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
