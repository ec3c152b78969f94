"""The report's figures: data inside their axes, insets clear of their data, captions from the data.

``pipeline.plotstyle.audit`` is the check: every figure saved through
``plotstyle.save`` is audited (a ``FigureDataWarning``, an error in the tests,
pyproject's ``filterwarnings``). Here each figure function runs on recordings
shaped like the rig's (quantised angle, raw finite-difference rate, PWM voltage),
including the swings that today's figures clipped; the last test runs the
report itself on the pipeline's outputs and audits every figure it makes.
"""

from __future__ import annotations

import contextlib
import json
import math
import warnings

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from pipeline import plotstyle  # noqa: E402
from pipeline.report import figures, identification  # noqa: E402
from tests import inprocess  # noqa: E402
from tests.paths import ROOT  # noqa: E402

DT = 2e-3                      # the controller's 500 Hz period [s]
CODE_RAD = math.radians(1.05)  # one ADC code of the 3-turn pot on 10 bits [rad]


@pytest.fixture
def audited(monkeypatch):
    """Every figure ``plotstyle.save`` audits: ``[(figure, problems)]`` (each saved in this process:
    inside ``plotstyle.drawn_aside`` a child would audit it, out of this list's reach)."""
    seen = []
    real = plotstyle.audit

    def record(fig):
        problems = real(fig)
        seen.append((fig, problems))
        return problems

    monkeypatch.setattr(plotstyle, "audit", record)
    monkeypatch.setattr(plotstyle, "drawn_aside", contextlib.nullcontext)
    return seen


def _run(law: str, swing_deg: float = 3.3, settle_s: float = 2.0, t_end: float = 10.0,
         seed: int = 0) -> pd.DataFrame:
    """A trial-like recording: a damped swing from 5 deg through -``swing_deg``, upright by ``settle_s``,
    the angle quantised to ADC codes, its raw finite difference as the rig's rate and a PWM voltage."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, t_end, DT)
    w = 2 * np.pi / 0.8
    decay = np.log(5.0 / swing_deg) / (0.5 * 0.8)     # -swing_deg at the first trough
    # the swing stays above two codes until settle_s, then dies out within a few periods of the controller
    amp = np.maximum(np.radians(5.0) * np.exp(-decay * t), 2 * CODE_RAD)
    amp[t >= settle_s] *= np.exp(-40 * (t[t >= settle_s] - settle_s))
    theta = amp * np.cos(w * t)
    theta_dot = np.gradient(theta, DT)
    meas = CODE_RAD * np.round(theta / CODE_RAD)
    fd = np.concatenate([[0.0], np.diff(meas) / DT])
    v = np.clip(40 * theta + 2 * theta_dot + rng.normal(0, 0.5, t.size), -12, 12)
    v = 12 * np.round(v / 12 * 255) / 255
    gamma = 2.0
    return pd.DataFrame({"t_s": t, "theta_rad": meas, "theta_dot_rad_s": theta_dot, "theta_dot_hat_rad_s": fd,
                         "v_alpha_V": v, "v_beta_V": v, "sigma_rad_s": theta_dot + gamma * theta,
                         "theta_smooth_rad": theta, "theta_dot_smooth_rad_s": theta_dot})


def _sim(t_end: float = 10.0) -> pd.DataFrame:
    """A simulation of the SMC: slides from 5 deg along e' = -2 e, small and smooth."""
    t = np.arange(0.0, t_end, DT)
    theta = np.radians(5.0) * np.exp(-2.0 * t)
    theta_dot = -2.0 * theta
    v = 12 * np.exp(-t / 0.05)
    return pd.DataFrame({"t_s": t, "theta_rad": theta, "theta_dot_rad_s": theta_dot, "v_alpha_V": v, "v_beta_V": v,
                         "sigma_rad_s": theta_dot + 2.0 * theta + 0.17 * np.exp(-t / 0.02)})


