"""``rwp report`` on the pipeline's outputs: tables agree with metrics.json and with their sources.

Needs ``dvc repro`` (or a copy of data/processed) first; skipped otherwise.
The report is built once per session into a temporary folder.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from pipeline.precision import RESULT_DIGITS, STDERR_DIGITS
from pipeline.model import evidence as errata
from pipeline.report.build import FIGURE_SETS
from pipeline.report.loaders import SET_SHORT
from pipeline.report.tables import PUBLISHED, PUBLISHED_LABEL, ROW_NAME, TABLES
from tests import inprocess

from tests.paths import ROOT
PROC = ROOT / "data" / "processed"
NEEDED = [PROC / "sim" / "ideal" / "smc.meta.json", PROC / "trial" / "tuned_smc.json",
          PROC / "tune" / "smc_tuned.yaml", PROC / "friction.json", PROC / "motor.json",
          PROC / "sim_as_trial" / "tuned" / "smc.json", PROC / "report_inputs" / "model" / "evidence.json",
          PROC / "report_inputs" / "smoothed" / "index.json",
          PROC / "report_inputs" / "estimate_figure" / "estimate_theta_dot.png",
          PROC / "report_inputs" / "fit_figures" / "motor_step_fit.png"]
# The Markdown prints 4 decimals: a printed value is within half a unit of the last digit.
PRINTED = 0.5e-4


def _report_args(out: Path) -> list[str]:
    p = "data/processed"
    return ["report", "--sim-root", f"{p}/sim", "--trial-dir", f"{p}/trial",
            "--tune-dir", f"{p}/tune", "--friction", f"{p}/friction.json", "--motor", f"{p}/motor.json",
            "--estimate-eval", f"{p}/estimate_eval.json", "--overrides", f"{p}/estimator.json",
            "--as-trial-dir", f"{p}/sim_as_trial",
            "--raw-meta", "data/raw/pipeline/drop.meta.json", "--no-pdf", "--out", str(out)]


@pytest.fixture(scope="session")
def report(tmp_path_factory) -> Path:
    missing = [str(p.relative_to(ROOT)) for p in NEEDED if not p.exists()]
    if missing:
        pytest.skip(f"pipeline outputs missing ({missing[0]}, ...): run `dvc repro` first")
    out = tmp_path_factory.mktemp("report")
    r = inprocess.rwp(*_report_args(out), cwd=ROOT)
    assert r.returncode == 0, r.stderr
    return out


def _md_table(path: Path) -> pd.DataFrame:
    """The Markdown table in ``path`` as strings (caption and rule lines dropped)."""
    rows = [ln.strip().strip("|").split("|") for ln in path.read_text().splitlines() if ln.startswith("|")]
    head, body = rows[0], rows[2:]
    return pd.DataFrame([[c.strip() for c in r] for r in body], columns=[c.strip() for c in head])


@pytest.mark.parametrize("kind", ["simulation", "trial"])
@pytest.mark.parametrize("table,keys", [("table1", ("iae", "itae")), ("table2", ("rms_v_alpha", "rms_v_beta"))])
def test_tables_agree_with_metrics_json(report, kind, table, keys):
    metrics = json.loads((report / "metrics.json").read_text())[kind]
    csv = pd.read_csv(report / "tables" / f"{table}_{kind}.csv").set_index(["Controller", "Source"])
    md = _md_table(report / "tables" / f"{table}_{kind}.md").set_index(["Controller", "Source"])
    prefix = "sim" if kind == "simulation" else "trial"
    checked = 0
    for set_name, by_law in metrics.items():
        if kind == "trial" and set_name not in FIGURE_SETS:
            continue                  # the trials' tables show the sets the text draws (the rest: paired tables)
        for law, m in by_law.items():
            row = (ROW_NAME[law], _source(law, f"{prefix}, {SET_SHORT[set_name]}"))
            for key in keys:
                col = _label(key)
                assert csv.loc[row, col] == pytest.approx(m[key], rel=1e-12)
                cell = md.loc[row, col]
                assert abs(float(cell.split("±")[0]) - m[key]) <= PRINTED
                if kind == "trial":
                    assert csv.loc[row, col + " std"] == pytest.approx(m[f"{key}_std"], rel=1e-12)
                    assert abs(float(cell.split("±")[1]) - m[f"{key}_std"]) <= PRINTED
                checked += 1
    assert checked >= 2 * len(keys) * 3
    # the published values close each controller's group, labelled as the paper's experiment
    for law in ("smc", "pd", "pid"):
        for key in keys:
            assert csv.loc[(ROW_NAME[law], PUBLISHED_LABEL), _label(key)] == PUBLISHED[law][key]


def _source(law: str, label: str) -> str:
    """A table's source label for ``law``: the PID's "paper gains" are ours (the paper publishes none)."""
    return label.replace("paper gains", "our gains") if law == "pid" else label


def _label(key: str) -> str:
    """The column label Tables 1-2 give ``key`` ('IAE [deg s]')."""
    return {k: label for _, cols in TABLES.values() for k, label in cols}[key]


def test_metrics_json_carries_the_stage_outputs(report):
    """metrics.json holds the trial summaries and simulation metas unchanged (no recomputation)."""
    metrics = json.loads((report / "metrics.json").read_text())
    for set_name, by_law in metrics["trial"].items():
        for law, m in by_law.items():
            src = json.loads((PROC / "trial" / f"{set_name}_{law}.json").read_text())
            assert m["iae"] == src["summary"]["iae"]["mean"]
            assert m["repeats"] == len(src["repeats"])
    for set_name, by_law in metrics["simulation"].items():
        for law, m in by_law.items():
            src = json.loads((PROC / "sim" / set_name / f"{law}.meta.json").read_text())
            assert m["itae"] == src["metrics"]["itae"]


def _runs(path: Path, key: str = "repeats") -> list[dict]:
    return json.loads(path.read_text())[key]


def test_the_laws_are_compared_paired_not_as_independent_means(report):
    """The report's SMC-PD comparison is the paired t on the repeats' differences (df = n - 1), not Welch's."""
    from scipy import stats as st

    laws = json.loads((report / "metrics.json").read_text())["paired"]["laws"]["trial"]["published"]
    smc = _runs(PROC / "trial" / "published_smc.json")
    pd_ = _runs(PROC / "trial" / "published_pd.json")
    assert [r["seed"] for r in smc] == [r["seed"] for r in pd_]          # the design pairs: same seeds, starts
    assert [r["theta0_deg"] for r in smc] == [r["theta0_deg"] for r in pd_]
    a, b = [r["iae"] for r in smc], [r["iae"] for r in pd_]
    c = laws["smc-pd:iae"]
    # written at STDERR_DIGITS significant digits: half a unit of the last is at most 5e-4 of the value
    rel = 0.5 * 10.0 ** (1 - STDERR_DIGITS)
    assert c["df"] == len(a) - 1 and c["mean"] == pytest.approx(np.mean(np.subtract(b, a)), rel=rel)
    assert c["p_t"] == pytest.approx(st.ttest_rel(b, a).pvalue, rel=rel)
    welch = st.ttest_ind(b, a, equal_var=False).pvalue
    assert abs(c["p_t"] - welch) > rel * welch          # an unpaired test would give another p


