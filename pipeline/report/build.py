"""``rwp report``: the paper's tables and figures from the pipeline's outputs.

Reads (never recomputes) the simulate, trial, tune, fit and estimate stages'
outputs and writes under the output folder: ``tables/`` (CSV, Markdown,
LaTeX booktabs), ``figures/`` (PNG, PDF), ``metrics.json`` (DVC metrics: every
number Tables 1-2 show), ``report.md``, a self-contained ``report.html`` and
``report.pdf`` (the same, typeset by WeasyPrint). Only the errata
evidence and the estimator figure are computed here, from the package, since
no stage stores them.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from pipeline.cliutil import add_params_args, load
from pipeline.errors import UserError
from pipeline.io import sha256, write_json, write_text
from pipeline.report import figures, sections, tables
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
    p.add_argument("--no-pdf", action="store_true", help="skip report.pdf")
    add_params_args(p)


def source_label(cfg: dict[str, Any]) -> str:
    """Short provenance of a simulated run (kept for callers of the first version)."""
    return sim_source(cfg)


def per_law(section: dict[str, Any]) -> dict[str, dict[str, Any]]:
    from pipeline.rig.firmware_report import per_law as flatten

    return flatten(section)


def _firmware_section(path: Path | None) -> str:
    """The firmware timing section (pipeline.rig.firmware_report) if ``path`` exists, else a note."""
    if path is None or not path.exists():
        return ("## Firmware timing\n\nNo firmware timing result (`firmware_timing` stage: needs avr-gcc "
                "and simavr, `firmware/install-deps.sh`).\n")
    from pipeline.rig.firmware_report import markdown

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
           "evaluation": read_json(args.estimate_eval) if args.estimate_eval else None,
           "params": load(args)}
    return inp


CAPTIONS = {
    "fig5_angle": "Paper Fig. 5: pendulum angle against time; - - - nonlinear PD, — sliding modes, -o- PID",
    "fig6a_v_alpha": "Paper Fig. 6a: voltage applied to the motor of reaction wheel 1; line styles as Fig. 5",
    "fig6b_v_beta": "Paper Fig. 6b: voltage applied to the motor of reaction wheel 2; line styles as Fig. 5",
    "fig7_phase": "Paper Fig. 7: the SMC's error configuration space; - - - numerical, — experimental, "
                  "-.- the desired sliding function",
    "fig8_sigma": "Paper Fig. 8: the SMC's sliding function; - - - numerical, — experimental",
    "errata_angular_momentum": "Angular momentum about the pivot without gravity or friction, both motors at "
                               "6 V: conserved in the lagrange reading, not in the paper's eq. 1",
    "estimate_theta_dot": "The velocity estimator: first difference, causal filters and smoother against the "
                          "truth, on a closed-loop trial and a drop test",
    "comparison_tuned_vs_paper": "Tuned vs paper gains, simulation vs trial: ITAE and mean RMS voltage per "
                                 "law (error bars: 1 std over the trial repeats)",
}


def _images(paths: list[Path], out: Path, source: str) -> list[str]:
    """Markdown for each PNG in ``paths``: the image and a caption naming its source and files."""
    lines = []
    for p in paths:
        if p.suffix != ".png":
            continue
        cap = next((c for k, c in CAPTIONS.items() if p.stem.startswith(k)), p.stem)
        lines += [f"![{p.stem}]({p.relative_to(out).as_posix()})", "",
                  f"*{cap}. Source: {source}. Files: `figures/{p.name}`, `figures/{p.stem}.pdf`.*", ""]
    return lines


def _trial_figures(ts, sims, fig_dir: Path, out: Path) -> tuple[list[Path], list[str]]:
    """Figs. 5, 6a, 6b (trials, repeat 1) and 7, 8 (numerical beside experimental) for one trial set."""
    src = trial_source(ts) + ", repeat 1"
    runs = {law: recs[0] for law, recs in ts.recordings.items() if recs}
    name = ts.name
    paths = figures.fig5_angle(runs, src, fig_dir / f"fig5_angle_trial_{name}")
    paths += figures.fig6_voltage(runs, "alpha", src, fig_dir / f"fig6a_v_alpha_trial_{name}",
                                  mean_window_s=TRIAL_MEAN_S)
    paths += figures.fig6_voltage(runs, "beta", src, fig_dir / f"fig6b_v_beta_trial_{name}",
                                  mean_window_s=TRIAL_MEAN_S)
    md = _images(paths, out, "trials on the " + src + "; Fig. 6: raw PWM voltage faint grey, its 100 ms "
                 "moving mean in the laws' line styles")
    numerical = sims.get("ideal" if name == "published" else name)
    if "smc" in runs and numerical is not None and "smc" in numerical.runs:
        gamma = ts.results["smc"]["gains"]["gamma"]
        exp = runs["smc"].copy()
        exp["sigma_rad_s"] = exp["theta_dot_rad_s"] + gamma * exp["theta_rad"]
        both = f"numerical: sim {numerical.name}; experimental: {src}"
        smc = figures.fig7_phase(numerical.runs["smc"], gamma, both, fig_dir / f"fig7_phase_{name}",
                                 smc_experimental=exp)
        smc += figures.fig8_sigma(numerical.runs["smc"], both, fig_dir / f"fig8_sigma_{name}",
                                  smc_experimental=exp)
        md += _images(smc, out, f"numerical: simulation set {numerical.name} "
                                f"({sim_source(numerical.metas['smc'])}); experimental: {src}")
        paths += smc
    return paths, md


def _identified_tex(tab_dir: Path) -> None:
    """``identified_vs_paper.tex`` (booktabs) beside the identification section's CSV."""
    import pandas as pd

    df = pd.read_csv(tab_dir / "identified_vs_paper.csv")
    df = df[[c for c in ("parameter", "unit", "identified", "stderr", "paper", "truth") if c in df.columns]]
    caption = ("Identified parameters (1 standard error) beside the paper's. Source: rwp fit friction / "
               "rwp fit motor on the captured drop and step tests")
    write_text(tab_dir / "identified_vs_paper.tex", tables.to_latex(df, caption, "tab:identified_vs_paper"))


