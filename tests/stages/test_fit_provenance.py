"""The identification in the pipeline: the simulate stage on identified values, the report's table."""

from __future__ import annotations

import json

import pytest

from pipeline.cli import main
from pipeline.errors import UserError
from pipeline.stages.common import compose_params
from pipeline.stages.fit_provenance import identified_info
from pipeline.identify.figures import fit_figures
from pipeline.report.fit_table import identification_section, markdown_table, rows
from pipeline.model.params import load_params

from tests.paths import ROOT
PARAMS = str(ROOT / "params.yaml")


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    d = tmp_path_factory.mktemp("ident")
    raw = d / "raw"
    assert main(["synth", "--out-dir", str(raw), "--params", PARAMS]) == 0
    fr, mo = d / "friction.json", d / "motor.json"
    assert main(["fit", "friction", *sorted(map(str, raw.glob("drop_*.csv"))), "--out", str(fr),
                 "--params", PARAMS]) == 0
    assert main(["fit", "motor", *sorted(map(str, raw.glob("step_*.csv"))), "--out", str(mo),
                 "--params", PARAMS]) == 0
    return d, fr, mo


def test_identified_values_replace_the_papers_values(fitted):
    _, fr, mo = fitted
    paper = load_params(PARAMS)
    f, m = json.loads(fr.read_text()), json.loads(mo.read_text())
    composed = compose_params(PARAMS, fr, mo)
    ident, info = composed.params, identified_info(composed.params, composed.identified)
    assert (ident.friction.Cv, ident.friction.Cc) == (f["Cv"], f["Cc"])
    assert ident.plant.I_arm == pytest.approx(f["I"])          # wheels free: I is I_arm
    assert (ident.motor.Kt, ident.motor.Ra) == (m["Kt"], m["Ra"])
    assert paper.friction.Cv != f["Cv"]                         # params.yaml keeps the paper's
    assert info["files"]["friction"] == str(fr)


def test_simulate_runs_on_identified_values(fitted, tmp_path):
    _, fr, mo = fitted
    out = tmp_path / "sim"
    assert main(["simulate", "--controller", "smc", "--out-dir", str(out), "--friction", str(fr),
                 "--motor", str(mo), "--params", PARAMS]) == 0
    meta = json.loads((out / "smc.meta.json").read_text())
    f = json.loads(fr.read_text())
    assert meta["params"]["friction"]["Cv"] == f["Cv"]
    assert meta["identified"]["friction"]["Cv"] == f["Cv"]


def test_identified_vs_paper_table(fitted, tmp_path):
    _, fr, mo = fitted
    f, m = json.loads(fr.read_text()), json.loads(mo.read_text())
    table = {r["parameter"]: r for r in rows(f, m)}
    assert table["Cv"]["paper"] == 0.0031 and table["Cv"]["identified"] == f["Cv"]
    assert table["Cv"]["stderr"] == f["Cv_stderr"]
    assert table["Ra"]["paper"] == 1.06
    assert table["Cc"]["truth"] == 0.0085          # the sidecar's truth is shown
    figs = fit_figures(fr, mo, tmp_path / "figures")
    md = identification_section(fr, mo, figs, tmp_path / "tables", tmp_path)
    assert "identified vs paper" in md and markdown_table(rows(f, m)) in md
    assert "![fig2_drop_fit_1](figures/fig2_drop_fit_1.png)" in md
    assert (tmp_path / "tables" / "identified_vs_paper.csv").exists()
    assert sorted(p.name for p in figs if p.suffix == ".png") == [
        "fig2_drop_fit_1.png", "fig2_drop_fit_2.png", "fig2_drop_fit_3.png", "motor_step_fit.png"]


def test_fit_figures_refuse_a_recording_changed_since_the_fit(fitted, tmp_path):
    d, fr, mo = fitted
    f = json.loads(fr.read_text())
    f["sources"][0]["sha256"] = "0" * 64
    stale = tmp_path / "stale.json"
    stale.write_text(json.dumps(f))
    with pytest.raises(UserError, match="changed since the fit"):
        fit_figures(stale, None, tmp_path / "figures")
