"""``rwp simulate``: closed-loop runs of the three laws."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pipeline import cliutil
from pipeline.control.controller import rate_limit_message
from pipeline.errors import UserError
from pipeline.io import dumps_json, write_csv, write_json
from pipeline.model.params import ALLOCATIONS, CONTROLLERS, ESTIMATORS, MODELS, SENSINGS, THDD_SOURCES
from pipeline.sim.runner import simulate

# command-line flag -> parameter it overrides
_FLAG_PARAMS = {
    "theta0_deg": "sim.theta0_deg", "duration": "sim.duration", "model": "sim.model",
    "sensing": "sim.sensing", "thdd": "control.thdd", "rate_hz": "control.rate_hz",
    "allocation": "control.allocation", "estimator": "control.estimator",
}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("simulate", help="simulate closed-loop runs",
                       description="Simulate the closed loop of one or more controllers.")
    p.add_argument("--controller", action="append", choices=CONTROLLERS, metavar="{pd,smc,pid}",
                   help="law to simulate (repeatable; default smc)")
    p.add_argument("--theta0-deg", type=float, help="initial angle [deg] (sim.theta0_deg)")
    p.add_argument("--duration", type=float, help="length [s] (sim.duration)")
    p.add_argument("--model", choices=MODELS, help="equations of motion (sim.model)")
    p.add_argument("--sensing", choices=SENSINGS, help="ideal, or the rig's ADC (sim.sensing)")
    p.add_argument("--thdd", choices=THDD_SOURCES, help="thdd_hat source (control.thdd)")
    p.add_argument("--estimator", choices=ESTIMATORS, help="rate source with ADC sensing")
    p.add_argument("--rate-hz", type=float, help="controller rate [Hz] (control.rate_hz)")
    p.add_argument("--allocation", choices=ALLOCATIONS, help="split between wheels")
    cliutil.add_params_args(p)
    p.add_argument("--force", action="store_true", help="run even if the sampled law is unstable")
    p.add_argument("--out", type=Path, metavar="FILE.csv",
                   help="write the recording (one controller) and FILE.meta.json")
    p.add_argument("--out-dir", type=Path, metavar="DIR",
                   help="write DIR/<controller>.csv, .meta.json and DIR/metrics.json")
    p.add_argument("--json", action="store_true", help="print the metrics and configuration as JSON")
    p.add_argument("--friction", type=Path, metavar="FILE.json", help="identified friction (rwp fit friction)")
    p.add_argument("--motor", type=Path, metavar="FILE.json", help="identified motor (rwp fit motor)")
    p.set_defaults(func=run)


def _overrides(args: argparse.Namespace) -> list[str]:
    out = []
    for attr, key in _FLAG_PARAMS.items():
        value = getattr(args, attr)
        if value is not None:
            out.append(f"{key}={value}")
    return out


def run(args: argparse.Namespace) -> int:
    laws = args.controller or ["smc"]
    if args.out and len(laws) > 1:
        raise UserError("--out takes one controller; use --out-dir for several")
    params = cliutil.load(args, _overrides(args))
    identified = None
    if args.friction or args.motor:
        from pipeline.identify.apply import apply_identified

        params, identified = apply_identified(params, args.friction, args.motor)
    for law in laws:
        msg = rate_limit_message(params, law)
        if msg and not args.force:
            raise UserError(msg + " (--force runs it anyway)")
        if msg:
            print(f"rwp: warning: {msg}", file=sys.stderr)
    results = {law: simulate(params, law) for law in laws}
    if identified is not None:
        for r in results.values():
            r.config["identified"] = identified
    summary = {law: {**r.metrics.to_dict(), "config": {k: v for k, v in r.config.items() if k != "params"}}
               for law, r in results.items()}
    if args.out:
        law, r = next(iter(results.items()))
        write_csv(args.out, r.to_frame())
        write_json(args.out.with_suffix(".meta.json"), {"metrics": r.metrics.to_dict(), **r.config})
    if args.out_dir:
        for law, r in results.items():
            write_csv(args.out_dir / f"{law}.csv", r.to_frame())
            write_json(args.out_dir / f"{law}.meta.json", {"metrics": r.metrics.to_dict(), **r.config})
        write_json(args.out_dir / "metrics.json", summary)
    if args.json:
        if len(laws) == 1:
            r = results[laws[0]]
            sys.stdout.write(dumps_json({**r.metrics.to_dict(), "config": r.config}))
        else:
            sys.stdout.write(dumps_json(summary))
    elif not (args.out or args.out_dir) or sys.stdout.isatty():
        for law, r in results.items():
            m = r.metrics
            settle = "not settled" if m.settle_time != m.settle_time else f"{m.settle_time:.3f} s"
            print(f"{law.upper():>4}: IAE {m.iae:.4f} deg s, ITAE {m.itae:.4f} deg s^2, "
                  f"RMS V {m.rms_v_alpha:.3f}/{m.rms_v_beta:.3f} V, settle {settle}, "
                  f"overshoot {m.overshoot_deg:.3f} deg, final {m.final_error_deg:+.3f} deg"
                  + (" FELL" if m.fell else ""))
    return 0
