"""The report's statistics and the sections built from them, on synthetic numbers (no pipeline outputs)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.report import findings, refit, stats


def test_paired_difference_matches_scipys_paired_t_and_states_its_df():
    from scipy import stats as st

    a, b = [3.532, 2.889, 3.567], [3.766, 3.083, 3.970]       # the SMC and the PID, three repeats each
    p = stats.paired(a, b)
    ref = st.ttest_rel(b, a)
    assert p.df == 2 and p.t == pytest.approx(ref.statistic, rel=1e-12) and p.p_t == pytest.approx(ref.pvalue)
    q = st.t.ppf(0.975, 2)
    assert (p.ci_low, p.ci_high) == pytest.approx((p.mean - q * p.se, p.mean + q * p.se), rel=1e-12)
    # all three pairs one way: 2 of the 8 sign patterns are as extreme, the least 3 pairs allow
    assert p.p_flip == pytest.approx(0.25) and p.p_floor == pytest.approx(0.25) and not p.resolved
    assert stats.pairs_for_exact() == 6            # 2 / 2^6 = 0.031 < 0.05 <= 2 / 2^5


def test_sign_flip_p_counts_the_patterns_as_extreme_as_the_observed_one():
    # the 8 signed sums of (1, 2, 3) have |sum| 6, 4, 2, 0, 0, 2, 4, 6: as extreme as 6 (all one way) 2 of
    # 8; as extreme as |1 - 2 + 3| = 2, 6 of 8
    assert stats.sign_flip_p([1.0, 2.0, 3.0])[0] == pytest.approx(2 / 8)
    assert stats.sign_flip_p([1.0, -2.0, 3.0])[0] == pytest.approx(6 / 8)
    big = np.linspace(0.5, 1.5, 40)                        # every pair one way: p at the Monte Carlo floor
    p, how = stats.sign_flip_p(big)
    assert p == pytest.approx(1 / (stats.SIGN_FLIP_DRAWS + 1)) and "Monte Carlo" in how


def test_paired_design_resolves_what_an_unpaired_test_on_the_same_data_cannot():
    """The runs share a start whose spread dwarfs the laws' difference: only the pairing sees it."""
    from scipy import stats as st

    rng = np.random.default_rng(3)
    start = rng.normal(0.0, 1.0, 8)                  # each run's own start effect, shared by both laws
    a = 3.0 + start + rng.normal(0, 0.02, 8)
    b = a + 0.1 + rng.normal(0, 0.02, 8)
    assert st.ttest_ind(b, a, equal_var=False).pvalue > 0.5          # unpaired: nothing
    p = stats.paired(a, b)
    assert p.resolved and p.df == 7 and p.p_flip == pytest.approx(2 / 2 ** 8)


def test_pairs_for_power_reach_the_power_in_a_seeded_monte_carlo():
    effect, sd = 0.35, 0.46
    n = stats.paired_n_for_power(effect, sd)
    rng = np.random.default_rng(11)
    draws = 20000

    def rejected(k: int) -> float:
        from scipy import stats as st

        d = rng.normal(effect, sd, (draws, k))
        t = d.mean(axis=1) / (d.std(axis=1, ddof=1) / math.sqrt(k))
        return float(np.mean(np.abs(t) > st.t.ppf(1 - stats.ALPHA / 2, k - 1)))

    # 20000 draws: the rate's standard error is sqrt(0.8 * 0.2 / 20000) = 0.0028; 4 of them
    assert rejected(n) >= stats.POWER - 4 * 0.0028
    assert rejected(n - 1) < stats.POWER + 4 * 0.0028
    assert stats.paired_n_for_power(0.0, sd) is None


def test_the_comparison_at_the_same_start_removes_a_start_confound():
    """Trials that start higher, on the simulation's own line, differ unadjusted but not at the same start."""
    rng = np.random.default_rng(5)
    xs = rng.normal(5.0, 0.5, 32)
    ys = 1.0 + 0.6 * xs + rng.normal(0, 0.05, 32)
    xt = np.array([5.27, 5.27, 6.33])
    yt = 1.0 + 0.6 * xt
    adj = stats.start_adjusted(xs, ys, xt, yt)
    assert adj.df == 30 and adj.unadjusted > 5 * adj.se        # the raw difference is the start's
    assert abs(adj.t) < 2.0 and adj.slope == pytest.approx(0.6, abs=0.05)
    off = stats.start_adjusted(xs, ys, xt, yt + 0.5)
    assert off.diff == pytest.approx(0.5 + adj.diff) and off.p < 0.001


def test_holm_adjusts_step_down():
    assert stats.holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert stats.holm([0.5]) == [0.5]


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


