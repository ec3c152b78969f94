"""``rwp`` runs from any folder: without ``params.yaml`` there, the defaults shipped in the package."""

from __future__ import annotations

import json

from pipeline import yamlio
from pipeline.cli import main
from pipeline.stages.common import PACKAGED_DEFAULTS
from pipeline.sim.synthetic import synth_drop
from tests.identify import cases
from tests.paths import ROOT


def test_the_packaged_defaults_are_the_projects_params():
    # params.yaml starts from the packaged file; after adding or changing a key in params.yaml,
    # `cp params.yaml pipeline/defaults.yaml` keeps a clone's `rwp` (any folder) on the same values
    assert yamlio.load(PACKAGED_DEFAULTS.read_text()) == yamlio.load((ROOT / "params.yaml").read_text()), \
        "pipeline/defaults.yaml differs from params.yaml: cp params.yaml pipeline/defaults.yaml"


def test_simulate_in_an_empty_folder_uses_and_names_the_packaged_defaults(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "--controller", "smc", "--duration", "1", "--json"]) == 0
    cfg = json.loads(capsys.readouterr().out)["config"]
    assert cfg["params_file"] == str(PACKAGED_DEFAULTS)
    assert cfg["params"]["control"]["smc"]["eta"] == yamlio.load(PACKAGED_DEFAULTS.read_text())["control"]["smc"]["eta"]


def test_a_params_file_in_the_folder_wins_over_the_defaults_and_params_over_both(tmp_path, monkeypatch, capsys):
    data = yamlio.load(PACKAGED_DEFAULTS.read_text())
    data["control"]["smc"]["eta"] = 7.5
    (tmp_path / "params.yaml").write_text(json.dumps(data))
    other = tmp_path / "other.yaml"
    data["control"]["smc"]["eta"] = 6.25
    other.write_text(json.dumps(data))
    monkeypatch.chdir(tmp_path)
    for argv, eta, name in ((["simulate"], 7.5, "params.yaml"), (["simulate", "--params", str(other)], 6.25, str(other))):
        assert main(argv + ["--controller", "smc", "--duration", "1", "--json"]) == 0
        cfg = json.loads(capsys.readouterr().out)["config"]
        assert cfg["params"]["control"]["smc"]["eta"] == eta and cfg["params_file"] == name


def test_fit_friction_from_a_folder_holding_only_recordings(tmp_path, monkeypatch, capsys):
    frame, _ = synth_drop(cases.truth_params(3.0, 0.3), seed=11, duration_s=20.0)
    frame.to_csv(tmp_path / "drop.csv", index=False)
    monkeypatch.chdir(tmp_path)
    assert main(["fit", "friction", "drop.csv", "--out", "f.json"]) == 0, capsys.readouterr().err
    out = json.loads((tmp_path / "f.json").read_text())
    assert out["params_file"] == str(PACKAGED_DEFAULTS) and out["Cv"] > 0