def _experimental(run: pd.DataFrame, gamma: float = 2.0) -> pd.DataFrame:
    exp = run.copy()
    exp["sigma_rad_s"] = exp["theta_dot_hat_rad_s"] + gamma * exp["theta_rad"]
    exp["sigma_smooth_rad_s"] = exp["theta_dot_smooth_rad_s"] + gamma * exp["theta_smooth_rad"]
    return exp


def _clean(audited, n: int) -> None:
    assert len(audited) == n, f"{len(audited)} figures audited, {n} drawn"
    for _, problems in audited:
        assert problems == []


# ---- the check itself: it finds the faults it is there for

def test_audit_finds_data_off_the_axes_and_an_inset_over_data():
    t = np.linspace(0, 10, 200)
    fig, ax = plt.subplots()
    ax.plot(t, np.sin(t), label="swing")
    ax.set_ylim(-0.5, 1.2)                                   # clips the troughs, as Fig. 7 clipped e
    ax.axhline(0, gid=plotstyle.REFERENCE)                   # a reference under the inset is allowed
    inset = ax.inset_axes((0.55, 0.55, 0.4, 0.4))            # over the first peak's neighbourhood
    inset.plot(t, np.cos(t))
    problems = plotstyle.audit(fig)
    plt.close(fig)
    assert any("swing" in p and "outside the axes" in p for p in problems)
    assert any("covers swing" in p for p in problems)
    assert not any("Line2D" in p and "covers" in p for p in problems)   # the reference line


def test_audit_finds_a_legend_over_data():
    t = np.linspace(0, 10, 200)
    fig, ax = plt.subplots()
    ax.plot(t, np.full(t.size, 0.95), label="high and flat")   # where an upper-right legend sits
    ax.set_ylim(0, 1)
    ax.legend(loc="upper right")
    problems = plotstyle.audit(fig)
    plt.close(fig)
    assert problems == ["axes: the legend covers high and flat"]


def test_audit_passes_a_clean_figure_and_clear_inset_finds_room():
    t = np.linspace(0, 10, 500)
    fig, ax = plt.subplots()
    ax.plot(t, np.exp(-t) * np.cos(6 * t), label="decay")
    ax.set_xlim(0, 10)

    def zoom(a):
        a.plot(t[t < 1], np.exp(-t[t < 1]) * np.cos(6 * t[t < 1]))
        a.set_xlim(0, 1)

    clear_of = plotstyle.clear_inset(ax, zoom, size=(0.45, 0.45))
    assert clear_of in ax.child_axes
    assert plotstyle.audit(fig) == []
    plt.close(fig)


def test_clear_inset_makes_headroom_when_every_corner_is_taken():
    t = np.linspace(0, 10, 500)
    fig, ax = plt.subplots()
    ax.plot(t, np.sign(np.sin(7 * t)), label="relay")        # fills the axes from edge to edge
    top = ax.get_ylim()[1]
    plotstyle.clear_inset(ax, lambda a: a.plot([0, 1], [0, 1]), size=(0.3, 0.3))
    assert ax.get_ylim()[1] > top
    assert plotstyle.audit(fig) == []
    plt.close(fig)


def test_save_warns_about_a_figure_whose_data_leave_its_axes(tmp_path):
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 5], label="ramp")
    ax.set_ylim(0, 1)
    with pytest.warns(plotstyle.FigureDataWarning, match="ramp"):
        plotstyle.save(fig, tmp_path / "bad")


# ---- every figure function of the report, on rig-like recordings

def test_fig5_and_fig6_keep_their_data_in_their_axes(tmp_path, audited):
    runs = {"pd": _run("pd", 3.0, 4.5), "smc": _run("smc", 3.3, 1.5, seed=1), "pid": _run("pid", 3.6, 5.0, seed=2)}
    figures.fig5_angle(runs, "", tmp_path / "fig5")
    figures.fig5_panels({law: [df, _run(law, seed=9)] for law, df in runs.items()}, "virtual rig", tmp_path / "f5p")
    figures.fig6_voltage(runs, "alpha", "", tmp_path / "fig6a", inset_s=0.5)
    figures.fig6_voltage(runs, "beta", "", tmp_path / "fig6b", mean_window_s=0.1, inset_s=0.5)
    _clean(audited, 4)
    fig6 = audited[2][0]
    assert not fig6.axes[0].child_axes          # the first 0.5 s is a panel of its own, not over the data
    assert fig6.axes[1].get_xlim() == (0.0, 0.5)


