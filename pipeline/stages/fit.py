"""``rwp fit friction|motor`` and ``rwp synth``: the identification stage's sub-commands."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from pipeline.stages import common
from pipeline.errors import UserError
from pipeline.atomic_files import output_set


def warm() -> None:
    """Import what the friction and motor fits import on their way (the identification package, its
    statistics and scipy's solvers): ``rwp batch`` calls this once before it forks a child per
    command, so that each does not."""
    from pipeline.identify import config, fit_recordings, fit_results, friction, motor_fit  # noqa: F401


def register(sub: argparse._SubParsersAction) -> None:
    fit = sub.add_parser("fit", help="identify friction or motor constants from recordings",
                         description="Fit model parameters to processed recordings (docs/model.md sections 3-4).")
    fsub = fit.add_subparsers(dest="fit_what", metavar="WHAT", required=True)

    p = fsub.add_parser("friction", help="Cv, Cc (Cq) and rod inertia from drop tests or free swings",
                        description="Fit Cv, Cc (and quadratic drag Cq) and the rod's effective inertia to "
                                    "drop tests or free swings jointly. Each CSV is a recording of the schema "
                                    "(README, 'Recordings: columns and units') with columns t_s [s] and "
                                    "theta_rad [rad, 0 = upright, pi = hanging], and an optional NAME.meta.json "
                                    "sidecar giving the sensor's step (rad_per_count, counts_per_rev, or "
                                    "adc_bits with pot_turns); another logger's file becomes one with rwp "
                                    "ingest --columns. The verdict names what is wrong (friction model, angle "
                                    "scale, non-linear sensor, stalled clock, a push at release); exit 2 and "
                                    "no output when unusable.",
                        epilog="A plain pendulum (no wheels): --pendulum G_OVER_I I, e.g. --pendulum 21.42 0.01816.")
    p.add_argument("drops", nargs="+", type=Path, metavar="DROP.csv")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.json",
                   help="Cv, Cc, I with stderr, wheel hypothesis, verdict and faults, rmse_deg, n_samples, "
                        "sources (sha256)")
    p.add_argument("--figures", type=Path, metavar="DIR", help="write drop_fit_<i>.png/.pdf here")
    p.add_argument("--model", choices=("auto", "vc", "vcq"),
                   help="friction model: vc (viscous + Coulomb), vcq (plus quadratic drag Cq), auto "
                        "(both fitted, compared on the same samples and noise model; default "
                        "identify.friction.model)")
    p.add_argument("--pendulum", nargs=2, type=common.positive_float, metavar=("G_OVER_I", "I"),
                   help="the plant is a plain pendulum given directly: G/I [1/s^2] and I [kg m^2] "
                        "(identify.friction.pendulum_G_over_I, pendulum_I); default the 2-RWP from plant's masses")
    p.add_argument("--validate", action="append", default=[], type=Path, metavar="OTHER.csv",
                   help="score the fit on a recording it did not see (repeatable): NRMSE fit %% as MATLAB's "
                        "compare, RMS, residual pattern; written under validation")
    common.add_params_args(p)
    p.set_defaults(func=run_friction)

    p = fsub.add_parser("figures", help="the fits' figures: drop tests and motor steps against the fitted models",
                        description="Draw fig2_drop_fit_<i> and motor_step_fit (PNG and PDF) from the fits' "
                                    "JSON and the recordings they name (refused if one changed since its fit).")
    common.add_identified_args(p)
    p.add_argument("--out-dir", type=Path, required=True, metavar="DIR", help="where to write the figures")
    p.set_defaults(func=run_figures)

    p = fsub.add_parser("motor", help="K, tau, dead time, Kt, Ra, b from voltage steps",
                        description="Fit the clamped-rod response (first order, or with an electrical time "
                                    "constant or a current limit) to voltage steps of one wheel. Each CSV is a "
                                    "recording of the schema (README, 'Recordings: columns and units') with "
                                    "columns t_s [s], voltage_V [V] and omega_rad_s [rad/s, the wheel's speed "
                                    "relative to the rod], and an optional NAME.meta.json sidecar (wheel, "
                                    "counts_per_rev); another logger's file becomes one with rwp ingest "
                                    "--columns. A speed sensor's ceiling (a clipped plateau, a collapse after "
                                    "a peak) is named and its samples left out.")
    p.add_argument("steps", nargs="+", type=Path, metavar="STEP.csv")
    p.add_argument("--wheel", type=int, choices=(1, 2),
                   help="wheel under test (its inertia J1 or J2); default from the sidecars")
    p.add_argument("--ra-measured", type=float, metavar="OHM",
                   help="armature resistance measured across the terminals (default identify.ra_measured)")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.json",
                   help="K, tau, dead_time, Kt, Kv, Ra, b with stderr or assumption, K_Kv, drag_ratio")
    p.add_argument("--figures", type=Path, metavar="DIR", help="write step_fit.png/.pdf here")
    p.add_argument("--model", choices=("auto", "first", "electrical", "current_limit"),
                   help="response model (default identify.motor.model, auto: by BIC among the three)")
    p.add_argument("--validate", action="append", default=[], type=Path, metavar="OTHER.csv",
                   help="score the fit on a step it did not see (repeatable): NRMSE fit %% as MATLAB's compare, "
                        "RMS, residual pattern; written under validation")
    common.add_params_args(p)
    p.set_defaults(func=run_motor)

    p = sub.add_parser("synth", help="simulated rig recordings (drop tests, motor steps) from params.yaml virtual_rig.truth",
                       description="Simulate the recordings a rig would give, from the hidden truth in "
                                   "params.yaml's virtual_rig.truth with the drops and steps of its synth "
                                   "section (a stand-in for the capture stage).")
    p.add_argument("--out-dir", type=Path, required=True, metavar="DIR",
                   help="writes drop_<i>.csv, step_<i>.csv and their .meta.json sidecars")
    common.add_params_args(p)
    p.set_defaults(func=run_synth)


def _summary(out: dict, keys: tuple[str, ...]) -> str:
    parts = []
    for k in keys:
        se = out.get(f"{k}_stderr")
        parts.append(f"{k} = {out[k]:.5g}" + (f" +- {se:.2g}" if se is not None else ""))
    return ", ".join(parts)


def run_friction(args: argparse.Namespace) -> int:
    from pipeline.identify.config import load_identify
    from pipeline.identify import fit_results
    from pipeline.identify.friction import fit_friction
    from pipeline.identify.fit_recordings import read_drop

    composed = common.compose(args)
    params = composed.params
    settings = load_identify(params).friction
    if args.pendulum:
        settings = dataclasses.replace(settings, pendulum_G_over_I=args.pendulum[0], pendulum_I=args.pendulum[1])
    recs = [read_drop(path) for path in args.drops]
    held_out = [read_drop(path) for path in args.validate]
    out = fit_friction(recs, params, settings, model=args.model)
    if held_out:
        from pipeline.identify.validate import validate_friction

        out = dataclasses.replace(out, validation=validate_friction(out, held_out, settings))
    provenance = composed.provenance
    if args.pendulum:
        provenance["pendulum"] = {"G_over_I": args.pendulum[0], "I": args.pendulum[1], "from": "--pendulum"}
    out = dataclasses.replace(out, params_file=str(args.params), parameters=provenance)
    if args.figures:
        from pipeline.identify.figures import drop_fit_figure

        figures = drop_fit_figure(out, recs, args.figures / "drop_fit")
        out = dataclasses.replace(out, figures=[str(f) for f in figures])
    fit_results.write(args.out, out)
    for note in out["notes"]:
        print(f"rwp: warning: {note}", file=sys.stderr)
    _report_validation(out.get("validation", []), "deg", "rmse_deg")
    if sys.stdout.isatty():
        print(f"friction ({out['model']}, {out['verdict']}): {_summary(out, ('Cv', 'Cc', 'Cq', 'I'))}; "
              f"wheels {out['wheels']}, RMS {out['rmse_deg']:.3g} deg over {out['n_samples']} samples, "
              f"{out['swings_used']:g} swings -> {args.out}")
    return 0


def _report_validation(results: list[dict], unit: str, key: str) -> None:
    """One line per held-out recording: its fit %, RMS and whether the fit carries over to it."""
    for v in results:
        line = (f"validation {v['file']}: fit {v['fit_percent']:.1f}% (NRMSE, as MATLAB compare), RMS "
                f"{v[key]:.3g} {unit}: {v['verdict']}")
        if v["verdict"] != "carries over":
            print(f"rwp: warning: {line} ({v['verdict_reason']})", file=sys.stderr)
        elif sys.stdout.isatty():
            print(line)


def run_figures(args: argparse.Namespace) -> int:
    from pipeline.identify.figures import fit_figures

    if not (args.friction or args.motor):
        raise UserError("rwp fit figures: give --friction FILE.json, --motor FILE.json or both")
    with output_set(args.out_dir, last="") as tmp:     # the figures as one set: all new or all old
        paths = [args.out_dir / p.relative_to(tmp) for p in fit_figures(args.friction, args.motor, tmp)]
    for path in paths:
        print(path)
    return 0


def run_motor(args: argparse.Namespace) -> int:
    from pipeline.identify.config import load_identify
    from pipeline.identify import fit_results
    from pipeline.identify.motor_fit import fit_motor
    from pipeline.identify.fit_recordings import read_step, step_wheel

    composed = common.compose(args)
    params = composed.params
    ident = load_identify(params)
    recs = [read_step(path) for path in args.steps]
    wheel = step_wheel(recs, args.wheel)
    ra = args.ra_measured if args.ra_measured is not None else (ident.ra_measured or None)
    settings = ident.motor
    if getattr(args, "model", None):
        settings = dataclasses.replace(settings, model=args.model)
    held_out = [read_step(path) for path in args.validate]
    out = fit_motor(recs, params, wheel, ra_measured=ra, settings=settings)
    if held_out:
        from pipeline.identify.validate import validate_motor

        out = dataclasses.replace(out, validation=validate_motor(out, held_out, settings))
    out = dataclasses.replace(out, params_file=str(args.params), parameters=composed.provenance)
    if args.figures:
        from pipeline.identify.figures import step_fit_figure

        out = dataclasses.replace(out, figures=[str(f) for f in step_fit_figure(out, recs, args.figures / "step_fit")])
    fit_results.write(args.out, out)
    for note in out.get("warnings", []) + out["notes"]:
        print(f"rwp: warning: {note}", file=sys.stderr)
    _report_validation(out.get("validation", []), "rad/s", "rmse_rad_s")
    if sys.stdout.isatty():
        print(f"motor (wheel {wheel}, {out['verdict']}, {out['model']}): {_summary(out, ('K', 'tau', 'dead_time'))}; Kt = {out['Kt']:.4g}, "
              f"Ra = {out['Ra']:.4g}, b = {out['b']:.3g}, K Kv = {out['K_Kv']:.3f} -> {args.out}")
    return 0


def run_synth(args: argparse.Namespace) -> int:
    from pipeline.sim.synthetic import write_synth_recordings

    params = common.compose(args).params
    with output_set(args.out_dir, last="") as tmp:     # the recordings as one set: all new or all old
        written = write_synth_recordings(params.truth(), params.synth, tmp)
    if sys.stdout.isatty():
        print(f"synth: {len(written)} recordings in {args.out_dir}")
    return 0
