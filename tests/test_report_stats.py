"""The report's statistics and the sections built from them, on synthetic numbers (no pipeline outputs)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.report import findings, refit, stats


def test_difference_of_means_uses_each_mean_standard_error():
    # 3 trials against 32 simulations: the trials' own spread dominates, divided by sqrt(3)
    d = stats.difference(1.37, 0.27, 32, 1.78, 0.23, 3)
    assert d.se == pytest.approx(math.sqrt(0.27 ** 2 / 32 + 0.23 ** 2 / 3), rel=1e-12)
    assert d.z == pytest.approx(0.41 / d.se) and d.resolved


def test_sign_test_flags_eleven_of_twelve_as_a_bias_and_six_of_twelve_not():
    assert stats.sign_test([1.0] * 11 + [-1.0])["biased"]          # p = 0.0063
    assert not stats.sign_test([1.0] * 6 + [-1.0] * 6)["biased"]
    assert stats.sign_test([])["n"] == 0


def test_repeats_to_resolve_puts_the_difference_beyond_two_standard_errors():
    diff, sa, sb = 0.23, 0.5, 0.4
    n = stats.repeats_to_resolve(diff, sa, sb)
    se = lambda k: math.sqrt((sa ** 2 + sb ** 2) / k)  # noqa: E731
    assert diff > stats.RESOLVE_Z * se(n) and diff <= stats.RESOLVE_Z * se(n - 1)
    assert stats.repeats_to_resolve(0.0, 1.0, 1.0) is None


def test_ranking_is_unresolved_when_means_are_within_their_errors():
    means = {"smc": {"iae": 3.4, "iae_std": 0.4, "repeats": 3}, "pd": {"iae": 3.6, "iae_std": 0.7, "repeats": 3},
             "pid": {"iae": 9.0, "iae_std": 0.5, "repeats": 3}}
    r = stats.ranking(means, "iae")
    assert r["order"] == ["smc", "pd", "pid"] and not r["resolved"]
    assert not r["pairs"][0]["resolved"] and r["pairs"][1]["resolved"]
    assert r["pairs"][0]["repeats_needed"] > 3


def test_settling_band_is_never_narrower_than_one_code():
    q = 1.0546875   # one code of a 3-turn pot on a 10-bit ADC [deg]
    assert stats.settle_band_deg(q, 0.0) == q
    assert stats.settle_band_deg(q, 0.2) == pytest.approx(q * 1.4)
    t = np.arange(0, 10, 0.002)
    theta = 5 * np.exp(-t)           # leaves a 1.4 deg band at ln(5/1.4) s
    assert stats.settling_time(t, theta, 1.4) == pytest.approx(math.log(5 / 1.4), abs=0.002)
    assert stats.settling_time(t, np.full(t.size, 2.0), 1.4) == pytest.approx(t[-1])   # never settles
    assert stats.overshoot_deg(np.array([5.0, 1.0, -0.7, 0.2])) == pytest.approx(0.7)


def _fit(value: float, se: float) -> dict:
    return {"Cv": value, "Cv_stderr": se, "Cc": 0.0085, "Cc_stderr": 2e-5, "I": 0.0248, "I_stderr": 2e-6,
            "wheels": "free"}


def test_refit_of_a_rebuilt_rig_flags_a_significant_change_and_advises_retuning():
    """A synthetic rebuilt rig: Cv up by 30 standard errors, the retuned SMC's ITAE 25 % worse on it."""
    previous = {"friction": _fit(0.0043, 1e-5), "motor": None}
    new = {"friction": _fit(0.0046, 1e-5), "motor": None}
    rows = refit.parameter_rows(new, previous)
    cv = next(r for r in rows if r["parameter"] == "Cv")
    assert cv["z"] == pytest.approx(0.0003 / math.hypot(1e-5, 1e-5)) and cv["significant"] == "yes"
    assert next(r for r in rows if r["parameter"] == "Cc")["significant"] == "no"
    ctrl = [{"Controller": "Sliding modes", "IAE [deg s] change": 0.02, "ITAE [deg s²] change": 0.25,
             "RMS(V) [V] change": 0.0, "falls on new model": "no"}]
    retune, why = refit.advice(rows, ctrl)
    assert retune and "ITAE" in why
    same = refit.parameter_rows(previous, previous)
    assert not refit.advice(same, ctrl)[0]


