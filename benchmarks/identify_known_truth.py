"""Recovered against true values for every known-truth case of the identification tests.

The same recordings as ``tests/test_identify_friction.py`` and
``tests/test_identify_motor.py`` (``tests/identify_cases.py``), printed as one
JSON line per case.

Usage: PYTHONPATH=. python benchmarks/identify_known_truth.py
"""

from __future__ import annotations

import json

from pipeline.identify.friction import fit_friction
from pipeline.identify.motor_fit import fit_motor
from tests import identify_cases as cases
from tests.test_identify_friction import CASES


def main() -> None:
    for wheels, quantised, turns, noise, tol in CASES:
        recs = cases.drops(wheels, quantised=quantised, pot_turns=turns, noise_counts=noise, seed=1)
        out = fit_friction(recs, cases.fit_params())
        truth = {"Cv": cases.TRUTH_CV, "Cc": cases.TRUTH_CC, "I": cases.truth_inertia(wheels)}
        print(json.dumps({
            "case": f"friction, wheels {wheels}, " + (f"{turns:g}-turn pot, {noise:g} counts noise"
                                                      if quantised else "clean"),
            **{k: {"recovered": out[k], "stderr": out[f"{k}_stderr"], "truth": v,
                   "rel_err": out[k] / v - 1} for k, v in truth.items()},
            "wheels_supported": out["wheels"], "tolerance_rel": tol}))
    for wheel in (1, 2):
        recs, truth = cases.steps(wheel)
        out = fit_motor(recs, cases.motor_truth_params(), wheel)
        print(json.dumps({
            "case": f"motor, wheel {wheel}, 2 steps, 2 rad/s noise",
            **{k: {"recovered": out[k], "stderr": out.get(f"{k}_stderr"), "truth": truth[k],
                   "rel_err": out[k] / truth[k] - 1} for k in ("K", "tau", "dead_time", "Ra", "b")},
            "Ra_note": "Ra from Kt = Kv(rated) = 0.006296, truth Kt = 0.0063"}))


if __name__ == "__main__":
    main()