def test_sim_vs_trial_is_compared_at_the_same_start_one_test_per_group(report):
    """Each difference is the trials' mean against the simulation's line in the start code, at the
    trials' starts; V_alpha and V_beta (equal under equal-torque allocation) count once."""
    from pipeline.report import stats
    from pipeline.report.paired import start_code

    agreement = json.loads((report / "metrics.json").read_text())["trial_agreement"]
    q = 1.0546875          # one code of the 3-turn pot on the 10-bit ADC [deg]
    assert agreement
    for set_name, a in agreement.items():
        assert a["family"] == 6 and {r["group"] for r in a["rows"]} == {"angle error", "voltage"}
        for r in a["rows"]:
            sim = _runs(PROC / "sim_as_trial" / set_name / f"{r['law']}.json")
            tri = _runs(PROC / "trial" / f"{set_name}_{r['law']}.json")

            def value(run):
                return run["iae"] if r["metric"] == "iae" else 0.5 * (run["rms_v_alpha"] + run["rms_v_beta"])

            adj = stats.start_adjusted([start_code(x["theta0_deg"], q) * q for x in sim], [value(x) for x in sim],
                                       [start_code(x["theta0_deg"], q) * q for x in tri], [value(x) for x in tri])
            # the stage outputs are written at RESULT_DIGITS: the difference within that of its terms
            assert r["diff"] == pytest.approx(adj.diff, abs=10.0 ** (2 - RESULT_DIGITS))
            assert r["df"] == len(sim) - 2


def test_the_report_reads_as_a_paper_citing_the_reproduced_one(report):
    md = (report / "report.md").read_text()
    heads = re.findall(r"^## (.+)$", md, flags=re.M)
    assert heads[:3] == ["Abstract", "Methods", "Results"]
    assert heads.index("Discussion and limitations") < heads.index("Conclusions") < heads.index("References")
    title_page = md.split("## Abstract", 1)[0]
    assert "Trentin" in title_page and "Inverted Pendulum Nonlinear Controllers Using Two Reaction Wheels" in title_page
    assert "virtual rig" in title_page and "../shared" not in md
    abstract = md.split("## Abstract", 1)[1].split("\n## ", 1)[0].strip()
    sentences = re.split(r"(?<=\.)\s+(?=[A-Z])", abstract)
    assert len(sentences) == 5, sentences
    assert "SMC" in sentences[0] and "paired" in sentences[0]       # the main finding first
    discussion = md.split("## Discussion and limitations", 1)[1]
    assert discussion.lstrip().startswith("1. *An in-model test.*")   # the in-model test first
    assert not re.search(r"\bexperimental\b", title_page)


