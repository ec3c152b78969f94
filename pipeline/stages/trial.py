"""``rwp trial``: repeated closed-loop trials through the rig protocol, with their metrics."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any


from pipeline.stages import common
from pipeline.errors import EXIT_INTERRUPTED, EXIT_RIG, EXIT_TERMINATED, UserError, interrupt_code, interrupt_word
from pipeline.atomic_files import check_output, write_json
from pipeline.model.params import ALLOCATIONS, CONTROLLERS


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("trial", help="closed-loop trials on the rig (virtual by default)",
                       description="Run repeated trials of a controller through the rig protocol, "
                                   "write each raw recording and its ingested form, and the metrics "
                                   "of each repeat with mean and spread.")
    common.add_port_arg(p)
    p.add_argument("--controller", required=True, choices=CONTROLLERS)
    p.add_argument("--gains", type=Path, help="gains file from `rwp tune` (default: params.yaml's)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--theta0-deg", type=float, help="start angle [deg]: where the (virtual) operator "
                                                    "holds the rod (default rig.trial.hold_deg)")
    p.add_argument("--allocation", choices=ALLOCATIONS)
    p.add_argument("--duration", type=common.positive_float, help="[s] (default rig.trial.duration_s)")
    p.add_argument("--label", default="", help="name of this set of trials (e.g. paper, tuned)")
    p.add_argument("--raw-dir", type=Path, default=Path("data/raw/trial"),
                   help="where raw recordings go (never overwritten)")
    p.add_argument("--processed-dir", type=Path, default=Path("data/processed/trial"))
    p.add_argument("--out", type=Path, help="summary JSON (default PROCESSED_DIR/<label>_<law>.json)")
    p.add_argument("--speed", type=float, help="virtual rig pace (default rig.speed; 0 = max)")
    p.add_argument("--seed", type=int, help="virtual rig seed of the first repeat (default rig.seed)")
    common.add_identified_args(p, "the rig's firmware model")
    common.add_progress_arg(p, "progress bar or live readout")
    p.add_argument("--resume", action="store_true",
                   help="finish a set of trials that Ctrl-C or a lost rig cut short (its OUT.progress.json): "
                        "keeps the complete repeats, redoes the cut one and runs the rest")
    p.add_argument("--plot", action="store_true", help="show the angle and voltages live in a matplotlib "
                   "window (needs a display; without one, says so and goes on)")
    common.add_params_args(p)
    p.set_defaults(func=run)


# how a repeat ended that stops the set: Ctrl-C (exit 130), SIGTERM (143), or a lost or dead rig, a
# full disk or a trial that never started (exit 1)
STOPPING_ENDS = {"interrupted": EXIT_INTERRUPTED, "terminated": EXIT_TERMINATED, "disconnected": EXIT_RIG,
                 "timeout": EXIT_RIG, "error": EXIT_RIG, "rig_died": EXIT_RIG, "disk_full": EXIT_RIG,
                 "not_started": EXIT_RIG}     # never armed: nothing to score, the operator acts, then --resume


def progress_path_of(out_json: Path) -> Path:
    """Where an interrupted set of trials keeps its state for ``--resume``."""
    return out_json.with_name(f"{out_json.stem}.progress.json")


def _resume_state(args: argparse.Namespace, progress_path: Path, law: str,
                  label: str) -> tuple[list, list, int, dict]:
    """Complete repeats, incomplete ones, the first repeat to run and the rig's identity so far."""
    if not args.resume:
        if progress_path.exists():
            raise UserError(f"{progress_path}: an interrupted set of these trials; finish it with --resume, "
                            f"or remove the file to start again")
        return [], [], 0, {}
    try:
        prog = json.loads(progress_path.read_text())
    except FileNotFoundError:
        raise UserError(f"{progress_path}: nothing to resume (no interrupted set of {label} {law} trials)") from None
    except (OSError, ValueError) as exc:
        raise UserError(f"{progress_path}: unreadable ({exc})") from None
    if not isinstance(prog, dict) or not isinstance(prog.get("repeats"), list):
        raise UserError(f"{progress_path}: not a trial progress file")
    if prog.get("controller") != law or prog.get("label") != label:
        raise UserError(f"{progress_path}: records {prog.get('label')} {prog.get('controller')} trials, "
                        f"not {label} {law}")
    if prog.get("repeats_planned") != args.repeats:
        raise UserError(f"{progress_path}: planned {prog.get('repeats_planned')} repeats; "
                        f"resume with --repeats {prog.get('repeats_planned')}")
    done = prog["repeats"]
    return done, list(prog.get("incomplete") or []), len(done), dict(prog.get("source") or {})



