"""Recovered against true values for every known-truth case of the identification tests.

The same recordings as ``tests/identify/test_friction.py`` and
``tests/identify/test_motor_fit.py`` (``tests/identify/cases.py``), printed as one
JSON line per case.

Usage: python benchmarks/identify_known_truth.py [--smoke]
(``--smoke``: the first quantised friction case and wheel 2's motor case: what the test tier runs;
the noise-free friction cases take 20 s of CPU each).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.identify.friction import fit_friction  # noqa: E402
from pipeline.identify.motor_fit import fit_motor  # noqa: E402
from tests.identify import cases  # noqa: E402
from tests.identify.test_friction import CASES  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="one friction and one motor case")
    args = ap.parse_args(argv)
    friction_cases = [c for c in CASES if c[1]][:1] if args.smoke else CASES
    for wheels, quantised, turns, noise, tol in friction_cases:
        recs = cases.drops(wheels, quantised=quantised, pot_turns=turns, noise_counts=noise, seed=1)
        out = fit_friction(recs, cases.fit_params())
        truth = {"Cv": cases.TRUTH_CV, "Cc": cases.TRUTH_CC, "I": cases.truth_inertia(wheels)}
        print(json.dumps({
            "case": f"friction, wheels {wheels}, " + (f"{turns:g}-turn pot, {noise:g} counts noise"
                                                      if quantised else "clean"),
            **{k: {"recovered": out[k], "stderr": out[f"{k}_stderr"], "truth": v,
                   "rel_err": out[k] / v - 1} for k, v in truth.items()},
            "wheels_supported": out["wheels"], "tolerance_rel": tol}))
    for wheel in ((2,) if args.smoke else (1, 2)):
        recs, truth = cases.steps(wheel)
        out = fit_motor(recs, cases.motor_truth_params(), wheel)
        print(json.dumps({
            "case": f"motor, wheel {wheel}, 2 steps, 2 rad/s noise",
            **{k: {"recovered": out[k], "stderr": out.get(f"{k}_stderr"), "truth": truth[k],
                   "rel_err": out[k] / truth[k] - 1} for k in ("K", "tau", "dead_time", "Ra", "b")},
            "Ra_note": "Ra from Kt = Kv(rated) = 0.006296, truth Kt = 0.0063"}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
