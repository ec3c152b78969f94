"""``rwp trial``: repeated closed-loop trials through the rig protocol, with their metrics."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import yaml

from pipeline import cliutil
from pipeline.errors import UserError
from pipeline.io import write_json
from pipeline.model.params import ALLOCATIONS, CONTROLLERS


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("trial", help="closed-loop trials on the rig (virtual by default)",
                       description="Run repeated trials of a controller through the rig protocol, "
                                   "write each raw recording and its ingested form, and the metrics "
                                   "of each repeat with mean and spread.")
    p.add_argument("--port", help="serial port, or sim for the virtual rig (default rig.port)")
    p.add_argument("--controller", required=True, choices=CONTROLLERS)
    p.add_argument("--gains", type=Path, help="gains file from `rwp tune` (default: params.yaml's)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--theta0-deg", type=float, help="start angle [deg]: where the (virtual) operator "
                                                    "holds the rod (default rig.trial.hold_deg)")
    p.add_argument("--allocation", choices=ALLOCATIONS)
    p.add_argument("--duration", type=float, help="[s] (default rig.trial.duration_s)")
    p.add_argument("--label", default="", help="name of this set of trials (e.g. paper, tuned)")
    p.add_argument("--raw-dir", type=Path, default=Path("data/raw/trial"),
                   help="where raw recordings go (never overwritten)")
    p.add_argument("--processed-dir", type=Path, default=Path("data/processed/trial"))
    p.add_argument("--out", type=Path, help="summary JSON (default PROCESSED_DIR/<label>_<law>.json)")
    p.add_argument("--speed", type=float, help="virtual rig pace (default rig.speed; 0 = max)")
    p.add_argument("--seed", type=int, help="virtual rig seed of the first repeat (default rig.seed)")
    p.add_argument("--friction", type=Path, help="identified friction JSON: the rig's firmware model")
    p.add_argument("--motor", type=Path, help="identified motor JSON: the rig's firmware model")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--plot", action="store_true", help="show the angle and voltages live in a matplotlib "
                   "window (needs a display; without one, says so and goes on)")
    cliutil.add_params_args(p)
    p.set_defaults(func=run)


def gains_overrides(path: Path | None) -> tuple[list[str], dict[str, Any] | None]:
    """``key=value`` overrides from a tune output's ``values``, and the file's content."""
    if path is None:
        return [], None
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise UserError(f"{path}: cannot read ({exc.strerror})") from None
    except yaml.YAMLError:
        raise UserError(f"{path}: not valid YAML") from None
    values = (doc or {}).get("overrides") or (doc or {}).get("values")
    if not isinstance(values, dict) or not values:
        raise UserError(f"{path}: no `values` mapping (expected the output of `rwp tune`)")
    return [f"{k}={v}" for k, v in values.items()], doc


def run(args: argparse.Namespace) -> int:
    from pipeline.control.controller import gains_of, named_gains
    from pipeline.model.params import params_from_dict
    from pipeline.rig.capture import Request, capture, default_path, open_rig, trial_estimator
    from pipeline.rig.ingest import ingest
    from pipeline.rig.link import RigLink
    from pipeline.rig.rawfile import meta_path
    from pipeline.rig.trial import summarise, trial_metrics

    if args.repeats < 1:
        raise UserError(f"--repeats {args.repeats}: must be at least 1")
    from pipeline.identify.apply import read_fit
    from pipeline.model.params import apply_overrides, read_yaml
    from pipeline.tune.identified import identified_overrides

    gains, gains_doc = gains_overrides(args.gains)
    # the rig itself (its hidden truth, on the virtual rig) comes from params.yaml and --set;
    # its firmware model from the identification, the tuned estimator and gains on top
    data = apply_overrides(read_yaml(args.params), args.sets)
    ident = identified_overrides(params_from_dict(data), read_fit(args.friction), read_fit(args.motor))
    files = [item for f in args.overrides_files for item in cliutil.file_overrides(f)]
    design = apply_overrides(data, [f"{k}={v}" for k, v in ident.items()] + files + gains)
    params = params_from_dict(design)
    rig = data.get("rig") or {}
    tcfg = rig.get("trial") or {}
    port = str(args.port or rig.get("port") or "sim")
    speed = args.speed if args.speed is not None else float(rig.get("speed", 0))
    seed0 = args.seed if args.seed is not None else int(rig.get("seed", 1))
    law = args.controller
    duration = args.duration or float(tcfg.get("duration_s", params.sim.duration))
    theta0 = args.theta0_deg if args.theta0_deg is not None else float(tcfg.get("hold_deg", params.sim.theta0_deg))
    window = float(tcfg.get("window_deg", 10.0))
    if abs(theta0) >= window:
        raise UserError(f"--theta0-deg {theta0:g}: must lie inside the start window {window:g} deg")
    req = Request("trial", duration, law=law, allocation=args.allocation or params.control.allocation,
                  weight=params.control.weight, gains=gains_of(params, law), window_deg=window,
                  hold_deg=theta0, **trial_estimator(params))
    label = args.label or ("tuned" if args.gains else "params")
    repeats, raws = [], []
    interactive = port != "sim" and sys.stdin.isatty()
    window = None
    for i in range(args.repeats):
        with open_rig(port, data, speed=speed, seed=seed0 + i, design_data=design) as (ser, source, _server):
            link = RigLink(ser)
            hello = link.handshake()
            if port == "sim":
                path = args.raw_dir / f"{label}_{law}_r{i + 1}.csv"
                if path.exists() or meta_path(path).exists():
                    raise UserError(f"{path}: exists; raw recordings are never overwritten")
            else:
                path = default_path(args.raw_dir, "", hello.rig_id)
            print(f"repeat {i + 1}/{args.repeats}: {hello.rig_id} firmware {hello.firmware}", file=sys.stderr)
            from pipeline.rig.liveplot import live_for_trial

            live = live_for_trial(link, hello, req, progress=not args.no_progress, plot=args.plot,
                                  say=lambda m: print(m, file=sys.stderr), reuse=window)
            window = live if hasattr(live, "fig") else None     # one window for every repeat
            from pipeline.rig.readout import capture_live

            _, prompt = capture_live(link, hello, req, enabled=not args.no_progress)   # angle live at Enter
            out = capture(link, hello, req, path, source, prompt=prompt if interactive else None,
                          say=lambda m: print(m, file=sys.stderr), progress=not args.no_progress, live=live)
        raws.append(str(out.path))
        processed = ingest(out.path, args.processed_dir / label / out.path.name)
        meta = json.loads(meta_path(processed).read_text())
        m = trial_metrics(processed, meta, params.sim.settle_band_deg)
        m.update({"raw": str(out.path), "processed": str(processed), "seed": seed0 + i})
        repeats.append(m)
        if not out.complete:
            print(f"rwp: warning: repeat {i + 1} incomplete ({out.end_reason})", file=sys.stderr)
    summary = {
        "controller": law, "label": label, "gains": named_gains(params, law),
        "gains_file": str(args.gains) if args.gains else None,
        "source": {"port": port, "kind": "virtual_rig" if port == "sim" else "hardware",
                   "rig_id": hello.rig_id, "firmware": hello.firmware},
        "estimator": params.control.estimator, "allocation": req.allocation, "theta0_deg": theta0,
        "firmware_model": {"identified": ident, "override_files": [str(f) for f in args.overrides_files]},
        "duration_s": duration, "repeats": repeats, "summary": summarise(repeats),
        "metrics_from": "measured angle (ADC) and PWM voltages, as the paper's experiment",
    }
    out_json = args.out or args.processed_dir / f"{label}_{law}.json"
    write_json(out_json, summary)
    s = summary["summary"]
    print(f"{law} ({label}): IAE {s['iae']['mean']:.3f} +- {s['iae']['std']:.3f} deg s, ITAE "
          f"{s['itae']['mean']:.3f} +- {s['itae']['std']:.3f} deg s^2, RMS V {s['rms_v_alpha']['mean']:.2f}/"
          f"{s['rms_v_beta']['mean']:.2f} V over {args.repeats} repeats -> {out_json}")
    return 0