def test_fig7_shows_the_whole_swing_and_an_inset_clear_of_it(tmp_path, audited):
    exp = _experimental(_run("smc", swing_deg=3.3))
    figures.fig7_phase(_sim(), 2.0, "", tmp_path / "fig7", smc_experimental=exp, kind_word="virtual rig")
    _clean(audited, 1)
    fig = audited[0][0]
    ax = fig.axes[0]
    assert ax.get_xlim()[0] <= math.degrees(exp["theta_smooth_rad"].min())     # the -3.3 deg swing is on the axes
    assert len(ax.child_axes) == 1
    # the raw finite difference jumps a code per period (526 deg/s): its spikes are counted, not drawn
    spike = math.degrees(CODE_RAD / DT)
    assert ax.get_ylim()[1] < spike
    assert any("off the axes" in t.get_text() for t in ax.get_legend().get_texts())
    cap = figures.fig7_caption(_sim(), 2.0, exp, "virtual rig")
    assert f"{math.degrees(exp['theta_smooth_rad'].min()):.2f}" in cap and "left off" in cap


def test_fig8_draws_every_smooth_curve_and_the_reaching_panel(tmp_path, audited):
    exp = _experimental(_run("smc"))
    figures.fig8_sigma(_sim(), "", tmp_path / "fig8", smc_experimental=exp, kind_word="virtual rig", delta=0.1)
    _clean(audited, 1)
    ax, axz = audited[0][0].axes[:2]
    lo, hi = ax.get_ylim()
    assert lo <= exp["sigma_smooth_rad_s"].min() and hi >= exp["sigma_smooth_rad_s"].max()
    assert axz.get_xlim() == (0.0, 0.15)


def test_comparison_draws_error_bars_only_where_there_are_repeats(tmp_path, audited):
    three = {law: {"itae": 3.0, "itae_std": 0.3, "rms_v_alpha": 5.0, "rms_v_alpha_std": 0.1, "rms_v_beta": 5.0,
                   "rms_v_beta_std": 0.1, "repeats": 3} for law in figures.ORDER}
    single = {law: {"itae": 3.0, "itae_std": 0.0, "rms_v_alpha": 5.0, "rms_v_beta": 5.0, "repeats": 1}
              for law in figures.ORDER}
    figures.comparison_bars({"trial, paper gains": three, "sim, one run": single}, "", tmp_path / "cmp")
    _clean(audited, 1)
    ax = audited[0][0].axes[0]
    bars = [c for c in ax.containers if hasattr(c, "errorbar")]
    with_err = [c.get_label() for c in bars if c.errorbar is not None]
    assert with_err == ["trial, paper gains (±1 SD, n = 3)"]
    assert "n = 3" in figures.comparison_caption({"trial, paper gains": three})


def test_step_band_shows_the_residual_inside_a_prediction_band_that_holds_95_percent(tmp_path, audited):
    motor = {"K": 55.0, "tau": 6.0, "K_stderr": 0.006, "tau_stderr": 0.003, "dead_time": 0.0, "rmse_rad_s": 0.5,
             "model": "first", "steps": [{"t_step_s": 1.0, "v_after_V": 6.0, "w0_rad_s": 0.0}]}
    t = np.arange(0.0, 40.0, 0.005)
    rng = np.random.default_rng(3)
    w = identification.step_band(motor, t)["omega_rad_s"] + rng.normal(0.0, 0.5, t.size)   # noise = the RMS
    frame = pd.DataFrame({"t_s": t, "omega_rad_s": w})
    identification.step_band_figure(motor, frame, tmp_path / "band", "virtual rig")
    _clean(audited, 1)
    axr = audited[0][0].axes[1]
    assert "residual" in [line.get_label() for line in axr.lines]
    cap = identification.step_band_caption(motor, frame)
    inside = float(cap.split("% of the")[0].split()[-1])
    # 8000 samples: a binomial 95 % share has an SD of 0.24 points; 4 SDs either side
    assert abs(inside - 95.0) < 1.0