def warm() -> None:
    """Import what a trial imports on its way (the rig's host side, the virtual bench, the scoring):
    ``rwp batch`` calls this once before it forks a child per set, so that each does not."""
    import pandas  # noqa: F401

    from pipeline.control import lqr  # noqa: F401
    from pipeline.estimate import gains, loop  # noqa: F401
    from pipeline.rig import capture, ingest, link, rawfile, readout, trial_metrics, trial_summary  # noqa: F401
    from pipeline.sim import metrics  # noqa: F401
    from pipeline.stages import rig_port  # noqa: F401
    from pipeline.tune import tuned_file  # noqa: F401
    from pipeline.vrig import bench, serve  # noqa: F401

def _repeat_metrics(out: Any, processed_dir: Path, band_deg: float, recovery_s: float) -> dict[str, Any]:
    """Ingest one repeat's recording and score it; an unusable incomplete one is kept by name only."""
    from pipeline.rig.ingest import ingest
    from pipeline.rig.rawfile import meta_path
    from pipeline.rig.trial_metrics import trial_metrics

    try:
        processed = ingest(out.path, processed_dir / out.path.name)
        meta = json.loads(meta_path(processed).read_text())
        m = trial_metrics(processed, meta, band_deg, recovery_s)
    except UserError as exc:
        if out.complete:
            raise
        return {"raw": str(out.path), "complete": False, "end_reason": out.end_reason, "unusable": str(exc)}
    m.update({"raw": str(out.path), "processed": str(processed)})
    return m


def _run_repeats(args: argparse.Namespace, port: str, rig_params: Any, params: Any, req: Any, label: str,
                 start: int, repeats: list, incomplete: list, source_info: dict, *, speed: float,
                 seed0: int) -> tuple[int, str] | None:
    """Repeats ``start`` to ``args.repeats`` on the rig, each scored as it ends: the complete ones
    appended to ``repeats``, a cut one to ``incomplete``, the rig's identity into ``source_info``.
    Returns why the set stopped early (exit code, one line), or None."""
    from pipeline.rig.capture import capture, default_path, to_operator
    from pipeline.rig.link import RigLink
    from pipeline.rig.rawfile import RawWriter, unique_path
    from pipeline.stages.rig_port import open_rig, rig_watch

    law = req.law
    interactive = port != "sim" and sys.stdin.isatty()
    stop: tuple[int, str] | None = None
    plot_window = None
    for i in range(start, args.repeats):
        try:
            with open_rig(port, rig_params, speed=speed, seed=seed0 + i, design=params) as (ser, source, _server):
                link = RigLink(ser)
                hello = link.handshake()
                if port == "sim":
                    stem = f"{label}_{law}_r{i + 1}"
                    path = unique_path(args.raw_dir, stem) if args.resume else RawWriter.check(
                        args.raw_dir / f"{stem}.csv")
                else:
                    path = default_path(args.raw_dir, "", hello.rig_id)
                source_info.clear()          # the caller's: the rig this set last ran on
                source_info.update({"rig_id": hello.rig_id, "firmware": hello.firmware})
                print(f"repeat {i + 1}/{args.repeats}: {hello.rig_id} firmware {hello.firmware}", file=sys.stderr)
                from pipeline.rig.liveplot import live_for_trial
                from pipeline.rig.readout import capture_live

                live = live_for_trial(link, hello, req, progress=not args.no_progress, plot=args.plot,
                                      say=to_operator, reuse=plot_window)
                plot_window = live if hasattr(live, "fig") else None     # one window for every repeat
                _, prompt = capture_live(link, hello, req, enabled=not args.no_progress)   # angle live at Enter
                out = capture(link, hello, req, path, source, prompt=prompt if interactive else None,
                              say=to_operator, progress=not args.no_progress, live=live,
                              **rig_watch(_server, speed))
        except KeyboardInterrupt as exc:
            stop = (interrupt_code(exc), f"{interrupt_word(exc)} before repeat {i + 1} recorded anything")
            break
        except UserError as exc:
            if i == start:
                raise                 # the rig was never reached: a wrong port, a refused command
            stop = (EXIT_RIG, f"the rig was lost before repeat {i + 1} ({exc})")
            break
        try:
            m = _repeat_metrics(out, args.processed_dir / label, params.sim.settle_band_deg, params.sim.recovery_s)
        except KeyboardInterrupt as exc:
            out.end_reason = interrupt_word(exc)
            m = {"raw": str(out.path), "complete": False, "end_reason": out.end_reason}
        m.update({"repeat": i + 1, "seed": seed0 + i})
        if out.end_reason in STOPPING_ENDS:
            incomplete.append(m)
            code = STOPPING_ENDS[out.end_reason]
            what = out.end_reason if code != EXIT_RIG else (out.problem or f"the rig was lost ({out.end_reason})")
            stop = (code, f"{what} in repeat {i + 1}: kept as incomplete ({out.path}, {out.received} frames)")
            break
        repeats.append(m)
        if not out.complete:
            print(f"rwp: warning: repeat {i + 1} incomplete ({out.end_reason})", file=sys.stderr)
    return stop