def test_identification_table_has_the_virtual_rigs_truth(report):
    df = pd.read_csv(report / "tables" / "identified_vs_truth.csv").set_index("parameter")
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    truth = params["virtual_rig"]["truth"]
    assert df.loc["Cc", "truth"] == pytest.approx(truth["friction"]["Cc"], rel=1e-12)
    # free wheels: the rod's apparent viscous friction carries twice the wheels' bearing drag
    assert df.loc["Cv", "truth"] == pytest.approx(truth["friction"]["Cv"] + 2 * truth["motor"]["b"], rel=1e-12)
    z = (df.loc["Cc", "identified"] - df.loc["Cc", "truth"]) / df.loc["Cc", "stderr"]
    # z from the table's own (written) values, the z itself written at RESULT_DIGITS significant digits
    assert df.loc["Cc", "z_vs_truth"] == pytest.approx(z, rel=0.5 * 10.0 ** (1 - RESULT_DIGITS))


def test_html_is_self_contained_and_shows_every_figure(report):
    html = (report / "report.html").read_text()
    assert not re.search(r'(src|href)="(https?:)?//', html), "the report must not need the network"
    srcs = re.findall(r'<img alt="[^"]*" src="([^"]+)"', html)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    pngs = sorted((report / "figures").glob("*.png"))
    md = (report / "report.md").read_text()
    apart = md.split("Figures drawn but not in the text", 1)[1].split("\n", 1)[0] if "not in the text" in md else ""
    shown = [p for p in pngs if f"]({p.relative_to(report).as_posix()})" in md]
    # every figure is in the text or named where it is; none twice
    assert len(srcs) == len(shown) and all(p in shown or p.name in apart for p in pngs)
    for png in pngs:
        # the print copies live apart from the PNGs (DVC's plots folder holds the PNGs only)
        assert (report / "figures_pdf" / f"{png.stem}.pdf").exists(), f"{png.name}: no PDF for the PNG"
    for tex in (report / "tables").glob("*.tex"):
        assert r"\toprule" in tex.read_text() and tex.with_suffix(".csv").exists()
    for section in ("Sources", "Model readings", "The tuning cost", "The laws compared in pairs",
                    "What each change bought", "Simulation against the trials, at the same start", "Firmware"):
        assert section in html


def test_every_figure_and_table_names_its_source(report):
    md = (report / "report.md").read_text()
    for cap in re.findall(r"^\*\*(Table [12]\..*)\*\*$", md, flags=re.M):
        assert "Source:" in cap
    from pipeline.vrig.python_firmware import RigConfig

    version = ".".join(str(v) for v in RigConfig.__dataclass_fields__["fw"].default)
    assert "virtual rig" in md and f"firmware {version}" in md   # the version the rig reported


def test_a_broken_trial_result_is_refused_without_partial_output(tmp_path):
    trial = tmp_path / "trial"
    trial.mkdir()
    (trial / "tuned_smc.json").write_text('{"controller": "smc"}')
    sim = ROOT / "data" / "processed" / "sim"
    if not (sim / "ideal").exists():
        pytest.skip("pipeline outputs missing: run `dvc repro` first")
    out = tmp_path / "rep"
    r = inprocess.rwp("report", "--sim-root", str(sim),
                        "--trial-dir", str(trial), "--out", str(out), cwd=ROOT)
    assert r.returncode == 2 and "tuned_smc.json: not a trial result" in r.stderr
    assert "Traceback" not in r.stderr and not out.exists()


def test_errata_evidence_separates_the_readings(params):
    ev = errata.evidence(params)
    # lagrange: L conserved to RK4 round-off (500 steps of ~1e-16 relative each)
    assert ev["lagrange"]["momentum_drift_rel"] < 1e-12
    # paper: the drift is of the order of the wheels' own momentum, not round-off
    assert ev["paper"]["momentum_drift_rel"] > 1.0
    pl = params.plant
    expected = (pl.Io1 / pl.J1 + pl.Io2 / pl.J2) / 2.0  # the paper's k1 + k2 over lagrange's 1 + 1
    assert ev["paper_over_lagrange_torque"]["ratio"] == pytest.approx(expected, rel=1e-12)
    assert ev["lagrange"]["stall_over_G"] < 1.0 < ev["paper"]["stall_over_G"]
    assert np.isclose(ev["lagrange"]["stall_torque_on_rod_Nm"], 2 * params.motor.stall_torque)