# ---- the captions check the paper's words against the drawn data

def test_fig5_caption_times_the_upright_and_judges_the_papers_words():
    runs = {"pd": [_run("pd", settle_s=4.5)], "smc": [_run("smc", settle_s=1.5)], "pid": [_run("pid", settle_s=5.0)]}
    band = math.degrees(CODE_RAD) * 1.4
    cap = figures.fig5_caption(runs, band)
    t_smc = figures.upright_s(runs["smc"][0], band)
    assert t_smc <= 1.5 + DT
    assert f"ours {t_smc:.2f} s: agrees" in cap
    assert "ours first: Sliding modes: agrees" in cap
    late = figures.fig5_caption({"smc": [_run("smc", settle_s=8.0)], "pd": runs["pd"]}, band)
    assert "less than 3 s; ours" in late and ": does not agree" in late.split("Paper: the other")[0]


def test_fig6_caption_names_the_highest_and_the_steadiest_voltage():
    quiet = _run("smc", settle_s=2.5, seed=1)
    quiet["v_alpha_V"] = np.where(quiet["t_s"] < 2.0, 12.0, 1.0)        # the highest RMS, flat once upright
    runs = {"pd": _run("pd", seed=2), "smc": quiet, "pid": _run("pid", seed=3)}
    cap = figures.fig6_caption(runs, "alpha", math.degrees(CODE_RAD) * 1.4)
    assert "the highest RMS: Sliding modes: agrees" in cap
    assert "the steadiest once upright: Sliding modes: agrees" in cap


def test_fig8_caption_reads_the_reaching_time_from_the_smoothed_sigma():
    exp = _experimental(_run("smc"))
    t = exp["t_s"].to_numpy()
    exp["sigma_smooth_rad_s"] = np.where(t < 2.1, 0.5 * np.cos(8 * t), 0.0)   # inside +-0.1 for good from ~2.1 s
    first, good = figures.reach_times(t, exp["sigma_smooth_rad_s"].to_numpy(), 0.1)
    assert 2.0 < good <= 2.1 + DT and first < 0.25
    cap = figures.fig8_caption(_sim(), 0.1, exp, "virtual rig")
    assert f"offline smoothed) {good:.2f} s: agrees" in cap


# ---- the report itself: every figure it makes, audited

PROC = ROOT / "data" / "processed"


def test_every_figure_the_report_makes_keeps_its_data_in_its_axes(tmp_path, audited):
    from tests.report.test_build import NEEDED, _report_args

    missing = [p for p in NEEDED if not p.exists()]
    if missing:
        pytest.skip(f"pipeline outputs missing ({missing[0].relative_to(ROOT)}, ...): run `dvc repro` first")
    fit_dir, est_dir, out = tmp_path / "fit_figures", tmp_path / "estimate_figure", tmp_path / "report"
    with warnings.catch_warnings():
        warnings.simplefilter("error", plotstyle.FigureDataWarning)
        r = inprocess.rwp("fit", "figures", "--friction", "data/processed/friction.json", "--motor",
                          "data/processed/motor.json", "--out-dir", fit_dir, cwd=ROOT)
        assert r.returncode == 0, r.stderr
        r = inprocess.rwp("estimate", "figure", "--overrides", "data/processed/estimator.json", "--out-dir", est_dir,
                          cwd=ROOT)
        assert r.returncode == 0, r.stderr
        r = inprocess.rwp(*_report_args(out), "--estimate-figure", est_dir, "--fit-figures", fit_dir, cwd=ROOT)
        assert r.returncode == 0, r.stderr
    pngs = sorted((out / "figures").glob("*.png"))
    assert pngs
    # the fit and estimator figures are drawn by their stages and copied in; the rest by the report
    assert len(audited) == len(pngs), "a figure of the report was not saved through plotstyle.save"
    bad = [p for _, problems in audited for p in problems]
    assert bad == []
    assert json.loads((out / "metrics.json").read_text())