def test_findings_degrade_without_the_newer_stages_keys():
    """No verdicts, no after-recovery metrics: those keys are absent, the rest is computed."""
    base = {law: {"iae": v, "iae_std": 0.3, "itae": v, "itae_std": 0.3, "rms_v_alpha": 5.0, "rms_v_beta": 5.0,
                  "overshoot_deg": 3.9, "overshoot_deg_std": 0.6, "repeats": 3}
            for law, v in (("smc", 3.4), ("pd", 3.6), ("pid", 3.5))}
    f = findings.findings(trials={}, trial_m={"published": base}, sim_m={}, as_m={}, agreement={}, ident=None,
                          fits={"friction": {}, "motor": None}, source_kind="virtual rig", rig_id="VRIG-01")
    assert "verdicts" not in f and "after_recovery" not in f and f["overshoot_deg"]["smc"]["mean"] == 3.9
    assert "ranking" not in f        # the laws are ranked paired (pipeline.report.paired), not from means
    with_new = {law: {**m, "relay_switches_per_s": 12.5, "rms_v_after_recovery": 1.2, "upright_code_frac": 0.8}
                for law, m in base.items()}
    f2 = findings.findings(trials={}, trial_m={"published": with_new}, sim_m={}, as_m={}, agreement={},
                           ident=None, fits={"friction": {"verdict": "misfit", "verdict_reason": "drag"}},
                           source_kind="hardware", rig_id="UNO-1")
    assert f2["verdicts"]["friction"]["verdict"] == "misfit"
    assert f2["after_recovery"]["published"]["smc"]["relay_switches_per_s"] == 12.5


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


def test_runs_pair_only_with_the_same_seeds_and_starts():
    from pipeline.report import paired

    a = [{"seed": s, "theta0_deg": 5.2734375, "iae": 3.0 + 0.1 * s} for s in (1, 2, 3)]
    b = [{**r, "iae": r["iae"] + 0.2} for r in a]
    c = paired.compare(a, b, "iae")
    assert c["df"] == 2 and c["mean"] == pytest.approx(0.2)
    other_seed = [{**r, "seed": r["seed"] + 10} for r in b]
    other_start = [{**r, "theta0_deg": 6.328125} for r in b]
    for runs, why in ((other_seed, "seed"), (other_start, "start")):
        assert why in paired.pairing(a, runs)
        with pytest.raises(ValueError, match="not paired"):
            paired.compare(a, runs, "iae")


def test_the_sliding_claim_is_judged_on_the_smoothed_rate_not_on_a_quantised_zero():
    from pipeline.report import claims

    # the firmware's sigma is exactly 0 (the angle on one code) 94 % of the time: inside the layer by
    # that count; its smoothed RMS is 3 layers wide: not sliding
    sl = {"delta_rad_s": 0.1, "inside_layer_frac": 0.94, "sigma_zero_frac": 0.94, "rms_sigma_rad_s": 2.2,
          "inside_layer_frac_smoothed": 0.4, "rms_sigma_smoothed_rad_s": 0.3, "reach_s_smoothed": 9.0,
          "after_s": 2.0}
    row = claims._sliding(sl)[0]
    assert row["verdict"] == "differs" and "exactly 0 in 94%" in row["ours"]
    assert claims._sliding({**sl, "rms_sigma_smoothed_rad_s": 0.05})[0]["verdict"] == "agrees"


def test_sets_that_do_not_pair_are_left_out_and_named():
    from pipeline.report import paired
    from pipeline.report.loaders import TrialSet

    runs = [{"seed": s, "theta0_deg": 5.2734375, "iae": 3.0, "itae": 3.0} for s in (1, 2, 3)]
    ts = TrialSet("published", results={"smc": {"repeats": runs},
                                        "pd": {"repeats": [{**r, "seed": r["seed"] + 1} for r in runs]}})
    why: list[str] = []
    assert paired.law_pairs({"published": ts}, why) == {}
    assert why and "smc against pd" in why[0] and "seed" in why[0]


def test_the_in_model_limitation_names_the_values_the_virtual_rig_perturbs():
    """The discussion's "five perturbed values" are those params.yaml's virtual_rig.truth sets apart from
    the nominal model."""
    import yaml

    from pipeline.report import paper
    from tests.paths import ROOT

    raw = yaml.safe_load((ROOT / "params.yaml").read_text())
    truth = raw["virtual_rig"]["truth"]
    differ = {f"{sec}.{k}" for sec, d in truth.items() for k, v in d.items() if v != raw[sec].get(k)}
    assert differ == set(paper.PERTURBED_KEYS) and len(differ) == 5