def run(args: argparse.Namespace) -> int:
    from pipeline.control.controller import gains_of, named_gains
    from pipeline.rig.capture import Request, trial_estimator
    from pipeline.rig.rawfile import RawWriter
    from pipeline.rig import trial_summary
    from pipeline.rig.trial_summary import TrialSummary
    from pipeline.sim.metrics import summarise

    if args.repeats < 1:
        raise UserError(f"--repeats {args.repeats}: must be at least 1")
    if args.gains is not None:      # a file that is no tune output: a clear error before anything runs
        from pipeline.tune import tuned_file

        tuned_file.read(args.gains)
    # the rig itself (its hidden truth, on the virtual rig) comes from params.yaml and --set; its
    # firmware model composes the identification, the tuned estimator and gains (--overrides,
    # then --gains) under --set, in the one precedence
    rig_params = common.compose(args, identified=False, override_files=[]).params
    composed = common.compose(args, extra_files=[args.gains] if args.gains else [])
    params = composed.params
    ident = composed.identified["values"] if composed.identified else {}
    rig = rig_params.rig
    tcfg = rig.trial
    port = str(args.port or rig.port)
    speed = args.speed if args.speed is not None else rig.speed
    seed0 = args.seed if args.seed is not None else rig.seed
    law = args.controller
    duration = args.duration or tcfg.duration_s
    theta0 = args.theta0_deg if args.theta0_deg is not None else tcfg.hold_deg
    window = tcfg.window_deg
    if abs(theta0) >= window:
        raise UserError(f"--theta0-deg {theta0:g}: must lie inside the start window {window:g} deg")
    req = Request("trial", duration, law=law, allocation=args.allocation or params.control.allocation,
                  weight=params.control.weight, gains=gains_of(params, law), window_deg=window,
                  hold_deg=theta0, **trial_estimator(params))
    label = args.label or ("tuned" if args.gains else "params")
    out_json = Path(args.out or args.processed_dir / f"{label}_{law}.json")
    check_output(out_json)
    progress_path = progress_path_of(out_json)
    repeats, incomplete, start, source_info = _resume_state(args, progress_path, law, label)
    for i in range(start, args.repeats):   # every destination checked before the rig is opened
        check_output(args.processed_dir / label / f"{label}_{law}_r{i + 1}.csv")
        if port == "sim" and not args.resume:
            RawWriter.check(args.raw_dir / f"{label}_{law}_r{i + 1}.csv")
    stop = _run_repeats(args, port, rig_params, params, req, label, start, repeats, incomplete, source_info,
                        speed=speed, seed0=seed0)
    if stop is not None:
        write_json(progress_path, {"controller": law, "label": label, "repeats_planned": args.repeats,
                                   "repeats": repeats, "incomplete": incomplete, "source": source_info,
                                   "note": "an interrupted set of trials: no summary written; the same "
                                           "command with --resume runs the remaining repeats"})
        print(f"rwp: {stop[1]}; no summary written ({len(repeats)} of {args.repeats} repeats done); "
              f"run the same command with --resume to finish", file=sys.stderr)
        return stop[0]
    virtual = port == "sim" or str(source_info.get("rig_id", "")).startswith("VRIG")   # VRIG*: a virtual rig's id
    lqr = None
    if law == "lqr":   # ours: the design the host sent the gains of (weights, K, closed-loop poles)
        from pipeline.control.lqr import design

        lqr = design(params).to_dict()
    summary = TrialSummary(
        controller=law, label=label, gains=named_gains(params, law),
        gains_file=str(args.gains) if args.gains else None,
        source={"port": port, "kind": "virtual_rig" if virtual else "hardware", **source_info,
                "params_file": str(args.params)},
        estimator=params.control.estimator, allocation=req.allocation, theta0_deg=theta0,
        firmware_model={"identified": ident, "override_files": [str(f) for f in args.overrides_files],
                        "parameters": composed.provenance,
                        "model": params.to_dict(("plant", "friction", "motor"))},
        duration_s=duration, repeats=repeats, summary=summarise(repeats),
        incomplete_repeats=incomplete,   # interrupted or lost-rig repeats a --resume redid: not averaged
        lqr=lqr)
    trial_summary.write(out_json, summary)
    progress_path.unlink(missing_ok=True)
    print(trial_summary.summary_line(summary, out_json))
    return 0

