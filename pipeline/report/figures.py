"""The paper's Figures 5-8 regenerated from recorded runs (simulated or trials).

Each function takes recordings as DataFrames with the simulator's column names
(``t_s``, ``theta_rad``, ``v_alpha_V``, ...) and a label saying where they come
from, and writes ``stem.png`` and ``stem.pdf``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np
import pandas as pd

from pipeline.plotstyle import (COLUMN_WIDTH_IN, HEIGHT_IN, LABEL, LINE_STYLE, NUMERICAL,
                                   SLIDING_LINE, label_source, legend_above, paper_style, pid_style, save)

ORDER = ("pd", "smc", "pid")


def _style(law: str, n: int) -> dict:
    return pid_style(n) if law == "pid" else LINE_STYLE[law]


def _plot_laws(runs: Mapping[str, pd.DataFrame], column: str, scale: float, ylabel: str,
               source: str, stem: Path, thin: bool = False, mean_window_s: float | None = None,
               inset_s: float | None = None) -> list[Path]:
    import matplotlib.pyplot as plt

    with paper_style():
        fig, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, HEIGHT_IN))
        for law in ORDER:
            if law not in runs:
                continue
            df = runs[law]
            y = df[column].to_numpy() * scale
            style = _style(law, len(df))
            if mean_window_s:
                # raw samples faint behind, the moving mean in the law's style on top
                ax.plot(df["t_s"], y, color="0.82", linewidth=0.3, zorder=1)
                n = max(1, int(round(mean_window_s / float(np.median(np.diff(df["t_s"]))))))
                y = pd.Series(y).rolling(n, center=True, min_periods=1).mean().to_numpy()
            elif thin:
                style = {**style, "linewidth": 0.45}
            ax.plot(df["t_s"], y, label=LABEL[law], zorder=2, **style)
        ax.set_xlabel("Time [s]")
        ax.set_ylabel(ylabel)
        ax.set_xlim(0, max(float(df["t_s"].iloc[-1]) for df in runs.values()))
        if inset_s:
            # the first push, unreadable at 10 s full scale: raw samples, every law
            # (trials: a 10 ms mean, since the raw PWM of a relay-like law is a solid band)
            axin = ax.inset_axes((0.55, 0.52, 0.42, 0.42))
            short = 0.01 if mean_window_s else None
            for law in ORDER:
                if law in runs:
                    df = runs[law]
                    sel = (df["t_s"] <= inset_s).to_numpy()
                    yy = df[column].to_numpy() * scale
                    if short:
                        k = max(1, int(round(short / float(np.median(np.diff(df["t_s"]))))))
                        yy = pd.Series(yy).rolling(k, center=True, min_periods=1).mean().to_numpy()
                    st = {k: v for k, v in _style(law, int(sel.sum())).items()}
                    axin.plot(df["t_s"].to_numpy()[sel], yy[sel], **{**st, "linewidth": 0.6})
            axin.set_xlim(0, inset_s)
            axin.tick_params(labelsize=5, pad=1)
            axin.set_title(f"0-{inset_s:g} s" + (f", {1e3 * short:.0f} ms mean" if short else ", raw"),
                           fontsize=5, pad=1)
            axin.grid(False)
        legend_above(ax)
        label_source(ax, source)
        return save(fig, stem)


def fig5_angle(runs: Mapping[str, pd.DataFrame], source: str, stem: Path) -> list[Path]:
    """Fig. 5: pendulum angle against time for the three laws."""
    return _plot_laws(runs, "theta_rad", 180 / np.pi, r"$\theta$ [deg]", source, stem)


def fig6_voltage(runs: Mapping[str, pd.DataFrame], wheel: str, source: str, stem: Path,
                 mean_window_s: float | None = None, inset_s: float | None = None) -> list[Path]:
    """Fig. 6a (``wheel="alpha"``) or 6b (``"beta"``): applied motor voltage against time.

    With ``mean_window_s`` [s] (trials, whose PWM switches between the limits) the
    raw samples are drawn faint and their centred moving mean in the laws' styles.
    """
    sym = r"V_\alpha" if wheel == "alpha" else r"V_\beta"
    label = rf"${sym}(t)$ [V]" if not mean_window_s else rf"${sym}(t)$ [V], {1e3 * mean_window_s:.0f} ms mean"
    return _plot_laws(runs, f"v_{wheel}_V", 1.0, label, source, stem, thin=True, mean_window_s=mean_window_s,
                      inset_s=inset_s)


def fig5_panels(runs: Mapping[str, list[pd.DataFrame]], kind_word: str, stem: Path,
                mean_window_s: float = 0.1) -> list[Path]:
    """Fig. 5 of trials: one panel per law, the repeats' 100 ms mean as a line and their min-max as a band.

    A quantised angle dithers by a code; overlaid raw, three laws make one black band.
    """
    import matplotlib.pyplot as plt

    laws = [law for law in ORDER if runs.get(law)]
    with paper_style():
        fig, axes = plt.subplots(len(laws), 1, figsize=(COLUMN_WIDTH_IN, 1.05 * len(laws) + 0.6), sharex=True,
                                 sharey=True, squeeze=False)
        for ax, law in zip(axes[:, 0], laws):
            frames = runs[law]
            t = frames[0]["t_s"].to_numpy()
            n = max(1, int(round(mean_window_s / float(np.median(np.diff(t))))))
            ys = []
            for df in frames:
                y = np.interp(t, df["t_s"].to_numpy(), np.degrees(df["theta_rad"].to_numpy()))
                ys.append(pd.Series(y).rolling(n, center=True, min_periods=1).mean().to_numpy())
            ys = np.array(ys)
            ax.fill_between(t, ys.min(axis=0), ys.max(axis=0), color="0.75", lw=0,
                            label=f"{len(frames)} repeats, min-max")
            st = {k: v for k, v in _style(law, t.size).items()}
            ax.plot(t, ys.mean(axis=0), **{**st, "linewidth": 0.9}, label=f"{LABEL[law]}, mean ({kind_word})")
            ax.axhline(0, color="0.4", lw=0.4)
            ax.set_ylabel(r"$\theta$ [deg]")
            ax.legend(loc="upper right", fontsize=6)
        axes[-1, 0].set_xlabel(f"Time [s] ({1e3 * mean_window_s:.0f} ms mean)")
        axes[-1, 0].set_xlim(0, float(t[-1]))
        fig.tight_layout(h_pad=0.3)
        return save(fig, stem)


def fig7_phase(smc_numerical: pd.DataFrame, gamma: float, source: str, stem: Path,
               smc_experimental: pd.DataFrame | None = None, kind_word: str = "trial") -> list[Path]:
    """Fig. 7: error configuration space (e, e') of the SMC with the sliding line ``e' = -gamma e``."""
    import matplotlib.pyplot as plt

    from pipeline.plotstyle import EXPERIMENTAL

    with paper_style():
        fig, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, HEIGHT_IN))
        e = np.degrees(smc_numerical["theta_rad"].to_numpy())
        ed = np.degrees(smc_numerical["theta_dot_rad_s"].to_numpy())
        ax.plot(e, ed, label="simulation", **NUMERICAL)
        if smc_experimental is not None:
            ax.plot(np.degrees(smc_experimental["theta_rad"]), np.degrees(smc_experimental["theta_dot_hat_rad_s"]),
                    label=f"{kind_word}, rig's estimate", color="0.7", lw=0.4, zorder=1)
            if "theta_dot_smooth_rad_s" in smc_experimental:
                ax.plot(np.degrees(smc_experimental["theta_smooth_rad"]),
                        np.degrees(smc_experimental["theta_dot_smooth_rad_s"]),
                        label=f"{kind_word}, offline smoothed", **{**EXPERIMENTAL, "linewidth": 0.7})
        lim = max(abs(e).max(), 1e-3) * 1.1
        line = np.linspace(-lim, lim, 3)
        ax.plot(line, -gamma * line, label=rf"$\sigma = 0$ ($\gamma$ = {gamma:.3g})", **SLIDING_LINE)
        ax.set_xlim(min(e.min(), 0) - 0.15 * lim, max(e.max(), 0) + 0.15 * lim)
        lo, hi = min(ed.min(), (-gamma * e).min()), max(ed.max(), (-gamma * e).max())
        if smc_experimental is not None and "theta_dot_smooth_rad_s" in smc_experimental:
            sm = np.degrees(smc_experimental["theta_dot_smooth_rad_s"].to_numpy())
            lo, hi = min(lo, float(sm.min())), max(hi, float(sm.max()))
        pad = 0.3 * (hi - lo + 1e-9)
        ax.set_ylim(lo - pad, hi + pad)  # the numerical range: a raw finite difference's spikes are clipped
        ax.set_xlabel(r"$e$ [deg]")
        ax.set_ylabel(r"$\dot e$ [deg/s]")
        legend_above(ax, ncol=2)
        label_source(ax, source)
        return save(fig, stem)


def fig8_sigma(smc_numerical: pd.DataFrame, source: str, stem: Path,
               smc_experimental: pd.DataFrame | None = None, kind_word: str = "trial",
               delta: float | None = None, reach_s: float = 0.15) -> list[Path]:
    """Fig. 8: the sliding function against time."""
    import matplotlib.pyplot as plt

    from pipeline.plotstyle import EXPERIMENTAL

    with paper_style():
        fig, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, HEIGHT_IN))
        if delta:
            ax.axhspan(-delta, delta, color="0.88", lw=0, zorder=0, label=rf"$\pm\Delta$ = ±{delta:.3g} rad/s")
        ax.plot(smc_numerical["t_s"], smc_numerical["sigma_rad_s"], label="simulation", **NUMERICAL)
        lo, hi = float(smc_numerical["sigma_rad_s"].min()), float(smc_numerical["sigma_rad_s"].max())
        if smc_experimental is not None:
            ax.plot(smc_experimental["t_s"], smc_experimental["sigma_rad_s"], label=f"{kind_word}, rig's estimate",
                    color="0.7", lw=0.4, zorder=1)
            if "sigma_smooth_rad_s" in smc_experimental:
                sm = smc_experimental["sigma_smooth_rad_s"]
                ax.plot(smc_experimental["t_s"], sm, label=f"{kind_word}, offline smoothed",
                        **{**EXPERIMENTAL, "linewidth": 0.7})
                lo, hi = min(lo, float(sm.min())), max(hi, float(sm.max()))
        ax.set_xlabel("Time [s]")
        ax.set_ylabel(r"$\sigma$ [rad/s]")
        ax.set_xlim(0, float(smc_numerical["t_s"].iloc[-1]))
        pad = 0.15 * max(hi - lo, 1e-3)
        ax.set_ylim(lo - pad, hi + pad)  # both smooth curves in full, negative sigma included
        axin = ax.inset_axes((0.5, 0.45, 0.46, 0.5))
        sel = smc_numerical["t_s"] <= reach_s
        axin.plot(smc_numerical["t_s"][sel], smc_numerical["sigma_rad_s"][sel], **NUMERICAL)
        if smc_experimental is not None and "sigma_smooth_rad_s" in smc_experimental:
            se = smc_experimental["t_s"] <= reach_s
            axin.plot(smc_experimental["t_s"][se], smc_experimental["sigma_smooth_rad_s"][se],
                      **{**EXPERIMENTAL, "linewidth": 0.7})
        if delta:
            axin.axhspan(-delta, delta, color="0.88", lw=0, zorder=0)
        axin.set_xlim(0, reach_s)
        axin.tick_params(labelsize=5, pad=1)
        axin.set_title(f"reaching, 0-{1e3 * reach_s:.0f} ms", fontsize=5, pad=1)
        axin.grid(False)
        legend_above(ax, ncol=2)
        label_source(ax, source)
        return save(fig, stem)


HATCH = ("", "////", "....", "xxxx", "\\\\\\\\")
FACE = ("white", "0.85", "0.6", "white", "0.35")


def comparison_bars(groups: Mapping[str, Mapping[str, Mapping[str, float]]], source: str,
                    stem: Path) -> list[Path]:
    """Tuned vs paper gains, simulation vs trial: ITAE [deg s^2] and mean RMS voltage [V] per law.

    ``groups`` maps a bar label (``"trial, paper gains"``) to ``{law: metrics}``;
    a ``<metric>_std`` entry draws an error bar (one standard deviation over repeats).
    """
    import matplotlib.pyplot as plt

    from pipeline.report.tables import PUBLISHED

    from pipeline.report.tables import PUBLISHED_LABEL

    groups = {**groups, PUBLISHED_LABEL: PUBLISHED}
    with paper_style():
        fig, axes = plt.subplots(2, 1, figsize=(COLUMN_WIDTH_IN, 3.9), sharex=True)
        width = 0.8 / len(groups)
        x = np.arange(len(ORDER))
        for ax, (key, ylabel) in zip(axes, (("itae", r"ITAE [deg s$^2$]"), ("rms_v", "RMS(V) [V], mean of both"))):
            for i, (label, metrics) in enumerate(groups.items()):
                vals, errs = [], []
                for law in ORDER:
                    m = metrics.get(law, {})
                    if key == "rms_v":
                        vals.append(0.5 * (m.get("rms_v_alpha", np.nan) + m.get("rms_v_beta", np.nan)))
                        errs.append(0.5 * (m.get("rms_v_alpha_std", 0.0) + m.get("rms_v_beta_std", 0.0)))
                    else:
                        vals.append(m.get(key, np.nan))
                        errs.append(m.get(f"{key}_std", 0.0))
                ax.bar(x + (i - (len(groups) - 1) / 2) * width, vals, width, yerr=errs,
                       label=label, color=FACE[i % len(FACE)], hatch=HATCH[i % len(HATCH)],
                       edgecolor="black", linewidth=0.5, error_kw=dict(lw=0.6, capsize=1.5))
            ax.set_ylabel(ylabel)
            ax.grid(axis="x", visible=False)
        axes[1].set_xticks(x, [LABEL[law] for law in ORDER])
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="upper center", ncol=2, fontsize=6, bbox_to_anchor=(0.5, 1.0))
        fig.tight_layout(rect=(0, 0, 1, 0.88), h_pad=0.4)
        label_source(axes[1], source)
        return save(fig, stem)