def run(args: argparse.Namespace) -> int:
    inp = _inputs(args)
    sims, trials, params = inp["sims"], inp["trials"], inp["params"]
    out: Path = args.out
    fig_dir, tab_dir = out / "figures", out / "tables"
    md: list[str] = ["# Two-reaction-wheel pendulum: identification, control and trials", "",
                     "Every table and figure names its source. Published values are the paper's experimental "
                     "Tables 1-2 (units per model.md section 8: deg s, deg s^2, V), shown for reference, never "
                     "as a target. Sets: " + "; ".join(f"**{k}** = {v}" for k, v in SET_TITLE.items()) + ".", ""]
    params_note = f"`{args.params}` (sha256 `{sha256(args.params)[:12]}`)" + "".join(
        f", overrides `{p}`" for p in args.overrides_files)
    raw_metas = {Path(p).name.removesuffix(".meta.json"): Path(p) for p in args.raw_meta}
    md.append(sections.provenance(raw_metas, trials, params_note))

    figs: list[Path] = []
    if args.friction or args.motor:
        from pipeline.identify.report_section import identification_section

        ident_md, ident_figs = identification_section(args.friction, args.motor, fig_dir, tab_dir, out)
        md.append(ident_md)
        figs += ident_figs
        _identified_tex(tab_dir)

    from pipeline.report import errata

    ev = errata.evidence(params)
    ev_figs = errata.momentum_figure(params, fig_dir / "errata_angular_momentum",
                                     "pipeline.model.plant, open loop at 6 V, no gravity or friction")
    ev_src = "pipeline.model.plant (both readings), params.yaml masses, open loop, RK4 dt = 1 ms"
    md.append(sections.errata_section(ev, _images(ev_figs, out, ev_src), tab_dir, params.plant.G))
    figs += ev_figs

    from pipeline.estimate.figures import estimate_figure

    import matplotlib.pyplot as plt

    with plt.rc_context({"savefig.dpi": 300}):  # the estimator's own style leaves matplotlib's 100 dpi
        est_figs = estimate_figure(params, fig_dir, stem="estimate_theta_dot")
    est_src = ("pipeline.estimate on simulated recordings (virtual rig physics, 3-turn pot, 10-bit ADC, "
               "500 Hz), the tuned estimator noise of data/processed/estimator.json")
    md.append(sections.estimator_section(inp["evaluation"], _images(est_figs, out, est_src), tab_dir))
    figs += est_figs

    design_md, roa = sections.design_section(inp["tunes"], tab_dir)
    md.append(design_md)

    # ---- Tables 1-2: simulation (every set), then trials (as the paper's were from experiment)
    sim_m = {name: sim_metrics(ss) for name, ss in sims.items()}
    md += ["## Results in simulation", "",
           f"Sources: {sections.sim_note(sims)}. Initial angle 5 deg, 10 s.", ""]
    sim_sources = {f"sim, {SET_SHORT[name]}": m for name, m in sim_m.items()}
    for t in ("table1", "table2"):
        md += [tables.write_table(t, sim_sources, sections.sim_note(sims), tab_dir,
                                  f"{t}_simulation")[1], ""]
    if "ideal" in sims:
        ideal = sims["ideal"]
        src = sim_source(next(iter(ideal.metas.values()))) + ", paper gains"
        sim_figs = figures.fig5_angle(ideal.runs, src, fig_dir / "fig5_angle_simulation")
        sim_figs += figures.fig6_voltage(ideal.runs, "alpha", src, fig_dir / "fig6a_v_alpha_simulation")
        sim_figs += figures.fig6_voltage(ideal.runs, "beta", src, fig_dir / "fig6b_v_beta_simulation")
        md += ["The paper's numerical curves (ideal sensing, paper gains):", ""] + _images(sim_figs, out, src)
        figs += sim_figs

    trial_m = {name: trial_metrics(ts) for name, ts in trials.items()}
    as_m = {name: trial_metrics(ts) for name, ts in inp["as_trial"].items()}
    agreement: dict = {}
    if trials:
        md += ["## Results in trials (the rig protocol)", "",
               "Tables 1 and 2 from the trials, as the paper's were from experiment: the metrics of the "
               "measured (ADC) angle and the PWM voltages, mean ± standard deviation over the repeats. "
               "The simulations' indices use the true angle; a trial's use the measured one, which reads "
               "zero anywhere inside the upright ADC code (about ±0.5 deg), so a trial's ITAE misses the "
               "small parked residual that dominates a simulation's. "
               "Sources: " + "; ".join(f"{n}: {trial_source(ts)}" for n, ts in trials.items()) + ".", ""]
        trial_sources = {}
        for name, m in trial_m.items():
            trial_sources[f"trial, {SET_SHORT[name]}"] = m
            if name in as_m:
                trial_sources[f"sim as trial, {SET_SHORT[name]}"] = as_m[name]
        note = "; ".join(
            f"{SET_SHORT[n]}: {trial_source(ts)}, {len(next(iter(ts.results.values()))['repeats'])} repeats"
            for n, ts in trials.items())
        if as_m:
            note += "; sim as trial: " + sections.as_trial_note(inp["as_trial"])
        for t in ("table1", "table2"):
            md += [tables.write_table(t, trial_sources, note, tab_dir, f"{t}_trial")[1], ""]
        if as_m:
            agree_md, agreement = sections.agreement_section(as_m, trial_m, inp["as_trial"], tab_dir)
            md += ["### Simulation against the trials, scored alike", "", agree_md, ""]
        for name, ts in trials.items():
            tf, tf_md = _trial_figures(ts, sims, fig_dir, out)
            est = next(iter(ts.results.values())).get("estimator")
            md += [f"### Trials: {SET_TITLE[name]}", "",
                   f"Figs. 5 and 6 from repeat 1 of each law; Figs. 7 and 8 put the SMC trial (experimental, "
                   f"its rate from the rig's `{est}` estimate) beside the simulation (numerical). "
                   + ("With raw finite differences the rate jumps by one ADC step per sample (about 527 deg/s "
                      "at 500 Hz), so the experimental curves are clipped to the numerical range." if est == "fd"
                      else ""), ""] + tf_md
            figs += tf
        groups = {f"sim, {SET_SHORT[n]}": sim_m[n] for n in ("published", "tuned") if n in sim_m}
        groups.update({f"trial, {SET_SHORT[n]}": trial_m[n] for n in trials})
        first = next(iter(trials.values())).results
        rig = next(iter(first.values()))["source"]
        cmp_src = (f"simulation on the identified model; trials on {rig.get('kind', '?').replace('_', ' ')} "
                   f"{rig.get('rig_id', '')}, firmware {rig.get('firmware', '?')}; mean ± 1 std over repeats")
        cmp_figs = figures.comparison_bars(groups, cmp_src,
                                           fig_dir / "comparison_tuned_vs_paper")
        md += ["### Tuned vs paper gains, simulation vs trial", "",
               sections.comparison_section(sim_m, trial_m, tab_dir)] + _images(cmp_figs, out, cmp_src)
        figs += cmp_figs

    md += ["", inp["firmware_md"]]
    sections.firmware_table(inp["firmware"], tab_dir)
    write_json(out / "metrics.json", {"simulation": sim_m, "trial": trial_m, "simulated_trial": as_m,
                                      "trial_agreement": agreement,
                                      "errata": ev, "region_of_attraction": {
                                          law: {k: d[k] for k in ("roa_deg", "physical_bound_deg")}
                                          for law, d in roa.items()},
                                      **({"firmware": {law: {k: r[k] for k in (
                                          "period_work_cycles_worst", "worst_fraction_at_500hz")}
                                          for law, r in per_law(inp["firmware"]["rate_500hz"]).items()}}
                                         if inp["firmware"] else {})})
    text = "\n".join(md)
    write_text(out / "report.md", text)
    from pipeline.report.html import render

    with_toc = text.replace("\n## ", "\n**Contents**\n\n[TOC]\n\n## ", 1)  # the HTML's table of contents
    html_text = render(with_toc, out, "2-RWP report")
    write_text(out / "report.html", html_text)
    pdf_note = ""
    if not args.no_pdf:
        from pipeline.report.pdf import write_pdf

        how = write_pdf(out / "report.pdf", html_text, text, figs, tab_dir)
        pdf_note = ", report.pdf" + ("" if how == "weasyprint" else f" ({how})")
        if how != "weasyprint":
            print(f"rwp: warning: {out / 'report.pdf'} now holds only the tables and figures ({how}); "
                  "it replaces the full typeset PDF (`git checkout reports/report.pdf` brings the committed "
                  "one back; Debian's libpango-1.0-0 and libpangoft2-1.0-0 make the full one)", file=sys.stderr)
    print(f"report: {out / 'report.html'}, report.md{pdf_note}; {len(figs) // 2} figures, tables in {tab_dir}")
    return 0
