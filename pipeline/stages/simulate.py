"""``rwp simulate``: closed-loop runs of the three laws."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline import recording
from pipeline.stages import common
from pipeline.control.controller import rate_limit_message
from pipeline.errors import UserError
from pipeline.atomic_files import dumps_json, output_set, sidecar_path, write_json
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
    p.add_argument("--controller", action="append", choices=CONTROLLERS, metavar="{" + ",".join(CONTROLLERS) + "}",
                   help="law to simulate (repeatable; default smc; lqr: ours, designed on the linearisation)")
    p.add_argument("--theta0-deg", type=float, help="initial angle [deg] (sim.theta0_deg)")
    p.add_argument("--duration", type=float, help="length [s] (sim.duration)")
    p.add_argument("--model", choices=MODELS, help="equations of motion (sim.model)")
    p.add_argument("--sensing", choices=SENSINGS, help="ideal, or the rig's ADC (sim.sensing)")
    p.add_argument("--thdd", choices=THDD_SOURCES, help="thdd_hat source (control.thdd)")
    p.add_argument("--estimator", choices=ESTIMATORS, help="rate source with ADC sensing")
    p.add_argument("--rate-hz", type=float, help="controller rate [Hz] (control.rate_hz)")
    p.add_argument("--allocation", choices=ALLOCATIONS, help="split between wheels")
    common.add_params_args(p)
    p.add_argument("--force", action="store_true", help="run even if the sampled law is unstable")
    common.add_progress_arg(p, "progress bar (--as-trial)")
    p.add_argument("--out", type=Path, metavar="FILE.csv",
                   help="write the recording (one controller) and FILE.meta.json")
    p.add_argument("--out-dir", type=Path, metavar="DIR",
                   help="write DIR/<controller>.csv, .meta.json and DIR/metrics.json")
    p.add_argument("--json", action="store_true", help="print the metrics and configuration as JSON")
    p.add_argument("--as-trial", type=int, metavar="N",
                   help="N runs as the rig's trials run and are scored (hold rig.trial.hold_deg with "
                        "virtual_rig.operator.jitter_deg, rig.trial.duration_s, the ADC noise the friction "
                        "fit found, measured angle at the control rate); --out-dir gets <controller>.json")
    common.add_identified_args(p)
    p.set_defaults(func=run)



def warm() -> None:
    """Import what a run imports on its way (the fits' provenance, which reads the identified model
    through the tuner's module and so scipy.optimize): ``rwp batch`` calls this once before it forks
    a child per command, so that each does not."""
    from pipeline.stages import fit_provenance  # noqa: F401
    from pipeline.tune import search  # noqa: F401

def _options(args: argparse.Namespace) -> dict:
    """The command's own flags as dotted parameter keys (typed values, as argparse parsed them)."""
    return {key: getattr(args, attr) for attr, key in _FLAG_PARAMS.items() if getattr(args, attr) is not None}


def _params_for(args: argparse.Namespace, law: str):
    """Parameters of one law's run (``{law}`` in each ``--overrides`` path replaced by ``law``, e.g.
    its tuned gains), composed in the one precedence; with the identification's provenance."""
    files = [Path(str(p).replace("{law}", law)) for p in args.overrides_files]
    composed = common.compose(args, _options(args), override_files=files)
    identified = None
    if composed.identified is not None:
        from pipeline.stages.fit_provenance import identified_info

        identified = identified_info(composed.params, composed.identified)
    return composed.params, identified, composed.provenance


def run(args: argparse.Namespace) -> int:
    laws = args.controller or ["smc"]
    if args.out and len(laws) > 1:
        raise UserError("--out takes one controller; use --out-dir for several")
    per_law = {law: _params_for(args, law) for law in laws}
    for law, (params, _, _) in per_law.items():
        msg = rate_limit_message(params, law)
        if msg and not args.force:
            raise UserError(msg + " (--force runs it anyway)")
        if msg:
            print(f"rwp: warning: {msg}", file=sys.stderr)
    if args.as_trial is not None:
        return _run_as_trial(args, per_law)
    results = {law: simulate(params, law) for law, (params, _, _) in per_law.items()}
    identified = next(iter(per_law.values()))[1]
    for law, r in results.items():
        r.config["params_file"] = str(args.params)
        r.config["parameters"] = per_law[law][2]
    if identified is not None:
        for r in results.values():
            r.config["identified"] = identified
    summary = {law: {**r.metrics.to_dict(), "config": {k: v for k, v in r.config.items() if k != "params"}}
               for law, r in results.items()}
    if args.out:
        law, r = next(iter(results.items()))
        recording.write(args.out, r.to_frame())
        write_json(sidecar_path(args.out), {"metrics": r.metrics.to_dict(), **r.config})
    if args.out_dir:
        with output_set(args.out_dir) as tmp:    # all laws' files and metrics.json new, or all old
            for law, r in results.items():
                recording.write(tmp / f"{law}.csv", r.to_frame())
                write_json(tmp / f"{law}.meta.json", {"metrics": r.metrics.to_dict(), **r.config})
            write_json(tmp / "metrics.json", summary)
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


def _run_as_trial(args: argparse.Namespace, per_law: dict) -> int:
    """``--as-trial N``: simulated trials scored as ``rwp trial`` scores the rig's."""
    from tqdm import tqdm

    from pipeline.model.fit_overrides import read_fit
    from pipeline.sim.measured_trials import trial_ensemble

    if args.as_trial < 2:
        raise UserError(f"--as-trial {args.as_trial}: needs at least 2 runs for a spread")
    if args.out:
        raise UserError("--as-trial writes <controller>.json per law: use --out-dir")
    first = next(iter(per_law.values()))[0]          # rig and operator: common to the laws
    hold, duration = first.rig.trial.hold_deg, first.rig.trial.duration_s
    jitter = first.virtual_rig.operator.jitter_deg
    noise = read_fit(args.friction).get("adc_noise_counts") if args.friction else None
    if noise is not None and noise == noise:
        noise_from = f"{args.friction}: adc_noise_counts (the drop fit's residual beyond quantisation)"
    else:
        noise = None
        noise_from = ("params.yaml sensor.noise_counts (" + (f"{args.friction} has no adc_noise_counts"
                      if args.friction else "no friction fit given") + ")")
    bar = tqdm(total=args.as_trial * len(per_law), desc="simulated trials", unit="run", file=sys.stderr,
               disable=common.bar_disable(args))
    out = {}
    for law, (params, identified, provenance) in per_law.items():
        res = trial_ensemble(params, law, n=args.as_trial, hold_deg=hold, jitter_deg=jitter,
                             noise_counts=params.sensor.noise_counts if noise is None else float(noise),
                             duration_s=duration, seed=params.sim.seed, progress=lambda: bar.update(1))
        res["ensemble"]["noise_from"] = noise_from
        if identified is not None:
            res["source"]["identified"] = identified
        res["source"]["parameters"] = provenance
        out[law] = res
    bar.close()
    if args.out_dir:
        with output_set(args.out_dir) as tmp:
            for law, res in out.items():
                write_json(tmp / f"{law}.json", res)
    for law, res in out.items():
        s = res["summary"]
        print(f"{law.upper():>4} as trial ({res['ensemble']['n']} runs): IAE {s['iae']['mean']:.3f} +- "
              f"{s['iae']['std']:.3f} deg s, ITAE {s['itae']['mean']:.3f} +- {s['itae']['std']:.3f}, "
              f"RMS V {s['rms_v_alpha']['mean']:.2f}/{s['rms_v_beta']['mean']:.2f} V, fell {res['fell']}")
    return 0
