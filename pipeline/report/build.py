"""``rwp report``: the paper's tables and figures from the pipeline's outputs.

Reads files only, never recomputes: the simulate, trial, tune, fit and estimate
stages' outputs, and what the computing stages write for the report under
``data/processed/report_inputs/`` (:mod:`pipeline.report.inputs`: the model's
errata evidence, truth and quoted values, the offline smoothed rates, the
estimator and fit figures). Writes under the output folder: ``tables/`` (CSV,
Markdown, LaTeX booktabs), ``figures/`` (PNG, PDF), ``metrics.json`` (DVC
metrics: every number Tables 1-2 show), ``report.md``, a self-contained
``report.html`` and ``report.pdf`` (the same, typeset by WeasyPrint). The files
are written as one set (``pipeline.atomic_files.output_set``): all new or, after a failure
or Ctrl-C, all as they were.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from pipeline.errors import UserError
from pipeline.atomic_files import library_versions, sha256, write_json, write_text
from pipeline.report import figures, sections, tables
from pipeline import plotstyle
from pipeline.report.escape import md_code, md_text
from pipeline.report.inputs import DEFAULT_ROOT, copy_figures, load_model_evidence, load_smoothed
from pipeline.report.loaders import (SET_SHORT, SET_TITLE, load_as_trial_sets, load_sim_set, load_sim_sets,
                                     load_trial_sets, load_tunes, read_json, sim_metrics, sim_source,
                                     trial_metrics, trial_source)

LAWS = ("smc", "pd", "pid")
TRIAL_MEAN_S = 0.1  # trials' Fig. 6: moving mean over 100 ms (50 PWM periods at 500 Hz) over the faint raw PWM


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sim-root", type=Path, help="folder of simulation sets (ideal/, published/, paper/, tuned/)")
    p.add_argument("--sim-dir", type=Path, help="one simulation set's folder (used when --sim-root is not given)")
    p.add_argument("--trial-dir", type=Path, help="the trial stages' folder (<set>_<law>.json)")
    p.add_argument("--tune-dir", type=Path, help="the tune stage's folder (<law>_<mode>.yaml)")
    p.add_argument("--as-trial-dir", type=Path,
                   help="rwp simulate --as-trial results (<set>/<law>.json): simulation scored as the trials")
    p.add_argument("--out", type=Path, default=Path("reports"), help="report folder")
    p.add_argument("--friction", type=Path, help="identified friction (rwp fit friction's JSON)")
    p.add_argument("--motor", type=Path, help="identified motor (rwp fit motor's JSON)")
    p.add_argument("--estimate-eval", type=Path, help="rwp estimate evaluate's JSON (the estimator section)")
    p.add_argument("--raw-meta", type=Path, action="append", default=[],
                   help="a capture's sidecar (*.meta.json) for the provenance table (repeatable)")
    p.add_argument("--firmware-timing", type=Path, default=Path("data/processed/firmware_timing.json"),
                   help="benchmarks/bench_firmware.py --out result: adds the firmware section if present")
    p.add_argument("--previous-friction", type=Path,
                   help="the previous friction fit's JSON (default: params.yaml report.previous_fit.friction)")
    p.add_argument("--previous-motor", type=Path,
                   help="the previous motor fit's JSON (default: params.yaml report.previous_fit.motor)")
    p.add_argument("--previous-sim-dir", type=Path,
                   help="rwp simulate's folder of the retuned laws on the previous fit (the re-fit section)")
    p.add_argument("--model-evidence", type=Path, default=DEFAULT_ROOT / "model",
                   help="rwp model evidence's folder (errata evidence, the virtual rig's truth, quoted values)")
    p.add_argument("--smoothed", type=Path, default=DEFAULT_ROOT / "smoothed",
                   help="rwp estimate smooth's folder (the SMC trials' offline smoothed rate, Figs. 7-8)")
    p.add_argument("--estimate-figure", type=Path, default=DEFAULT_ROOT / "estimate_figure",
                   help="rwp estimate figure's folder (estimate_theta_dot.png/.pdf)")
    p.add_argument("--fit-figures", type=Path, default=DEFAULT_ROOT / "fit_figures",
                   help="rwp fit figures' folder (the drop and step fit figures)")
    p.add_argument("--lqr-dir", type=Path, help="the LQR stages' folder (sim/, sim_as_trial/, trial_lqr.json): "
                                                "the section setting our LQR beside the paper's laws")
    p.add_argument("--model-dir", type=Path, help="rwp export's folder (lqr.json: the LQR's design)")
    p.add_argument("--no-pdf", action="store_true", help="skip report.pdf")
    p.add_argument("--params", default=None, type=Path, metavar="FILE",
                   help="parameters file, read for report.previous_fit and cited (default: ./params.yaml)")
    p.add_argument("--overrides", dest="overrides_files", action="append", default=[], type=Path,
                   metavar="FILE", help="an override file the computing stages were run with: cited in the "
                                        "provenance (repeatable)")


def per_law(section: dict[str, Any]) -> dict[str, dict[str, Any]]:
    from pipeline.report.firmware import per_law as flatten

    return flatten(section)


def _firmware_section(path: Path | None) -> str:
    """The firmware timing section (pipeline.report.firmware) if ``path`` exists, else a note."""
    if path is None or not path.exists():
        return ("## Firmware timing\n\nNo firmware timing result (`firmware_timing` stage: needs avr-gcc "
                "and simavr, `firmware/install-deps.sh`).\n")
    from pipeline.report.firmware import markdown

    try:
        return markdown(json.loads(path.read_text()))
    except (ValueError, KeyError, TypeError) as exc:
        raise UserError(f"{path}: not a firmware timing result ({exc})") from None


def _inputs(args: argparse.Namespace) -> dict[str, Any]:
    """Load and check every input before anything is written (no partial report)."""
    if args.sim_root:
        sims = load_sim_sets(args.sim_root)
        if not sims:
            raise UserError(f"{args.sim_root}: no simulation set folders (ideal/, published/, ...)")
    elif args.sim_dir:
        sims = {"ideal": load_sim_set(args.sim_dir, "ideal")}
    else:
        raise UserError("give --sim-root (the simulation sets) or --sim-dir (one set)")
    timing = args.firmware_timing if args.firmware_timing and args.firmware_timing.exists() else None
    inp = {"sims": sims, "firmware_md": _firmware_section(timing),
           "firmware": read_json(timing) if timing else None,
           "trials": load_trial_sets(args.trial_dir) if args.trial_dir else {},
           "as_trial": load_as_trial_sets(args.as_trial_dir) if args.as_trial_dir else {},
           "tunes": load_tunes(args.tune_dir) if args.tune_dir else {},
           "evaluation": read_json(args.estimate_eval) if args.estimate_eval else None}
    inp["evidence"] = load_model_evidence(args.model_evidence)
    inp["smoothed"] = _smoothed_by_set(inp["trials"], load_smoothed(args.smoothed) if inp["trials"] else {})
    return inp


def _smoothed_by_set(trials, series) -> dict[str, list]:
    """Per trial set, the SMC recordings' smoothed series in the recordings' order (None where there is none)."""
    out = {}
    for name, ts in trials.items():
        res = ts.results.get("smc")
        if res:
            paths = [Path(".") / rep["processed"] for rep in res["repeats"] if (Path(".") / rep["processed"]).exists()]
            out[name] = [series.get(str(p)) for p in paths]
    return out


CAPTIONS = {
    "fig5_angle": "Fig. 5: pendulum angle",
    "fig6a_v_alpha": "Fig. 6a: voltage on the motor of wheel 1",
    "fig6b_v_beta": "Fig. 6b: voltage on the motor of wheel 2",
    "fig7_phase": "Fig. 7: the SMC's error configuration space",
    "fig8_sigma": "Fig. 8: the SMC's sliding function",
    "errata_angular_momentum": "Angular momentum about the pivot, no gravity or friction, both motors at 6 V: "
                               "conserved with the spin inertias, not with the paper's eq. 1",
    "estimate_theta_dot": "Rate estimators against the truth, on a closed-loop trial and a drop test: the kinematic "
                          "and the model-aided Kalman filters (causal, as the firmware runs them) and their RTS "
                          "smoothers (offline); the first difference drawn clipped to the axes",
    "comparison_tuned_vs_paper": "Paper gains against retuned, simulated trials against trials: ITAE and mean "
                                 "RMS voltage",
    "fig2_drop_fit": "Fig. 2: drop test, recorded and the identified model, residual below",
    "motor_step_fit": "Motor step, recorded and the first-order fit, residual below",
    "motor_step_band": "The identified motor's step response over the recording; below, the residual with "
                       "the fit's 95 % confidence band (the parameters' standard errors) and its 95 % prediction "
                       "band (the parameters and the residuals' noise)",
}


def _images(paths: list[Path], out: Path, source: str, extra: str = "", notes: Mapping[str, str] | None = None
            ) -> list[str]:
    """Markdown for each PNG in ``paths``: the image and a short caption ending with its source.

    ``notes`` maps a figure's stem to the text its caption function computed
    (:mod:`pipeline.report.figures`: the paper's words against ours), placed
    before the source.
    """
    lines = []
    for p in paths:
        if p.suffix != ".png":
            continue
        cap = next((c for k, c in CAPTIONS.items() if p.stem.startswith(k)), p.stem)
        note = (notes or {}).get(p.stem, "")
        lines += [f"![{p.stem}]({p.relative_to(out).as_posix()})", "",
                  f"*{cap}{extra}.{' ' + md_text(note) if note else ''} Source: {source}.*", ""]
    return lines


def _sources_table(raw_metas: Mapping[str, Path], sims, trials, as_sets, params_note: str,
                   fits: Mapping[str, Path | None], previous: Mapping[str, Path | None]) -> tuple[str, dict]:
    """The one provenance table: an id per source, which every caption cites."""
    ids: dict[str, str] = {}
    rows = []
    for name, path in raw_metas.items():
        ids[f"rec:{name}"] = f"R{len(ids) + 1}"
        rows.append((ids[f"rec:{name}"], f"{md_text(name)} recording", sections.capture_words(path)))
    for key, path in fits.items():
        if path:
            ids[f"fit:{key}"] = f"F{sum(k.startswith('fit:') for k in ids) + 1}"
            rows.append((ids[f"fit:{key}"], f"{key} fit", f"{md_code(path)} (sha256 `{sha256(path)[:12]}`)"))
    for key, path in previous.items():
        if path:
            ids[f"prev:{key}"] = f"F{sum(k.startswith(('fit:', 'prev:')) for k in ids) + 1}"
            rows.append((ids[f"prev:{key}"], f"previous {key} fit", f"{md_code(path)} (sha256 `{sha256(path)[:12]}`)"))
    for i, (name, ss) in enumerate(sims.items()):
        ids[f"sim:{name}"] = f"S{i + 1}"
        rows.append((ids[f"sim:{name}"], f"simulation, {SET_TITLE[name]}", sim_source(next(iter(ss.metas.values())))))
    first_note = None
    for i, (name, ts) in enumerate(as_sets.items()):
        ids[f"as:{name}"] = f"A{i + 1}"
        note = sections.as_trial_note({name: ts})
        said = "as A1" if note == first_note else note        # the same ensemble, one set's laws apart
        first_note = first_note or note
        rows.append((ids[f"as:{name}"], f"simulated trials, {SET_TITLE[name]}", said))
    for i, (name, ts) in enumerate(trials.items()):
        ids[f"trial:{name}"] = f"T{i + 1}"
        n = len(next(iter(ts.results.values()))["repeats"])
        rows.append((ids[f"trial:{name}"], f"trials, {SET_TITLE[name]}", f"{trial_source(ts)}, {n} repeats per law"))
    lines = ["## Sources", "", "Every table and figure cites these. Parameters: " + params_note + ".", "",
             "| id | what | where from |", "|:---|:---|:---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    return "\n".join(lines + [""]), ids


def _cite(ids: Mapping[str, str], *keys: str) -> str:
    got = [ids[k] for k in keys if k in ids]
    return ", ".join(got) if got else "see Sources"


def _trial_figures(ts, sims, fig_dir: Path, out: Path, ids, kind_word: str,
                   smoothed: list | None, band_deg: float) -> tuple[list[Path], list[str]]:
    """Figs. 5, 6a, 6b (every repeat) and 7, 8 (the simulation beside the trial) for one trial set."""
    runs_all = {law: recs for law, recs in ts.recordings.items() if recs}
    name = ts.name
    cite = _cite(ids, f"trial:{name}")
    paths = figures.fig5_panels(runs_all, kind_word, fig_dir / f"fig5_angle_trial_{name}")
    first = {law: recs[0] for law, recs in runs_all.items()}
    paths += figures.fig6_voltage(first, "alpha", "", fig_dir / f"fig6a_v_alpha_trial_{name}",
                                  mean_window_s=TRIAL_MEAN_S, inset_s=0.5)
    paths += figures.fig6_voltage(first, "beta", "", fig_dir / f"fig6b_v_beta_trial_{name}",
                                  mean_window_s=TRIAL_MEAN_S, inset_s=0.5)
    notes = {f"fig5_angle_trial_{name}": figures.fig5_caption(runs_all, band_deg),
             f"fig6a_v_alpha_trial_{name}": figures.fig6_caption(first, "alpha", band_deg),
             f"fig6b_v_beta_trial_{name}": figures.fig6_caption(first, "beta", band_deg)}
    md = _images(paths[:2], out, cite, f" ({kind_word} trials, every repeat: mean line, band min to max)", notes)
    md += _images(paths[2:], out, cite, f" ({kind_word}, repeat 1: raw PWM voltage faint, its 100 ms mean "
                                        "in the laws' styles; below: the first 0.5 s, 10 ms mean)", notes)
    numerical = sims.get("ideal" if name == "published" else name)
    if "smc" in first and numerical is not None and "smc" in numerical.runs:
        g = ts.results["smc"]["gains"]
        gamma, delta = float(g["gamma"]), float(g.get("delta", 0.1))
        exp = first["smc"].copy()
        exp["sigma_rad_s"] = exp["theta_dot_hat_rad_s"] + gamma * exp["theta_rad"]
        smooth = (smoothed or [None])[0]
        if smooth is not None:
            exp["theta_smooth_rad"] = smooth["theta_smooth_rad"].to_numpy()
            exp["theta_dot_smooth_rad_s"] = smooth["theta_dot_smooth_rad_s"].to_numpy()
            exp["sigma_smooth_rad_s"] = exp["theta_dot_smooth_rad_s"] + gamma * exp["theta_smooth_rad"]
        smc = figures.fig7_phase(numerical.runs["smc"], gamma, "", fig_dir / f"fig7_phase_{name}",
                                 smc_experimental=exp, kind_word=kind_word)
        smc += figures.fig8_sigma(numerical.runs["smc"], "", fig_dir / f"fig8_sigma_{name}",
                                  smc_experimental=exp, kind_word=kind_word, delta=delta)
        notes = {f"fig7_phase_{name}": figures.fig7_caption(numerical.runs["smc"], gamma, exp, kind_word),
                 f"fig8_sigma_{name}": figures.fig8_caption(numerical.runs["smc"], delta, exp, kind_word)}
        md += _images(smc, out, _cite(ids, f"sim:{numerical.name}", f"trial:{name}"), "", notes)
        paths += smc
    return paths, md


def _identified_tex(tab_dir: Path) -> None:
    """``identified_vs_paper.tex`` (booktabs) beside the identification section's CSV."""
    import pandas as pd

    df = pd.read_csv(tab_dir / "identified_vs_paper.csv")
    df = df[[c for c in ("parameter", "unit", "identified", "stderr", "paper", "truth") if c in df.columns]]
    write_text(tab_dir / "identified_vs_paper.tex",
               tables.to_latex(df, "Identified parameters (1 standard error) beside the paper's",
                               "tab:identified_vs_paper"))


def _kind(trials, raw_metas: Mapping[str, Path]) -> tuple[str, str]:
    """'virtual rig' or 'hardware', and the rig id, from the trials (else the recordings' sidecars)."""
    for ts in trials.values():
        src = next(iter(ts.results.values())).get("source", {})
        return ("virtual rig" if src.get("kind") == "virtual_rig" else "hardware"), str(src.get("rig_id", ""))
    for path in raw_metas.values():
        if path.exists():
            m = read_json(path)
            k = (m.get("source") or {}).get("kind")
            return ("virtual rig" if k == "virtual_rig" else "hardware"), str(m.get("rig_id", ""))
    return "virtual rig", ""


def _ident_rows(fits: Mapping[str, Any], evidence, kind_word: str, previous) -> tuple[list, bool, bool]:
    """The identification table's rows (against the truth, or the previous fit), and which it is against."""
    from pipeline.report import identification

    friction, motor = fits.get("friction"), fits.get("motor")
    truth = None
    if kind_word == "virtual rig" and evidence.truth is not None:
        truth = identification.truth_values(evidence.truth, wheels=(friction or {}).get("wheels", "free"),
                                            wheel=int((motor or {}).get("wheel", 2)))
    prev = identification.fitted(previous.get("friction"), previous.get("motor")) if any(previous.values()) else None
    return identification.table_rows(friction, motor, truth, prev), truth is not None, prev is not None


def _identification(args, R, fig_dir, tab_dir, out, ids) -> tuple[str, list[Path]]:
    """Truth (virtual rig) or previous fit (hardware) beside the identified values, and the fit figures."""
    from pipeline.report import identification
    from pipeline.report.fit_table import identification_section

    kind_word = R["kind_word"]
    friction, motor = R["fits"]["friction"], R["fits"]["motor"]
    fit_figs = copy_figures(args.fit_figures, None, fig_dir, "rwp fit figures, the sims stage")
    identification_section(args.friction, args.motor, fit_figs, tab_dir, out)
    _identified_tex(tab_dir)
    rows, truth, prev = R["ident_rows"], R["ident_truth"], R["ident_prev"]
    what = ("the virtual rig's truth, z = (identified − truth) / stderr" if truth else
            "the previous fit, z = (new − previous) / sqrt(stderr² + previous stderr²)" if prev else
            "no truth on hardware; z not computed")
    cap = f"Identification against {what}; the paper's values for reference only. Source: " + \
        _cite(ids, "fit:friction", "fit:motor", "prev:friction", "prev:motor")
    md = ["### Identification", "", identification.write_table(rows, cap, tab_dir)]
    notes = []
    if friction:
        notes.append(f"Friction: {md_text(friction['n_drops'])} drop test(s), wheels {md_text(friction['wheels'])} "
                     f"({md_text(friction.get('wheels_verdict', 'supported'))}), RMS residual {friction['rmse_deg']:.3g} deg "
                     f"over {md_text(friction['n_samples'])} samples"
                     + (f"; verdict **{md_text(friction['verdict'])}**: {md_text(friction.get('verdict_reason', ''))}"
                        if friction.get("verdict") else "") + ".")
        for c in friction.get("candidates") or []:
            notes.append(f"Friction candidate {md_text(c.get('model'))}: RMS {c.get('rmse_deg', float('nan')):.3g} deg, "
                         f"BIC {c.get('bic', float('nan')):.1f}.")
    if motor:
        notes.append(f"Motor: wheel {md_text(motor['wheel'])}, {len(motor.get('steps') or [])} step(s), RMS residual "
                     f"{motor['rmse_rad_s']:.3g} rad/s; K Kv = {motor['K_Kv']:.3f} (at most 1); Kt = Kv rest on the "
                     "rated no-load speed" + (f"; verdict **{md_text(motor['verdict'])}**: {md_text(motor.get('verdict_reason', ''))}"
                                              if motor.get("verdict") else "") + ".")
        notes += [f"Motor warning: {md_text(w)}." for w in motor.get("warnings") or []]
    notes.append("Uncertainties: 1 standard error (friction: with the residuals' correlation, Newey-West). "
                 "With free wheels the bearings' drag adds about 2 b to the rod's apparent Cv, and the truth "
                 "column shows that apparent value (docs/model.md section 3).")
    md += ["", *notes, ""]
    figs = list(fit_figs)
    src = lambda key: _cite(ids, key)  # noqa: E731
    for p in fit_figs:
        if p.suffix == ".png":
            md += _images([p], out, src("rec:drop" if p.stem.startswith("fig2") else "rec:step"), f" ({kind_word})")
    if motor:
        step_csv = Path((motor.get("sources") or [{}])[0].get("file", ""))
        frame = None
        if step_csv.is_file():
            from pipeline import recording

            frame = recording.read(step_csv).frame()
        band = identification.step_band_figure(motor, frame, fig_dir / "motor_step_band", kind_word)
        figs += band
        md += _images(band, out, _cite(ids, "fit:motor", "rec:step"), f" ({kind_word})",
                      {"motor_step_band": identification.step_band_caption(motor, frame)})
    return "\n".join(md), figs


def _previous_fit(args, raw) -> dict[str, Path | None]:
    """The previous fit's files: the command line's, else params.yaml ``report.previous_fit``."""
    cfg = ((raw.get("report") or {}).get("previous_fit") or {})
    out = {}
    for key in ("friction", "motor"):
        current = getattr(args, key)
        given = getattr(args, f"previous_{key}", None) or cfg.get(key) or ""
        path = Path(given) if given and current else None     # no current fit: nothing to compare
        if path is not None and not path.is_file():
            raise UserError(f"report.previous_fit.{key} = {given}: no such file")
        if path is not None and current and sha256(path) == sha256(current):
            path = None          # the previous fit is the current one: nothing was re-fitted
        out[key] = path
    return out


def run(args: argparse.Namespace) -> int:
    from pipeline.atomic_files import output_set
    from pipeline.report.loaders import read_yaml

    inp = _inputs(args)
    raw = read_yaml(Path(args.params or "params.yaml"))
    prev_paths = _previous_fit(args, raw)
    out: Path = args.out
    # every file of the report new, or every one as it was: written into a temporary folder
    # inside out/, then moved into place (metrics.json last); files it does not write stay
    with output_set(out) as tmp:
        n_figs, how = _write(args, inp, raw, prev_paths, tmp)
    pdf_note = ""
    if how is not None:
        pdf_note = ", report.pdf" + ("" if how == "weasyprint" else f" ({how})")
        if how != "weasyprint":
            print(f"rwp: warning: {out / 'report.pdf'} now holds only the tables and figures ({how}); "
                  "it replaces the full typeset PDF (`git checkout reports/report.pdf` brings the committed "
                  "one back; Debian's libpango-1.0-0 and libpangoft2-1.0-0 make the full one)", file=sys.stderr)
    print(f"report: {out / 'report.html'}, report.md{pdf_note}; {n_figs} figures, tables in {out / 'tables'}")
    return 0


def compute(args: argparse.Namespace, inp: dict[str, Any], prev_paths: Mapping[str, Path | None]) -> dict[str, Any]:
    """Every number the report shows, from the loaded inputs: nothing is drawn or written here.

    Returns the results by name: the sets' metrics (``sim_m``, ``trial_m``, ``as_m``), the paired
    comparisons (``pairs``, ``steps``, ``power``), simulation against the trials at the same start
    (``agree``), the paper's claims (``claims``) and the headline findings (``found``).
    """
    from pipeline.report import claims as claims_mod
    from pipeline.report import findings as fnd
    from pipeline.report import paired, stats
    from pipeline.report.loaders import add_settling
    from pipeline.report.tables import PUBLISHED

    sims, trials, as_sets, evidence = inp["sims"], inp["trials"], inp["as_trial"], inp["evidence"]
    values = evidence.values
    raw_metas = {Path(p).name.removesuffix(".meta.json"): Path(p) for p in args.raw_meta}
    kind_word, rig_id = _kind(trials, raw_metas)
    fits = {"friction": read_json(args.friction) if args.friction else None,
            "motor": read_json(args.motor) if args.motor else None}
    previous = {k: read_json(v) if v else None for k, v in prev_paths.items()}
    quantum_deg = float(np.degrees(values["sensor.rad_per_count"]))
    noise = float((fits["friction"] or {}).get("adc_noise_counts", values["sensor.noise_counts"]))
    band = stats.settle_band_deg(quantum_deg, noise)
    sim_m = {name: sim_metrics(ss) for name, ss in sims.items()}
    for name, ss in sims.items():
        add_settling(sim_m[name], {law: [df] for law, df in ss.runs.items()}, band)
    trial_m = {name: trial_metrics(ts) for name, ts in trials.items()}
    for name, ts in trials.items():
        add_settling(trial_m[name], ts.recordings, band)
    as_m = {name: trial_metrics(ts) for name, ts in as_sets.items()}
    ident_rows, ident_truth, ident_prev = (_ident_rows(fits, evidence, kind_word, previous)
                                           if args.friction or args.motor else (None, False, False))
    unpaired: list[str] = []
    pairs = {"trial": paired.law_pairs(trials, unpaired), "sim": paired.law_pairs(as_sets, unpaired)}
    step_rows = paired.steps(as_sets, trials, unpaired)
    for why in unpaired:          # a series run from other seeds or starts: no paired difference for it
        print(f"rwp: warning: not paired, left out of the paired comparisons: {why}", file=sys.stderr)
    power = paired.power(as_sets, PUBLISHED)
    found = fnd.findings(trials=trials, trial_m=trial_m, sim_m=sim_m, as_m=as_m, agreement={},
                         ident=ident_rows, fits=fits, source_kind=kind_word, rig_id=rig_id,
                         smoothed=inp["smoothed"])
    R = {"kind_word": kind_word, "rig_id": rig_id, "fits": fits, "previous": previous, "values": values,
         "quantum_deg": quantum_deg, "noise_counts": noise, "band": band, "sim_m": sim_m, "trial_m": trial_m,
         "as_m": as_m, "ident_rows": ident_rows, "ident_truth": ident_truth, "ident_prev": ident_prev,
         "pairs": pairs, "power": power, "steps": step_rows,
         "agree": paired.sim_vs_trial(as_sets, trials, quantum_deg), "found": found,
         "hold_deg": float(evidence.operator.get("trial_hold_deg", values["sim.theta0_deg"])),
         "jitter_deg": float(evidence.operator.get("jitter_deg", 0.0)), "raw_metas": raw_metas,
         "n_as_trial": next((len(r.get("repeats") or []) for ts in as_sets.values() for r in ts.results.values()),
                            None),
         "power_smc_pd": next((r["pairs_needed"] for r in power if (r["better"], r["worse"], r["index"])
                               == ("smc", "pd", "iae")), None),
         "params_note": f"{md_code(args.params)} (sha256 `{sha256(args.params)[:12]}`)" + "".join(
             f", overrides {md_code(p)}" for p in args.overrides_files)}
    first_tune = next(iter((inp["tunes"].get("tuned") or {}).values()), {})
    R["tune_draws"] = (first_tune.get("draws") or {}).get("validation") or {}
    R["trial_sets"], R["as_trial_sets"] = list(trials), list(as_sets)
    R["claims"] = claims_mod.claims(trial_m=trial_m, sim_m=sim_m, trial_pairs=pairs["trial"],
                                    sim_pairs=pairs["sim"], sliding=found.get("sliding") or {}, trials=trials,
                                    quantum_deg=quantum_deg)
    return R


FIGURE_SETS = ("published", "tuned")   # the trial sets whose Figs. 5-8 the report draws (the others: tables)


def _results_tables(R: Mapping[str, Any], ids: Mapping[str, str], tab_dir: Path) -> list[str]:
    """Tables 1-2 (the trials beside the simulated trials in the text; every simulation set in tables/)."""
    sim_cite = _cite(ids, *[f"sim:{n}" for n in R["sim_m"]])
    sim_sources = {f"sim, {SET_SHORT[name]}": m for name, m in R["sim_m"].items()}
    for t in ("table1", "table2"):      # the simulation's tables: reports/tables only
        tables.write_table(t, sim_sources, f"simulation (true angle). Source: {sim_cite}", tab_dir, f"{t}_simulation")
    body: list[str] = []
    trial_sources = {}
    for name in FIGURE_SETS:
        if name in R["trial_m"]:
            trial_sources[f"trial, {SET_SHORT[name]}"] = R["trial_m"][name]
        if name in R["as_m"]:
            trial_sources[f"sim as trial, {SET_SHORT[name]}"] = R["as_m"][name]
    if trial_sources:
        cite = _cite(ids, *[f"trial:{n}" for n in FIGURE_SETS], *[f"as:{n}" for n in FIGURE_SETS])
        body += ["### Tables 1 and 2", "",
                 f"As the paper's came from its experiment: the measured (ADC) angle and the PWM voltages, mean ± "
                 f"standard deviation over the runs (3 trials, {R['n_as_trial']} simulated trials). Settling: the "
                 f"last time |θ| leaves {R['band']:.2f} deg (one code plus 2 noise sigmas). Every set, and the "
                 "simulations on the true angle: tables/table1_*.csv, table2_*.csv.", ""]
        frames = [tables.write_table(t, trial_sources, f"{R['kind_word']} trials and simulated trials. Source: "
                                     f"{cite}", tab_dir, f"{t}_trial")[0] for t in ("table1", "table2")]
        both = frames[0].merge(frames[1], on=["Controller", "Source"], how="left")
        body += [tables.write_frame(both, f"Tables 1 and 2 of the paper, ours beside its values: performance "
                                    f"indices and RMS voltages, {R['kind_word']} trials and simulated trials. "
                                    f"Source: {cite}", tab_dir, "tables12_trial"), ""]
    sections.after_recovery_section(R["trial_m"], R["as_m"], tab_dir)     # tables/after_recovery.*
    return body


def _unpublished_words(md: str) -> str:
    """What the paper leaves open, in one line: the values are in the methods, the table in tables/."""
    n = sum(ln.startswith("|") for ln in md.splitlines()) - 2
    return (f"### What the paper leaves open\n\n{n} values the paper does not publish (the SMC's boundary layer, "
            "the PID's gains and clamp, the controller rate, the rate estimate, the allocation, the pot's turns, "
            "the upright code, the initial angle, the indices' units, the record length), each with the value "
            "used here and why: tables/unpublished_parameters.csv.\n")


def _firmware_words(md: str) -> str:
    """The firmware section's text, its tables left to ``tables/firmware_timing.*`` (the page budget)."""
    lines = [ln for ln in md.replace("## Firmware", "### Firmware", 1).splitlines() if not ln.startswith("|")]
    head = [ln for ln in lines if ln.startswith(("###", "Source:"))]
    # the measurement, the link, the 1 kHz build and the verdict as one paragraph (the page budget)
    rest = [ln.strip() for ln in lines if ln.strip() and ln not in head]
    return "\n\n".join(head + [" ".join(rest + ["Cycles per law and estimator: tables/firmware_timing.csv."])]) + "\n"


def _without_images(md: list[str], stems: tuple[str, ...]) -> list[str]:
    """``md`` (as :func:`_images` writes it: image, blank, caption, blank) without the images named ``stems*``."""
    out, skip = [], 0
    for line in md:
        if skip:
            skip -= 1
            continue
        if line.startswith("![") and line[2:].startswith(stems):
            skip = 3
            continue
        out.append(line)
    return out


def _results(args, R: Mapping[str, Any], inp: Mapping[str, Any], ids: Mapping[str, str], out: Path
             ) -> tuple[list[str], list[Path], dict, dict | None]:
    """The results section's Markdown, its figures, the re-fit's findings and the LQR's metrics."""
    from pipeline.report import inference_md, lqr

    sims, trials = inp["sims"], inp["trials"]
    fig_dir, tab_dir = out / "figures", out / "tables"
    results: list[str] = ["## Results", ""]
    figs: list[Path] = []
    if args.friction or args.motor:
        ident_md, ident_figs = _identification(args, R, fig_dir, tab_dir, out, ids)
        # the step fit's figure is the band figure's upper panel: reports/figures only
        results.append("\n".join(_without_images(ident_md.split("\n"), ("motor_step_fit",))))
        figs += ident_figs
    refit = {}
    if any(R["previous"].values()):
        from pipeline.report import refit as refit_mod

        refit_md, refit = refit_mod.section(R["fits"], R["previous"], sims, args.previous_sim_dir, tab_dir, ids)
        results.append(refit_md)
    results.append(inference_md.claims_section(R["claims"], tab_dir))
    results += _results_tables(R, ids, tab_dir)
    results.append(inference_md.laws_section(R["pairs"]["trial"], R["pairs"]["sim"], R["power"], tab_dir))
    results.append(inference_md.steps_section(R["steps"], tab_dir))
    results.append(inference_md.sim_vs_trial_section(R["agree"], tab_dir))
    if "ideal" in sims:
        # drawn for reports/figures, not in the text: the paper's Figs. 5-6 are experimental, and the
        # simulation's curves are in Figs. 7-8 beside the trials
        figs += figures.fig5_angle(sims["ideal"].runs, "", fig_dir / "fig5_angle_simulation")
        figs += figures.fig6_voltage(sims["ideal"].runs, "alpha", "", fig_dir / "fig6a_v_alpha_simulation",
                                     inset_s=0.5)
        figs += figures.fig6_voltage(sims["ideal"].runs, "beta", "", fig_dir / "fig6b_v_beta_simulation",
                                     inset_s=0.5)
    for name in FIGURE_SETS:
        if name in trials:
            tf, tf_md = _trial_figures(trials[name], sims, fig_dir, out, ids, R["kind_word"],
                                       inp["smoothed"].get(name), R["band"])
            if name != "published":          # the retuned set's voltages: reports/figures (the page budget)
                tf_md = _without_images(tf_md, ("fig6a_", "fig6b_"))
            results += [f"### Figures: {SET_TITLE[name]}", ""] + tf_md
            figs += tf
    if trials:
        sections.comparison_section(R["sim_m"], R["trial_m"], tab_dir)          # tables/comparison_tuned_vs_paper.*
        # drawn for reports/figures (the steps table says what each change bought, paired, in the text)
        # like with like: the simulated trials scored on the measured angle, as the trials are
        groups = {f"sim as trial, {SET_SHORT[n]}": R["as_m"][n] for n in ("published", "tuned") if n in R["as_m"]}
        groups.update({f"trial, {SET_SHORT[n]}": R["trial_m"][n] for n in FIGURE_SETS if n in R["trial_m"]})
        figs += figures.comparison_bars(groups, "", fig_dir / "comparison_tuned_vs_paper")
    lqr_md, lqr_metrics = lqr.section(args.lqr_dir, args.model_dir, args.sim_root, args.trial_dir,
                                      args.as_trial_dir, tab_dir)
    results.append(lqr_md)
    return results, figs, refit, lqr_metrics


def _appendix(args, R: Mapping[str, Any], inp: Mapping[str, Any], prov_md: str, cost_md: str, out: Path
              ) -> tuple[list[str], list[Path], dict]:
    """The appendix's Markdown (sources, errata, estimator, tuning, firmware), its figures and the tuned
    laws' regions of attraction."""
    from pipeline.report import errata

    fig_dir, tab_dir = out / "figures", out / "tables"
    unpublished = _unpublished_words(sections.unpublished_section(inp["evidence"], tab_dir))
    ev = inp["evidence"].errata
    figs = errata.momentum_figure(inp["evidence"].momentum, fig_dir / "errata_angular_momentum", "")
    if (Path(args.estimate_figure) / "estimate_theta_dot.png").is_file():
        figs += copy_figures(args.estimate_figure, ("estimate_theta_dot",), fig_dir,
                             "rwp estimate figure, the sims stage")
        est_md = ["The estimators' rates against the truth: reports/figures/estimate_theta_dot.png.", ""]
    else:
        est_md = [f"No estimator figure (`rwp estimate figure --out-dir {args.estimate_figure}`, "
                  "the sims stage).", ""]
        print(f"rwp: warning: {args.estimate_figure}: no estimate_theta_dot.png; the report goes without the "
              "estimator figure", file=sys.stderr)
    design_md, roa = sections.design_section(inp["tunes"], tab_dir)
    sections.firmware_table(inp["firmware"], tab_dir)
    # the momentum figure shows what the evidence table says: reports/figures only
    errata_md = sections.errata_section(ev, [], tab_dir, R["values"], inp["tunes"])
    md = ["## Appendix", "", "Every table of this report, and those too long for it, is in `reports/tables/` "
          "(CSV, Markdown, LaTeX).", "", prov_md.replace("## Sources", "### Sources", 1),
          unpublished,
          errata_md.replace("## Model readings", "### Model readings", 1),
          sections.estimator_section(inp["evaluation"], est_md, tab_dir).replace("## The velocity", "### The velocity", 1),
          "### The tuning cost", "", cost_md, design_md, _firmware_words(inp["firmware_md"])]
    return md, figs, roa


def _write(args: argparse.Namespace, inp: dict[str, Any], raw: Mapping[str, Any],
           prev_paths: Mapping[str, Path | None], out: Path) -> tuple[int, str | None]:
    """Write the whole report under ``out`` (:func:`compute`, then each section presented); returns the
    figure count and how report.pdf was made (None: not made)."""
    from pipeline.report import inference_md

    R = compute(args, inp, prev_paths)
    prov_md, ids = _sources_table(R["raw_metas"], inp["sims"], inp["trials"], inp["as_trial"], R["params_note"],
                                  {"friction": args.friction, "motor": args.motor}, prev_paths)
    formula, cost_md = inference_md.cost_section(inp["tunes"], out / "tables")
    # the figures are drawn and written by child processes while the text goes on (the report's
    # costliest part: the PDFs' font subsets, the rasterising); the pages wait for the PNGs only, and
    # are typeset while the children write the figures' PDFs; all are on disk when the block ends
    with plotstyle.drawn_aside():
        appendix, app_figs, roa = _appendix(args, R, inp, prov_md, cost_md, out)
        results, figs, refit, lqr_metrics = _results(args, R, inp, ids, out)
        figs += app_figs
        how = _pages(args, R, inp, results, appendix, figs, refit, roa, lqr_metrics, formula, out)
    _pdfs_apart(out / "figures", out / "figures_pdf")
    return len(figs) // 2, how


def _pages(args, R: dict[str, Any], inp: Mapping[str, Any], results: list[str], appendix: list[str],
           figs: list[Path], refit: dict, roa: Mapping, lqr_metrics, formula: str, out: Path) -> str | None:
    """The metrics, ``report.md``, ``report.html`` (once the figures' PNGs are written) and ``report.pdf``;
    how report.pdf was made (None: not made)."""
    from pipeline.report import paper

    shown = {ln.split("](", 1)[1].split(")", 1)[0] for part in results for ln in part.split("\n")
             if ln.startswith("![")}
    apart = sorted(p.name for p in figs if p.suffix == ".png" and p.relative_to(out).as_posix() not in shown)
    if apart:   # named in the appendix's opening paragraph (a heading of its own costs the PDF a page)
        appendix[2] += (" Figures drawn but not in the text, in `reports/figures/` (PDF in `reports/figures_pdf/`): "
                        + ", ".join(apart) + ".")
    if refit:
        R["found"]["refit"] = refit
    md = [paper.title_page(R), paper.abstract(R), paper.methods(R, formula), *results,
          paper.discussion(R), paper.conclusions(R, R["claims"]), paper.references(), *appendix]
    _write_metrics(out, R, roa, inp["firmware"], lqr_metrics, inp["evidence"].errata)
    text = "\n".join(md)
    write_text(out / "report.md", text)
    from pipeline.report.html import render
    from pipeline.report.pdf import load_typesetter, write_pdf

    if not args.no_pdf:
        load_typesetter()          # while the last figures are drawn
    plotstyle.images_written()     # the page embeds the PNGs
    html_text = render(text, out, "2-RWP report")
    write_text(out / "report.html", html_text)
    if args.no_pdf:
        return None
    return write_pdf(out / "report.pdf", html_text, text, figs, out / "tables")


def _write_metrics(out: Path, R: Mapping[str, Any], roa: Mapping, firmware, lqr_metrics, ev) -> None:
    """``headline.json`` (DVC's metrics: a few numbers) and ``metrics.json`` (every number the tables show)."""
    from pipeline.report.headline import headline

    write_json(out / "headline.json", headline(R["trial_m"], R["ident_rows"]))
    write_json(out / "metrics.json", {
        "simulation": R["sim_m"], "trial": R["trial_m"], "simulated_trial": R["as_m"],
        "paired": {"laws": R["pairs"], "steps": R["steps"], "power": R["power"]},
        "trial_agreement": R["agree"], "claims": R["claims"], "summary": R["found"],
        "settle_band_deg": R["band"], "libraries": library_versions(),
        # the fits beside the truth or the previous fit: `dvc metrics diff` shows what a re-fit changed
        "identification": {r["parameter"]: {k: v for k, v in r.items() if k != "parameter"}
                           for r in R["ident_rows"] or []},
        "errata": ev,
        "region_of_attraction": {law: {k: d[k] for k in ("roa_deg", "physical_bound_deg")} for law, d in roa.items()},
        **({"firmware": {law: {k: r[k] for k in ("period_work_cycles_worst", "worst_fraction_at_500hz")}
                         for law, r in per_law(firmware["rate_500hz"]).items()}} if firmware else {}),
        **({"lqr": lqr_metrics} if lqr_metrics else {})})


def _pdfs_apart(fig_dir: Path, pdf_dir: Path) -> None:
    """The figures' PDFs (for LaTeX) in a folder of their own: ``reports/figures`` holds the images
    that ``dvc plots show`` renders, and it refuses a PDF."""
    pdf_dir.mkdir(parents=True, exist_ok=True)
    for path in sorted(fig_dir.glob("*.pdf")):
        os.replace(path, pdf_dir / path.name)
