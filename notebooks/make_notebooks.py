"""Write the three notebooks (without outputs) with nbformat: ``python notebooks/make_notebooks.py``.

``00_quickstart`` walks a new user through the Python API (:mod:`pipeline.api`) on the
virtual rig; the others read the pipeline's outputs (after ``dvc repro``) through
:mod:`pipeline.report.loaders` and recompute no stage.
"""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

SETUP = """\
%matplotlib inline
import json
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from pipeline.report import loaders
from pipeline.plotstyle import RC, COLUMN_WIDTH_IN, HEIGHT_IN, LINE_STYLE, LABEL
plt.rcParams.update(RC)
ROOT = loaders.repo_root()
PROC = ROOT / "data" / "processed"
"""

NOTEBOOKS = {
    "00_quickstart.ipynb": [
        new_markdown_cell("# Quick start: from a rig to a fitted model and a trial\n\n"
                          "The Python API (`pipeline.api`) in a dozen cells: a drop test and a motor step on the "
                          "**virtual rig**, the friction and motor fits, a simulation on the identified model and a "
                          "trial on the rig. On hardware, give the serial port instead of `\"sim\"` "
                          "(`/dev/ttyACM0`, `COM3`); everything else stays the same. The captures are written as "
                          "`rwp capture` writes them, here under `notebooks/quickstart/` (git ignores it)."),
        new_code_cell("%matplotlib inline\n"
                      "from pipeline import api\n"
                      "params = api.load_params('../params.yaml')    # your rig's params.yaml (rwp init writes one)\n"
                      "where = dict(out_root='quickstart/raw', processed_root='quickstart/processed')"),
        new_markdown_cell("## Capture\n\nA drop test (the rod held 90 deg from upright, then released) and a "
                          "6 V step of wheel 2 with the rod clamped. `speed=0` runs the virtual rig as fast as the "
                          "host reads; a real rig runs in real time."),
        new_code_cell("with api.Rig('sim', params, speed=0, **where) as rig:\n"
                      "    print(rig)\n"
                      "    drop = rig.drop()\n"
                      "    step = rig.step(wheel=2, volts=6.0)\n"
                      "drop"),
        new_code_cell("drop.plot();"),
        new_markdown_cell("## Fit\n\nThe same fits as `rwp fit friction` and `rwp fit motor`: each states its "
                          "values with standard errors and a verdict (`good`, or `misfit` and why)."),
        new_code_cell("friction = api.fit_friction(drop, params)\n"
                      "friction"),
        new_code_cell("friction.plot();"),
        new_code_cell("motor = api.fit_motor(step, params=params)\n"
                      "motor"),
        new_markdown_cell("## Simulate and try it\n\nThe sliding-mode controller on the identified model from "
                          "10 deg, then on the rig itself (its firmware runs the law; the rod starts where it is "
                          "held)."),
        new_code_cell("run = api.simulate('smc', params, friction=friction, motor=motor, theta0_deg=10)\n"
                      "print(f'simulated: IAE {run.metrics.iae:.3g} deg s, RMS voltage {run.metrics.rms_v_alpha:.3g} V')\n"
                      "with api.Rig('sim', params, speed=0, **where) as rig:\n"
                      "    trial = rig.trial('smc', duration_s=10)\n"
                      "trial.plot();\n"
                      "trial"),
        new_markdown_cell("## Next\n\n`friction.write('friction.json')` and `motor.write('motor.json')` give the files "
                          "`rwp simulate --friction friction.json --motor motor.json` and `rwp tune` read; "
                          "`dvc repro` runs the whole pipeline (capture, fits, tuning, trials, report) on the "
                          "rig that `params.yaml` names."),
    ],
    "01_identification.ipynb": [
        new_markdown_cell("# Identification\n\nFriction from the drop test and the motor from the clamped-rod "
                          "step, as fitted by `rwp fit friction` and `rwp fit motor` (DVC stages `fit_friction`, "
                          "`fit_motor`). This notebook only reads their outputs."),
        new_code_cell(SETUP + 'loaders.require(ROOT, "data/processed/friction.json", "data/processed/motor.json",\n'
                      '                 "data/processed/drop/drop.csv")'),
        new_code_cell("friction = loaders.read_json(PROC / 'friction.json')\n"
                      "motor = loaders.read_json(PROC / 'motor.json')\n"
                      "drop_meta = loaders.read_json(PROC / 'drop' / 'drop.meta.json')\n"
                      "print('drop test source:', drop_meta.get('source', {}).get('kind'),\n"
                      "      '| firmware', drop_meta.get('firmware'), '| captured', drop_meta.get('started_utc'))\n"
                      "print('wheels:', friction['wheels'], '| RMS error', round(friction['rmse_deg'], 4), 'deg')"),
        new_markdown_cell("## Identified vs the paper (1 standard error)"),
        new_code_cell("from pipeline.report.fit_table import rows\n"
                      "table = pd.DataFrame(rows(friction, motor))\n"
                      "table[['parameter', 'unit', 'identified', 'stderr', 'paper', 'identified_minus_paper_rel']]"),
        new_markdown_cell("## The drop test (paper Fig. 2): recorded angle and the fitted model"),
        new_code_cell("from pipeline.identify.figures import drop_model_curve\n"
                      "from pipeline import recording\n"
                      "drop = recording.read(PROC / 'drop' / 'drop.csv', recording.DROP)\n"
                      "t, theta = drop['t_s'], drop['theta_rad']\n"
                      "d0 = friction['drops'][0]\n"
                      "model = drop_model_curve(friction, d0, t, friction.get('assumptions', {}).get('dt', 1e-3))\n"
                      "fig, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, HEIGHT_IN))\n"
                      "ax.plot(t - d0['t_release_s'], np.degrees(theta), color='0.6', lw=1.8, label='experimental')\n"
                      "ax.plot(t - d0['t_release_s'], np.degrees(model), 'k--', lw=0.9, label='numerical')\n"
                      "ax.set_xlabel('Time after release [s]'); ax.set_ylabel(r'$\\theta$ [deg]'); ax.legend()\n"
                      "assert np.isfinite(model).all()"),
        new_markdown_cell("## The motor step"),
        new_code_cell("print({k: motor[k] for k in ('K', 'tau', 'dead_time', 'Kt', 'Ra', 'b', 'K_Kv', 'drag_ratio')})\n"
                      "print('derived values rest on:', motor['assumption'])"),
    ],
    "02_control_design.ipynb": [
        new_markdown_cell("# Control design\n\nThe model readings (the errata evidence, from `pipeline.model`), "
                          "and the tuned gains against the paper's, as `rwp tune` wrote them "
                          "(`data/processed/tune/<law>_<mode>.yaml`)."),
        new_code_cell(SETUP + 'loaders.require(ROOT, "data/processed/tune/smc_tuned.yaml")'),
        new_markdown_cell("## Two readings of the paper's eq. 1\n\nWithout gravity and friction the angular "
                          "momentum about the pivot must stay constant; the stall torque on the rod must be "
                          "below `G` for a physical rig (docs/model.md section 2)."),
        new_code_cell("from pipeline.model.params import load_params\n"
                      "from pipeline.model import evidence as errata\n"
                      "params = load_params(ROOT / 'params.yaml')\n"
                      "pd.DataFrame({k: v for k, v in errata.evidence(params).items() if k in errata.READINGS}).T"),
        new_code_cell("fig, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, HEIGHT_IN))\n"
                      "for model, ls in (('lagrange', '-'), ('paper', '--')):\n"
                      "    run = errata.momentum_run(params, model)\n"
                      "    ax.plot(run.t_s, 1e3 * run.L_Nms, 'k' + ls, label=model)\n"
                      "ax.set_xlabel('Time [s]'); ax.set_ylabel('L [mN m s]'); ax.legend()"),
        new_markdown_cell("## Tuned vs paper gains: the tuning cost, its time and the region of attraction"),
        new_code_cell("tunes = loaders.load_tunes(PROC / 'tune')\n"
                      "rows = []\n"
                      "for law, t in tunes['tuned'].items():\n"
                      "    p = tunes['paper'][law]['cost']   # the paper's gains, costed on the same draws\n"
                      "    for which, cost in (('paper_gains_raw_fd', p['paper_gains_raw_fd']),\n"
                      "                        ('paper_gains_tuned_estimator', p['tuned']), ('tuned', t['cost']['tuned'])):\n"
                      "        rows.append({'law': law, 'gains': which, **cost})\n"
                      "pd.DataFrame(rows).set_index(['law', 'gains'])[['cost', 'itae_mean', 'itae_worst', 'rms_v_mean', 'fell_fraction']]"),
        new_code_cell("pd.DataFrame({law: {**t['values'], **t['region_of_attraction'], 'search_s': t['search']['seconds']}\n"
                      "              for law, t in tunes['tuned'].items()}).T"),
    ],
    "03_results.ipynb": [
        new_markdown_cell("# Results\n\nTables 1 and 2 from simulation and from the trials (through the rig "
                          "protocol), the paper's published values beside them, and the trials' angle in the "
                          "style of the paper's Fig. 5. Read from `data/processed/sim` and `data/processed/trial`."),
        new_code_cell(SETUP + 'loaders.require(ROOT, "data/processed/sim/ideal/smc.meta.json",\n'
                      '                 "data/processed/trial/published_smc.json")'),
        new_code_cell("from pipeline.report.tables import build_table\n"
                      "sims = loaders.load_sim_sets(PROC / 'sim')\n"
                      "trials = loaders.load_trial_sets(PROC / 'trial', ROOT)\n"
                      "for name, ts in trials.items():\n"
                      "    print(name, ':', loaders.trial_source(ts))\n"
                      "trial_m = {f'trial, {loaders.SET_SHORT[n]}': loaders.trial_metrics(ts) for n, ts in trials.items()}\n"
                      "sim_m = {f'sim, {loaders.SET_SHORT[n]}': loaders.sim_metrics(s) for n, s in sims.items()}"),
        new_markdown_cell("## Table 1 (trials): performance indices"),
        new_code_cell("build_table('table1', trial_m).set_index('Controller').round(4)"),
        new_markdown_cell("## Table 2 (trials): RMS voltages"),
        new_code_cell("build_table('table2', trial_m).set_index('Controller').round(4)"),
        new_markdown_cell("## The simulator run and scored as the trials are\n\n"
                          "`rwp simulate --as-trial` (stages `simulate_as_trial_*`): the operator's hold and "
                          "scatter, the ADC noise the drop fit found, the measured angle at the control rate, "
                          "against the trials; *z* = (trial - sim) / sqrt(std_sim^2 + std_trial^2)."),
        new_code_cell("as_trial = loaders.load_as_trial_sets(PROC / 'sim_as_trial')\n"
                      "rows = []\n"
                      "for name, ts in as_trial.items():\n"
                      "    a, b = loaders.trial_metrics(ts), loaders.trial_metrics(trials[name])\n"
                      "    for law in a:\n"
                      "        for key in ('iae', 'itae', 'rms_v_alpha'):\n"
                      "            spread = np.hypot(a[law][key + '_std'], b[law][key + '_std'])\n"
                      "            rows.append({'set': loaders.SET_SHORT[name], 'law': law, 'metric': key,\n"
                      "                         'sim as trial': a[law][key], 'trial': b[law][key],\n"
                      "                         'z': (b[law][key] - a[law][key]) / spread})\n"
                      "pd.DataFrame(rows).round(3)"),
        new_markdown_cell("## Tables 1 and 2 in simulation"),
        new_code_cell("build_table('table1', sim_m).set_index('Controller').round(4)"),
        new_code_cell("build_table('table2', sim_m).set_index('Controller').round(4)"),
        new_markdown_cell("## Fig. 5 from the trials (repeat 1 of each law)"),
        new_code_cell("fig, axes = plt.subplots(len(trials), 1, figsize=(COLUMN_WIDTH_IN, HEIGHT_IN * len(trials)),\n"
                      "                         sharex=True, squeeze=False)\n"
                      "for ax, (name, ts) in zip(axes[:, 0], trials.items()):\n"
                      "    for law in ('pd', 'smc', 'pid'):\n"
                      "        df = ts.recordings[law][0]\n"
                      "        style = dict(LINE_STYLE[law], markevery=max(1, len(df) // 25))\n"
                      "        ax.plot(df['t_s'], np.degrees(df['theta_rad']), label=LABEL[law], **style)\n"
                      "    ax.set_ylabel(r'$\\theta$ [deg]'); ax.set_title(loaders.SET_TITLE[name], fontsize=7)\n"
                      "axes[0, 0].legend(); axes[-1, 0].set_xlabel('Time [s]')"),
        new_markdown_cell("The same numbers are in `reports/metrics.json` (written by `rwp report`)."),
    ],
}


def main() -> None:
    for name, cells in NOTEBOOKS.items():
        nb = new_notebook(cells=cells, metadata={"kernelspec": {"name": "python3", "display_name": "Python 3",
                                                               "language": "python"}})
        nbformat.validate(nb)
        nbformat.write(nb, HERE / name)
        print(HERE / name)


if __name__ == "__main__":
    main()
