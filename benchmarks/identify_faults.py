"""The fits' verdicts on every fault a real rig's log has, and on other labs' real recordings; fit times.

Synthetic (always): the friction fit on a 25-s encoder decay from 110 deg (the identify
tests' truth, tests/identify/cases.py) clean and with each fault injected (an angle scale
3% off, a sensor bent on one side of rest, a 50 ms stall of the logger, a push at
release, a 12 deg zero offset, a clock 1.024 times slow against a plain pendulum's G/I),
and the motor fit on a small DC motor's 7-12 V steps read by an encoder that saturates
at 662 rad/s and loses counts above 690 rad/s. Each line: the verdict, the faults named,
the values against the truth, CPU seconds.

Real (with ``--external DIR``, a folder holding ``galileo_pendulum/raw/`` and
``rip_freeswing/raw/`` as other labs published them): the rod decay to rest, whole and
from the first turning point after 20, 40 and 60 s, with its plant given directly
(G/I = 3g/2L, I = M L^2/3), and the rotary pendulum's three runs read corrected
(976.5625 Hz, true degrees) and as their authors read them (1000 Hz, printed degrees).
Each line: model, verdict, RMS, CPU seconds, and what plain scipy least_squares still
finds from rwp's own stop on rwp's own residual (the figure the fit is held to: nothing).

Usage: python benchmarks/identify_faults.py [--external DIR] [--no-synthetic] [--smoke]
Prints one JSON line per case. ``--smoke``: the clean decay and the 7-12 V steps only (what the
test tier runs).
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
import pandas as pd
from scipy.optimize import least_squares

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # pipeline and tests from any folder

from pipeline.errors import UserError  # noqa: E402
from pipeline.identify.drop_fit import MODELS, fit_candidate  # noqa: E402
from pipeline.identify.drop_prep import prepare_drop  # noqa: E402
from pipeline.identify.friction import _find_release, fit_friction  # noqa: E402
from pipeline.identify.motor_fit import fit_motor  # noqa: E402
from pipeline.identify.fit_recordings import from_frame  # noqa: E402
from pipeline.model.params import IdentifyFriction, Params  # noqa: E402
from pipeline.sim.synthetic_steps import MotorTruth, synth_motor_step  # noqa: E402
from tests.identify import cases  # noqa: E402

ROD = dict(pendulum_G_over_I=3 * 9.81 / (2 * 0.687), pendulum_I=0.11544 * 0.687**2 / 3)


def _friction_line(label: str, recs, params: Params, settings: IdentifyFriction, truth=None, check=False) -> dict:
    t0 = time.process_time()
    out = fit_friction(recs, params, settings)
    line = {"case": label, "model": out["model"], "verdict": out["verdict"],
            "faults": [f["kind"] for f in out["faults"]], "rmse_deg": round(out["rmse_deg"], 4),
            "G_over_I": round(out["G_over_I"], 4), "cpu_s": round(time.process_time() - t0, 2),
            "converged": out["solver"]["converged"], "reason": out["verdict_reason"][:160]}
    if truth:
        line["rel_err"] = {k: round(out[k] / v - 1, 4) for k, v in truth.items()}
    if check:
        line["scipy_from_rwp_stop"] = _scipy_further(recs, settings)
    return line


def _scipy_further(recs, settings) -> dict:
    """Plain scipy least_squares (3-point differences, tolerances 1e-15) from rwp's stop, per candidate:
    the RMS it reaches and the cost it removes in residual variances (0: rwp's stop is the optimum)."""
    drops = [_find_release(prepare_drop(r, settle_margin_s=settings.settle_margin_s), settings, "x") for r in recs]
    prior, out = {}, {}
    for m in MODELS:
        f = fit_candidate(drops, m, settings, prior, "x")
        prior[m] = f.x
        s = least_squares(f.prob.residuals, f.x, bounds=(f.lower, f.upper), jac="3-point", x_scale="jac",
                          xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=400)
        variance = f.sol.cost / (f.res.size - f.x.size)
        out[m] = {"rmse_deg": round(math.degrees(math.sqrt(2 * s.cost / s.fun.size)), 4),
                  "gain_variances": round((f.sol.cost - 2 * s.cost) / variance, 6)}
    return out


def synthetic(smoke: bool = False) -> None:
    truth = {"Cv": cases.TRUTH_CV, "Cc": cases.TRUTH_CC, "I": cases.truth_inertia("free")}
    I = cases.truth_inertia("free")
    plain = dataclasses.replace(IdentifyFriction(), pendulum_G_over_I=cases.TRUTH_PLANT.G / I, pendulum_I=I)
    for label, faults in (("clean", {}), ("angle scale 1.03", {"angle_scale": 1.03}),
                          ("sensor bent 0.15/rad", {"sensor_bend": 0.15}), ("sensor bent 0.5/rad", {"sensor_bend": 0.5}),
                          ("stall 50 ms at 8 s", {"stall_at_s": 8.0, "stall_s": 0.05}),
                          ("push 60 deg/s", {"push_deg_s": 60.0}), ("offset 12 deg", {"offset_rad": math.radians(12)}),
                          ("hand-held start", {"hand_s": 0.6}), ("tail from 6 s", {"start_s": 6.0}))[:1 if smoke else None]:
        rec = cases.encoder_drop(f"{label}.csv", **faults)
        print(json.dumps(_friction_line(f"friction: {label}", [rec], cases.fit_params(), IdentifyFriction(), truth)))
    if not smoke:
        _clock(plain)
    _motor(smoke)


def _clock(plain: IdentifyFriction) -> None:
    rec = cases.encoder_drop("clock.csv")
    slow = from_frame(pd.DataFrame({"t_s": rec.t_s / 1.024, "theta_rad": rec.columns["theta_rad"]}), rec.meta,
                      "clock.csv")
    print(json.dumps(_friction_line("friction: clock 1.024 slow (976.6 Hz stamped 1000 Hz), plain pendulum",
                                    [slow], cases.fit_params(), plain)))


def _motor(smoke: bool) -> None:
    motor = MotorTruth.from_K_tau(72.5, 0.5, Kt=0.012, i_max=15.0)
    steps = {}
    for v in (7.0, 8.0, 9.0, 10.0, 11.0, 12.0):
        frame, meta = synth_motor_step(motor, volts=v, duration_s=8.0, rate_hz=100.0, sensor="encoder",
                                       counts_per_rev=400, saturate_rad_s=662.0, lost_counts_above_rad_s=690.0,
                                       noise_rad_s=0.5, seed=int(v))
        steps[v] = from_frame(frame, meta, f"step_{v:g}V.csv")
    for label, vs in (("9 V (plateau just below the ceiling)", (9.0,)), ("10 V (clipped)", (10.0,)),
                      ("11 V (collapses)", (11.0,)), ("7-12 V together", tuple(steps)))[-1 if smoke else 0:]:
        t0 = time.process_time()
        try:
            out = fit_motor([steps[v] for v in vs], Params(), 2)
            line = {"verdict": out["verdict"], "model": out["model"], "K": round(out["K"], 3),
                    "K_stderr": round(out["K_stderr"], 3), "K_truth": round(motor.K, 3),
                    "sensor": [w[:120] for w in out["warnings"] if "sensor" in w or "saturates" in w],
                    "notes": [n[:120] for n in out["notes"]]}
        except UserError as exc:
            line = {"verdict": "refused (exit 2)", "reason": str(exc)[:200]}
        print(json.dumps({"case": f"motor: {label}", **line, "cpu_s": round(time.process_time() - t0, 2)}))


def external(folder: Path) -> None:
    gal = folder / "galileo_pendulum" / "raw" / "galileo_2024-07-19_15-25-54.csv"
    rod = dataclasses.replace(IdentifyFriction(), **ROD)
    raw = pd.read_csv(gal)
    t, a = raw["Time"].to_numpy(float), raw["Angle"].to_numpy(float)
    for start in (None, 20.0, 40.0, 60.0):
        k = 0 if start is None else next(k for k in range(1, a.size - 1) if t[k] >= start and abs(a[k]) > 1.0 and (
            (a[k] >= a[k - 1] and a[k] > a[k + 1]) or (a[k] <= a[k - 1] and a[k] < a[k + 1])))
        frame = pd.DataFrame({"t_s": t[k:] - t[k], "theta_rad": math.pi + np.radians(a[k:])})
        rec = from_frame(frame, {"rad_per_count": math.radians(0.1)}, gal.name)
        label = "whole record" if start is None else f"from {start:g} s"
        print(json.dumps(_friction_line(f"galileo: {label}", [rec], Params(), rod, check=True)))
    for path in sorted((folder / "rip_freeswing" / "raw").glob("pendulum_free_swing_data_0*.txt")):
        angles = np.array([float(s) for s in path.read_text().splitlines()[2:] if s.strip()])
        for reading, rate, scale in (("corrected", 976.5625, 11 / (4000 / 360)), ("as the authors read it", 1000.0, 1.0)):
            frame = pd.DataFrame({"t_s": np.arange(angles.size) / rate, "theta_rad": math.pi + np.radians(angles * scale)})
            rec = from_frame(frame, {"counts_per_rev": 4000 if scale != 1.0 else 3960}, path.name)
            print(json.dumps(_friction_line(f"rip {path.stem[-2:]}: {reading}", [rec], Params(), IdentifyFriction(),
                                            check=True)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--external", type=Path, metavar="DIR", help="other labs' recordings (see the docstring)")
    ap.add_argument("--no-synthetic", action="store_true")
    ap.add_argument("--smoke", action="store_true", help="the clean decay and the 7-12 V steps only")
    args = ap.parse_args(argv)
    if not args.no_synthetic:
        synthetic(args.smoke)
    if args.external:
        external(args.external)
    return 0


if __name__ == "__main__":
    sys.exit(main())
