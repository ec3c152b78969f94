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

from pipeline.report.style import (COLUMN_WIDTH_IN, HEIGHT_IN, LABEL, LINE_STYLE, NUMERICAL,
                                   SLIDING_LINE, label_source, legend_above, paper_style, pid_style, save)

ORDER = ("pd", "smc", "pid")


def _style(law: str, n: int) -> dict:
    return pid_style(n) if law == "pid" else LINE_STYLE[law]


def _plot_laws(runs: Mapping[str, pd.DataFrame], column: str, scale: float, ylabel: str,
               source: str, stem: Path, thin: bool = False, mean_window_s: float | None = None) -> list[Path]:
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
        legend_above(ax)
        label_source(ax, source)
        return save(fig, stem)


def fig5_angle(runs: Mapping[str, pd.DataFrame], source: str, stem: Path) -> list[Path]:
    """Fig. 5: pendulum angle against time for the three laws."""
    return _plot_laws(runs, "theta_rad", 180 / np.pi, r"$\theta$ [deg]", source, stem)


def fig6_voltage(runs: Mapping[str, pd.DataFrame], wheel: str, source: str, stem: Path,
                 mean_window_s: float | None = None) -> list[Path]:
    """Fig. 6a (``wheel="alpha"``) or 6b (``"beta"``): applied motor voltage against time.

    With ``mean_window_s`` [s] (trials, whose PWM switches between the limits) the
    raw samples are drawn faint and their centred moving mean in the laws' styles.
    """
    sym = r"V_\alpha" if wheel == "alpha" else r"V_\beta"
    label = rf"${sym}(t)$ [V]" if not mean_window_s else rf"${sym}(t)$ [V], {1e3 * mean_window_s:.0f} ms mean"
    return _plot_laws(runs, f"v_{wheel}_V", 1.0, label, source, stem, thin=True, mean_window_s=mean_window_s)


def fig7_phase(smc_numerical: pd.DataFrame, gamma: float, source: str, stem: Path,
               smc_experimental: pd.DataFrame | None = None) -> list[Path]:
    """Fig. 7: error configuration space (e, e') of the SMC with the sliding line ``e' = -gamma e``."""
    import matplotlib.pyplot as plt

    from pipeline.report.style import EXPERIMENTAL

    with paper_style():
        fig, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, HEIGHT_IN))
        e = np.degrees(smc_numerical["theta_rad"].to_numpy())
        ed = np.degrees(smc_numerical["theta_dot_rad_s"].to_numpy())
        ax.plot(e, ed, label="numerical", **NUMERICAL)
        if smc_experimental is not None:
            ax.plot(np.degrees(smc_experimental["theta_rad"]), np.degrees(smc_experimental["theta_dot_rad_s"]),
                    label="experimental", **{**EXPERIMENTAL, "linewidth": 0.5})
        lim = max(abs(e).max(), 1e-3) * 1.1
        line = np.linspace(-lim, lim, 3)
        ax.plot(line, -gamma * line, label=rf"$\sigma = 0$ ($\gamma$ = {gamma:.3g})", **SLIDING_LINE)
        ax.set_xlim(min(e.min(), 0) - 0.15 * lim, max(e.max(), 0) + 0.15 * lim)
        lo, hi = min(ed.min(), (-gamma * e).min()), max(ed.max(), (-gamma * e).max())
        pad = 0.3 * (hi - lo + 1e-9)
        ax.set_ylim(lo - pad, hi + pad)  # the numerical range: a raw finite difference's spikes are clipped
        ax.set_xlabel(r"$e$ [deg]")
        ax.set_ylabel(r"$\dot e$ [deg/s]")
        legend_above(ax)
        label_source(ax, source)
        return save(fig, stem)


def fig8_sigma(smc_numerical: pd.DataFrame, source: str, stem: Path,
               smc_experimental: pd.DataFrame | None = None) -> list[Path]:
    """Fig. 8: the sliding function against time."""
    import matplotlib.pyplot as plt

    from pipeline.report.style import EXPERIMENTAL

    with paper_style():
        fig, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, HEIGHT_IN))
        ax.plot(smc_numerical["t_s"], smc_numerical["sigma_rad_s"], label="numerical", **NUMERICAL)
        if smc_experimental is not None:
            ax.plot(smc_experimental["t_s"], smc_experimental["sigma_rad_s"], label="experimental",
                    **{**EXPERIMENTAL, "linewidth": 0.5})
        ax.set_xlabel("Time [s]")
        ax.set_ylabel(r"$\sigma$ [rad/s]")
        ax.set_xlim(0, float(smc_numerical["t_s"].iloc[-1]))
        sig = smc_numerical["sigma_rad_s"].to_numpy()
        pad = 0.15 * max(sig.max() - sig.min(), 1e-3)
        ax.set_ylim(sig.min() - pad, sig.max() + pad)  # the numerical range: finite-difference spikes clipped
        legend_above(ax)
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

    groups = {**groups, "published: paper's experiment": PUBLISHED}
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