def test_summary_degrades_without_the_newer_stages_keys():
    """No verdicts, no after-recovery metrics: those lines are absent, the rest is written."""
    base = {law: {"iae": v, "iae_std": 0.3, "itae": v, "itae_std": 0.3, "rms_v_alpha": 5.0, "rms_v_beta": 5.0,
                  "overshoot_deg": 3.9, "overshoot_deg_std": 0.6, "repeats": 3}
            for law, v in (("smc", 3.4), ("pd", 3.6), ("pid", 3.5))}
    f = findings.findings(trials={}, trial_m={"published": base}, sim_m={}, as_m={}, agreement={}, ident=None,
                          fits={"friction": {}, "motor": None}, source_kind="virtual rig", rig_id="VRIG-01")
    text = findings.summary(f, {"published": "paper gains"})
    assert "virtual rig VRIG-01" in text and "not resolved" in text
    assert "verdict" not in text.lower() and "after recovery" not in text.lower()
    with_new = {law: {**m, "relay_switches_per_s": 12.5, "rms_v_after_recovery": 1.2, "upright_code_frac": 0.8}
                for law, m in base.items()}
    f2 = findings.findings(trials={}, trial_m={"published": with_new}, sim_m={}, as_m={}, agreement={},
                           ident=None, fits={"friction": {"verdict": "misfit", "verdict_reason": "drag"}},
                           source_kind="hardware", rig_id="UNO-1")
    text2 = findings.summary(f2, {"published": "paper gains"})
    assert "misfit" in text2 and "relay switches 12.5/s" in text2 and "80%" in text2
    assert "hardware rig UNO-1" in text2
    assert "After recovery" in findings.conclusions(f2, {"published": "paper gains"})


def test_html_keeps_captions_with_their_figure_and_table_but_not_with_the_next_paragraph():
    from pipeline.report.html import keep_together

    body = ("<p><strong>Bold opening</strong> of a paragraph.</p>\n<ul><li>x</li></ul>\n"
            "<p><strong>Table 1. Indices</strong></p>\n<table><tr><td>1</td></tr></table>\n"
            '<p><img alt="f" src="f.png"></p>\n<p><em>Fig. 5: angle. Source: T1.</em></p>')
    out = keep_together(body)
    assert out.count('<div class="tab keep">') == 1 and "<p>Bold opening" not in out
    assert '<div class="tab keep"><p class="caption"><strong>Table 1. Indices</strong>' in out
    assert "<figure><img" in out and "<figcaption>Fig. 5: angle. Source: T1.</figcaption></figure>" in out
    assert out.startswith("<p><strong>Bold opening</strong>")


def test_refit_section_reads_both_models_indices_from_simulation_outputs(tmp_path):
    """The section compares the retuned laws' stored indices on the old and the new model; it simulates nothing."""
    import json

    from pipeline.report.loaders import SimSet

    def meta(iae, itae, v):
        return {"metrics": {"iae": iae, "itae": itae, "rms_v_alpha": v, "rms_v_beta": v, "fell": False}}

    old_dir = tmp_path / "previous"
    old_dir.mkdir()
    (old_dir / "smc.csv").write_text("t_s,theta_rad\n0,0\n")
    (old_dir / "smc.meta.json").write_text(json.dumps(meta(4.0, 16.0, 2.0)))
    new = SimSet("tuned", runs={"smc": None}, metas={"smc": meta(4.1, 20.0, 2.0)})
    previous = {"friction": _fit(0.0043, 1e-5), "motor": None}
    md, out = refit.section({"friction": _fit(0.0046, 1e-5), "motor": None}, previous, {"tuned": new}, old_dir,
                            tmp_path / "tables", {"fit:friction": "F1", "prev:friction": "F2", "sim:tuned": "S4"})
    row = out["controllers"][0]
    assert row["ITAE [deg s²] change"] == pytest.approx(0.25) and out["retune"]
    assert "Retuning advised" in md and (tmp_path / "tables" / "refit_parameters.csv").exists()


def test_identification_rows_show_quadratic_drag_and_truth_when_the_fit_has_them():
    from pipeline.report.identification import table_rows

    friction = {**_fit(0.0043, 1e-5), "model": "vcq", "Cq": 2e-4, "Cq_stderr": 1e-5, "paper": {"Cv": 0.0031},
                "verdict": "good"}
    rows = {r["parameter"]: r for r in table_rows(friction, None, {"Cv": 0.0043, "Cc": 0.0085, "Cq": 2.1e-4,
                                                                   "I": 0.0248})}
    assert rows["Cq"]["z_vs_truth"] == pytest.approx(-1.0)
    assert rows["Cv"]["paper"] == 0.0031 and rows["Cv"]["z_vs_truth"] == pytest.approx(0.0)
    plain = {r["parameter"] for r in table_rows(_fit(0.0043, 1e-5), None, None)}
    assert "Cq" not in plain      # a viscous + Coulomb fit has no Cq row


def test_after_recovery_table_appears_only_when_the_trials_carry_its_metrics(tmp_path):
    from pipeline.report.sections import after_recovery_section

    plain = {"published": {"smc": {"iae": 3.4, "iae_std": 0.3, "repeats": 3}}}
    assert after_recovery_section(plain, {}, tmp_path) == ""
    quiet = {"published": {"smc": {"iae": 3.4, "relay_switches_per_s": 12.0, "relay_switches_per_s_std": 1.5,
                                   "upright_code_frac": 0.8}}}
    md = after_recovery_section(quiet, {}, tmp_path)
    assert "12.0000 ± 1.5000" in md and "0.8000" in md and "RMS(V) after recovery" not in md
