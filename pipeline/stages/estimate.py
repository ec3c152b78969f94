"""``rwp estimate``: estimated series, noise tuning, firmware gains, evaluation and figure.

    rwp estimate REC.csv [--smooth] [--model kinematic|model] --out est.csv
    rwp estimate tune REC.csv [REC2.csv ...] --out data/processed/estimator.json
    rwp estimate gains [--out data/processed/estimator_gains.json] [--header FILE.h]
    rwp estimate evaluate --out data/processed/estimate_eval.json
    rwp estimate figure --out-dir reports/figures
    rwp estimate smooth data/processed/trial/tuned_smc.json [...] --out-dir data/processed/report_inputs/smoothed
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from pipeline.stages import common
from pipeline.errors import UserError, did_you_mean
from pipeline.atomic_files import dumps_json, output_set, sha256, sidecar_path, write_csv, write_json, write_text

ACTIONS = ("tune", "gains", "evaluate", "figure", "smooth")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "estimate", help="estimate angle, rate and acceleration; tune; firmware gains",
        description="Kalman filter / RTS smoother of a recording (rwp estimate REC.csv --out est.csv), "
                    "or one of: tune REC.csv..., gains, evaluate, figure, smooth TRIAL.json....",
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("words", nargs="+", metavar="ARG",
                   help="REC.csv, or an action (tune, gains, evaluate, figure, smooth) and its recordings")
    p.add_argument("--smooth", action="store_true", help="RTS smoother (offline) instead of the causal filter")
    p.add_argument("--model", choices=("kinematic", "model"), default="kinematic",
                   help="kinematic (constant acceleration) or model-aided (needs the motor voltages)")
    p.add_argument("--rate-hz", type=common.positive_float, help="estimator rate [Hz] (default control.rate_hz)")
    p.add_argument("--estimator", choices=("kalman", "kalman_model"),
                   help="gains: which filter (default control.estimator, or kalman_model)")
    p.add_argument("--window-s", type=common.positive_float, default=0.2, help="tune: moving-sample window [s]")
    p.add_argument("--virtual-drop", type=float, metavar="DEG",
                   help="tune: add a drop test from DEG simulated on the virtual rig")
    p.add_argument("--out", type=Path, help="output file (CSV for a series, JSON otherwise)")
    p.add_argument("--header", type=Path, metavar="PATH.h", help="gains: also write the C header")
    p.add_argument("--out-dir", type=Path, metavar="DIR", help="figure: where to write PNG and PDF; smooth: where to write the smoothed series")
    common.add_progress_arg(p)
    common.add_params_args(p)
    p.set_defaults(func=run)


def warm() -> None:
    """Import what the tune, evaluate, figure and gains actions import on their way (the estimators,
    the loop's gains, the simulator): ``rwp batch`` calls this once before it forks a child per
    command, so that each does not."""
    from pipeline.estimate import gains, gains_header, kalman, loop, process_noise, samples, series  # noqa: F401
    from pipeline.sim import estimator_merit  # noqa: F401


def _source(path: Path) -> dict[str, Any]:
    """Provenance of an input recording: path, sha256 and its sidecar's description."""
    out: dict[str, Any] = {"file": str(path), "sha256": sha256(path)}
    meta = sidecar_path(path)
    if meta.exists():
        try:
            data = json.loads(meta.read_text())
        except (OSError, ValueError):
            raise UserError(f"{meta}: not valid JSON") from None
        from pipeline.recording import check_sidecar, without_host_clock   # the recordings' rules

        if not isinstance(data, dict):
            raise UserError(f"{meta}: metadata sidecar must be a JSON object")
        check_sidecar(data, meta)

        out["meta"] = without_host_clock({k: v for k, v in data.items() if k not in ("params", "metrics")})
        out["meta_file"] = str(meta)
    return out


def _params_source(args: argparse.Namespace) -> dict[str, Any]:
    path = Path(args.params)
    return {"params_file": str(path), "params_sha256": sha256(path) if path.exists() else None,
            "overrides": list(args.sets),
            "override_files": [str(p) for p in args.overrides_files],
            "parameters": getattr(args, "parameters", None)}


def run(args: argparse.Namespace) -> int:
    action = args.words[0] if args.words[0] in ACTIONS else None
    word = args.words[0]
    looks_like_a_file = Path(word).suffix or "/" in word or "\\" in word
    if action is None and not looks_like_a_file and not Path(word).exists():
        raise UserError(f"rwp estimate {word}: no such action{did_you_mean(word, ACTIONS)}, nor a recording "
                        f"(rwp estimate REC.csv --out est.csv)")
    rest = args.words[1:] if action else args.words
    composed = common.compose(args)
    params, args.parameters = composed.params, composed.provenance
    if action is None:
        return _series(args, params, rest)
    if action == "tune":
        return _tune(args, params, rest)
    if action == "smooth":
        return _smooth(args, params, rest)
    if rest:
        raise UserError(f"rwp estimate {action}: takes no recordings (got {' '.join(rest)})")
    if action == "gains":
        return _gains(args, params)
    if action == "evaluate":
        return _evaluate(args, params)
    return _figure(args, params)


def _series(args: argparse.Namespace, params, paths: list[str]) -> int:
    from pipeline.estimate.samples import read_csv
    from pipeline.estimate.series import estimate

    if len(paths) != 1:
        raise UserError("rwp estimate REC.csv: give exactly one recording")
    if args.out is None:
        raise UserError("rwp estimate REC.csv: --out est.csv is required")
    path = Path(paths[0])
    rec = read_csv(path, params, rate_hz=args.rate_hz)
    if args.model == "model" and not rec.has_voltages:
        raise UserError(f"{path}: the model-aided filter needs v_alpha_V/v_beta_V or pwm_alpha/pwm_beta columns")
    est = estimate(rec, params, kind=args.model, smooth=args.smooth)
    meta = {"source": _source(path), "estimator": args.model, "smoothed": args.smooth,
            "rate_hz": 1.0 / rec.ts, "n_samples": int(rec.t.size), "n_missing": rec.n_missing,
            "missing_rule": "lost samples are predicted through, never interpolated (measured = 0)",
            "log_likelihood": est.log_likelihood, "estimate": params.to_dict()["estimate"],
            "sensor": params.to_dict()["sensor"], **_params_source(args)}
    write_csv(args.out, est.to_frame())
    write_json(sidecar_path(args.out), meta)
    print(f"{args.out}: {rec.t.size} samples ({rec.n_missing} missing), "
          f"{'smoothed' if args.smooth else 'causal'} {args.model} estimates", file=sys.stderr)
    return 0


def _tune(args: argparse.Namespace, params, paths: list[str]) -> int:
    from pipeline.estimate.models import measurement_variance
    from pipeline.estimate.samples import read_csv
    from pipeline.estimate.process_noise import at_bound, tune

    if not paths and args.virtual_drop is None:
        raise UserError("rwp estimate tune: give one or more recordings (or --virtual-drop DEG)")
    recs = [read_csv(Path(p), params, rate_hz=args.rate_hz) for p in paths]
    sources = [_source(Path(p)) for p in paths]
    if args.virtual_drop is not None:
        recs.append(_virtual_drop(params, args.virtual_drop, args.rate_hz))
        sources.append({"source": "virtual rig (simulation)", "experiment": "drop",
                        "theta0_deg": args.virtual_drop, "wheels": "free", "sensing": "adc"})
    out: dict[str, Any] = {"recordings": sources, **_params_source(args),
                           "measurement_variance_rad2": measurement_variance(params)}
    kinds = ["kinematic"] + (["model"] if all(r.has_voltages for r in recs) else [])
    for kind in kinds:
        res = tune(recs, params, kind, window_s=args.window_s)
        out[kind] = {**res.to_dict(), "at_bound": at_bound(res)}
    out["params_yaml"] = {"estimate": {
        "jerk_psd": out["kinematic"]["jerk_psd"],
        **({"bias_psd": out["model"]["bias_psd"], "accel_psd": out["model"]["accel_psd"]}
           if "model" in out else {})}}
    # what later stages apply with `--overrides` (pipeline.stages.common)
    out["overrides"] = {f"estimate.{k}": v for k, v in out["params_yaml"]["estimate"].items()}
    if args.out:
        write_json(args.out, out)
    else:
        sys.stdout.write(dumps_json(out))
    return 0


def _virtual_drop(params, theta0_deg: float, rate_hz: float | None):
    import dataclasses

    from pipeline.estimate.samples import from_simulation
    from pipeline.sim.runner import drop

    if not 0 < abs(theta0_deg) < 180:
        raise UserError(f"--virtual-drop {theta0_deg:g}: must lie strictly between 0 and 180 deg")
    p = params.replace(sim=dataclasses.replace(params.sim, sensing="adc"))
    return from_simulation(drop(p, theta0_deg), p, rate_hz=rate_hz)


def _gains(args: argparse.Namespace, params) -> int:
    from pipeline.estimate import gains as gains_file
    from pipeline.estimate.gains_header import render_header
    from pipeline.estimate.loop import fixed_gains, kind_of

    estimator = args.estimator or (params.control.estimator if params.control.estimator != "fd"
                                   else "kalman_model")
    gains = fixed_gains(params, kind_of(params, estimator))
    src = _params_source(args)
    if args.out:
        gains_file.write(args.out, gains, estimator=estimator, **src)
    if args.header:
        write_text(args.header, render_header(gains, params_sha=f"{src['params_file']} sha256 "
                                                                f"{src['params_sha256']}",
                                              noise_counts=params.sensor.noise_counts))
    if not (args.out or args.header):
        sys.stdout.write(dumps_json({"estimator": estimator, **gains.to_dict(), **src}))
    return 0


def _evaluate(args: argparse.Namespace, params) -> int:
    from pipeline.sim.estimator_merit import evaluate

    result = {**evaluate(params, progress=not args.no_progress), **_params_source(args)}
    if args.out:
        write_json(args.out, result)
    else:
        sys.stdout.write(dumps_json(result))
    return 0


def _smooth(args: argparse.Namespace, params, paths: list[str]) -> int:
    """The offline smoothed angle and rate of every repeat of the trial results ``paths``."""
    from pipeline.atomic_files import read_json
    from pipeline.estimate.smoothed import smooth_recording, trial_recordings

    if not paths or args.out_dir is None:
        raise UserError("rwp estimate smooth: give trial results (<set>_<law>.json) and --out-dir DIR")
    index: dict[str, Any] = {"series": {}, **_params_source(args)}
    with output_set(args.out_dir, last="index.json") as tmp:
        for name in paths:
            path = Path(name)
            # only the repeats' recordings are needed: any result naming them (trial_recordings checks)
            for rec in trial_recordings(read_json(path, "the trial result"), path):
                frame = smooth_recording(rec, params)
                if frame is None:
                    continue
                rel = Path(path.stem) / rec.name
                (tmp / path.stem).mkdir(exist_ok=True)
                write_csv(tmp / rel, frame, float_format="%.17g")
                index["series"][str(rec)] = {"file": rel.as_posix(), "recording_sha256": sha256(rec)}
        write_json(tmp / "index.json", index)
    print(f"{args.out_dir / 'index.json'}: {len(index['series'])} smoothed recordings")
    return 0


def _figure(args: argparse.Namespace, params) -> int:
    from pipeline.sim.estimator_figure import estimate_figure

    if args.out_dir is None:
        raise UserError("rwp estimate figure: --out-dir DIR is required")
    with output_set(args.out_dir, last="") as tmp:     # the PNG and the PDF as one set: both new or both old
        paths = [args.out_dir / p.relative_to(tmp) for p in estimate_figure(params, tmp)]
    for path in paths:
        print(path)
    return 0
