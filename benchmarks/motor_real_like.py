"""The motor fit on synthetic steps that mimic a real rig's: 7-12 V from rest, a ramp-like rise
(a 15 A current limit, little drag), a 4000-count encoder read at 100 Hz that saturates near
660 rad/s, and logs whose speed collapses mid-run at 11 and 12 V. Prints, per step and for the
steps together, the verdict, the model chosen, K and tau against the truth, and every warning.

Usage: python benchmarks/motor_real_like.py [--smoke]
(``--smoke``: the 7 V and 11 V steps alone and together: what the test tier runs).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.errors import UserError  # noqa: E402
from pipeline.identify.motor_fit import fit_motor  # noqa: E402
from pipeline.sim.synthetic_steps import MotorTruth, synth_motor_step  # noqa: E402
from pipeline.identify.fit_recordings import from_frame  # noqa: E402
from pipeline.model.params import Params  # noqa: E402

TRUTH = MotorTruth.from_K_tau(72.4, 0.5, Kt=0.012, i_max=15.0)
COLLAPSE = {11.0: 4.0, 12.0: 3.5}          # t [s] where the logged speed starts to collapse


def step(volts: float):
    frame, meta = synth_motor_step(TRUTH, volts=volts, duration_s=8.0, rate_hz=100.0, sensor="encoder",
                                   counts_per_rev=4000, saturate_rad_s=660.0, noise_rad_s=0.5,
                                   collapse_at_s=COLLAPSE.get(volts), collapse_to=0.2, seed=int(volts))
    return from_frame(frame, meta, f"real_like_{volts:g}V.csv")


def show(label: str, recs) -> None:
    try:
        out = fit_motor(recs, Params(), 2)
    except UserError as exc:
        print(f"{label}: REFUSED (exit 2): {exc}")
        return
    print(f"{label}: {out['verdict']}, model {out['model']}, K = {out['K']:.4g} +- {out['K_stderr']:.2g} "
          f"(truth {TRUTH.K:.4g}), tau = {out['tau']:.3g} +- {out['tau_stderr']:.2g} s (truth {TRUTH.tau:.3g})")
    for w in out["warnings"]:
        print(f"    - {w}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="two steps (one collapsing), alone and together")
    args = ap.parse_args(argv)
    volts = (7.0, 11.0) if args.smoke else (7.0, 8.0, 10.0, 11.0, 12.0)
    recs = {v: step(v) for v in volts}
    for v, r in recs.items():
        show(f"{v:g} V alone", [r])
    if not args.smoke:
        show("7 + 8 V", [recs[7.0], recs[8.0]])
    show(f"all {len(recs)}", list(recs.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
