"""The report's LQR section (pipeline/report/lqr.py): it reads the stages' files only, labels the LQR as
ours, sets it beside the paper's laws setting by setting, and says which inputs are missing."""

from __future__ import annotations

import json

import pytest

from pipeline.control.lqr import design
from pipeline.report import lqr as section
from pipeline.report.loaders import SET_SHORT
from tests.conftest import with_overrides


def _write(path, obj):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj))


def _summary(iae, itae, v):
    return {k: {"mean": m, "std": 0.1 * m, "n": 3} for k, m in
            (("iae", iae), ("itae", itae), ("rms_v_alpha", v), ("rms_v_beta", v + 0.1))}


@pytest.fixture
def outputs(tmp_path):
    """Stage outputs with distinct numbers per law and setting, so a row read from the wrong file shows."""
    d = design(with_overrides())
    _write(tmp_path / "model/lqr.json", {**d.to_dict(), "source": {"data_source": "virtual_rig", "model": "lagrange",
                                                                   "allocation": "equal_torque",
                                                                   "fits": {"friction": {}}}})
    sim = lambda base: {"iae": base, "itae": base + 1, "rms_v_alpha": base + 2, "rms_v_beta": base + 3}  # noqa: E731
    _write(tmp_path / "lqr/sim/ideal/metrics.json", {"lqr": sim(10.0)})
    _write(tmp_path / "lqr/sim/rig/metrics.json", {"lqr": sim(20.0)})
    _write(tmp_path / "lqr/sim_as_trial/lqr.json", {"summary": _summary(30.0, 31.0, 3.0)})
    _write(tmp_path / "lqr/trial_lqr.json", {"summary": _summary(40.0, 41.0, 4.0), "source": {"kind": "virtual_rig"}})
    for i, name in enumerate(("ideal", "paper", "tuned")):
        _write(tmp_path / f"sim/{name}/metrics.json", {law: sim(100.0 * (i + 1) + j) for j, law in
                                                         enumerate(("smc", "pd", "pid"))})
    for name in ("published", "tuned"):
        for j, law in enumerate(("smc", "pd", "pid")):
            _write(tmp_path / f"sim_as_trial/{name}/{law}.json", {"summary": _summary(500.0 + j, 1.0, 1.0)})
            _write(tmp_path / f"trial/{name}_{law}.json", {"summary": _summary(600.0 + j, 1.0, 1.0)})
    return tmp_path, d


def test_each_setting_puts_the_lqr_beside_the_paper_laws_from_their_own_files(outputs):
    root, d = outputs
    res = section.compute(root / "lqr", root / "model", root / "sim", root / "trial", root / "sim_as_trial")
    assert not res.missing and res.trial_kind == "virtual rig"
    by = {(r["setting"], r["law"], r["set"]): r for r in res.rows}
    assert by[("sim_ideal", "lqr", "designed weights")]["iae"] == 10.0
    assert by[("sim_rig", "lqr", "designed weights")]["rms_v_beta"] == 23.0
    assert by[("as_trial", "lqr", "designed weights")]["iae"] == 30.0
    assert by[("trial", "lqr", "designed weights")]["itae_std"] == pytest.approx(4.1)
    # the paper's laws: ideal sensing beside the ideal set only; the rig's sensing beside paper and retuned
    assert by[("sim_ideal", "pd", "paper gains, ideal sensing")]["iae"] == 101.0
    tuned = SET_SHORT["tuned"]
    assert {s for (st, law, s) in by if st == "sim_rig" and law == "pid"} == {SET_SHORT["paper"], tuned}
    assert by[("trial", "pid", tuned)]["iae"] == 602.0
    assert len(res.rows) == 4 + 3 + 6 + 6 + 6


def test_the_section_labels_the_lqr_as_ours_and_writes_its_table(outputs, tmp_path):
    root, d = outputs
    md, metrics = section.section(root / "lqr", root / "model", root / "sim", root / "trial",
                                  root / "sim_as_trial", tmp_path / "tables")
    assert "ours, not the paper's" in md and "LQR (ours)" in md
    assert f"{-d.gains[0]:.4g} N m/rad" in md and "(stable)" in md
    drift = max(z.real for z in d.poles_full)               # the wheels' slow mode, unstable without encoders
    assert "identification of the virtual rig recordings" in md and f"time constant of {1 / drift:.3g} s" in md
    for ext in ("csv", "md", "tex"):
        assert (tmp_path / "tables" / f"lqr_comparison.{ext}").is_file()
    assert metrics["indices"]["trial"]["iae"] == 40.0 and metrics["gains"]["k_theta"] == d.gains[0]


def test_missing_stage_outputs_are_named_and_no_design_means_no_section(outputs, tmp_path):
    root, _ = outputs
    (root / "lqr/trial_lqr.json").unlink()
    res = section.compute(root / "lqr", root / "model", root / "sim", root / "trial", root / "sim_as_trial")
    assert res.missing == [str(root / "lqr/trial_lqr.json")]
    assert "trial_lqr.json" in section.markdown(res, tmp_path / "t")
    (root / "model/lqr.json").unlink()
    assert section.section(root / "lqr", root / "model", None, None, None, tmp_path / "t") == ("", None)
