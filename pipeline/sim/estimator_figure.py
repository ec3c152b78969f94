"""Figure: truth, first difference, causal filters and smoother of ``theta_dot`` against time.

Two panels, one column wide: a closed-loop SMC trial from 5 deg and a drop
test from 90 deg (virtual rig, 3-turn pot on the 10-bit ADC at the controller
rate). The first difference jumps by one ADC step per sample period (9.2 rad/s
at 500 Hz); its axis is clipped to keep the estimates readable.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from pipeline.sim.estimator_merit import standard_recordings
from pipeline.estimate.series import estimate, first_difference
from pipeline.plotstyle import save
from pipeline.model.params import Params

STYLE = {
    "font.family": "serif", "font.serif": ["DejaVu Serif", "Times New Roman", "Times"],
    "mathtext.fontset": "dejavuserif", "font.size": 8, "axes.labelsize": 8, "legend.fontsize": 6.5,
    "xtick.labelsize": 7, "ytick.labelsize": 7, "axes.linewidth": 0.6, "lines.linewidth": 0.9,
    "savefig.dpi": 300,  # print resolution, as the report's other figures
}
WINDOWS_S = {"trial": (0.0, 3.0), "drop": (0.0, 4.0)}
TITLES = {"trial": "(a) closed-loop SMC trial from 5 deg", "drop": "(b) drop test from 90 deg"}


def _series(params: Params) -> dict[str, dict[str, np.ndarray]]:
    out = {}
    for name, rec in standard_recordings(params).items():
        out[name] = {
            "t": rec.t, "truth": rec.truth_theta_dot, "fd": first_difference(rec),
            "filter": estimate(rec, params, kind="kinematic").theta_dot,
            "model": estimate(rec, params, kind="model").theta_dot,
            "smoother": estimate(rec, params, kind="kinematic", smooth=True).theta_dot,
        }
    return out


def estimate_figure(params: Params, out_dir: str | Path, *, stem: str = "estimate_theta_dot") -> list[Path]:
    """Draw the figure and write ``out_dir/stem.png`` and ``.pdf``; returns the paths."""
    data = _series(params)
    lines = [("fd", "first difference (clipped)", dict(color="0.72", lw=0.5)),
             ("truth", "truth", dict(color="k", lw=1.4)),
             ("filter", "Kalman filter (causal)", dict(color="k", ls="--", lw=0.8)),
             ("model", "model-aided filter (causal)", dict(color="0.35", ls=":", lw=1.1)),
             ("smoother", "RTS smoother", dict(color="0.15", ls="-.", lw=0.8))]
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(3, 1, figsize=(3.5, 5.6), gridspec_kw={"height_ratios": [1, 1, 0.7]})
        for ax, name in zip(axes[:2], ("trial", "drop")):
            d = data[name]
            lo, hi = WINDOWS_S[name]
            sel = (d["t"] >= lo) & (d["t"] <= hi)
            for key, label, style in lines:
                ax.plot(d["t"][sel], d[key][sel], label=label, **style)
            span = np.nanmax(np.abs(d["truth"][sel]))
            ax.set_ylim(-1.35 * span, 1.35 * span)
            ax.set_xlim(lo, hi)
            ax.set_ylabel(r"$\dot\theta$ [rad/s]")
            ax.set_title(TITLES[name], fontsize=8)
            ax.grid(True, lw=0.3, color="0.85")
        # (c) the drop test's estimation errors, where the curves of (b) overlap
        d = data["drop"]
        lo, hi = WINDOWS_S["drop"]
        sel = (d["t"] >= lo) & (d["t"] <= hi)
        for key, label, style in lines[2:]:
            axes[2].plot(d["t"][sel], d[key][sel] - d["truth"][sel], **style)
        axes[2].set_xlim(lo, hi)
        axes[2].set_ylim(-0.3, 0.3)
        axes[2].set_ylabel(r"error [rad/s]")
        axes[2].set_title("(c) drop test: estimate minus truth", fontsize=8)
        axes[2].grid(True, lw=0.3, color="0.85")
        for ax in axes:
            ax.set_xlabel("time [s]")
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="upper center", ncol=2, frameon=False, handlelength=2.6,
                   bbox_to_anchor=(0.5, 1.0))
        fig.tight_layout(pad=0.4, rect=(0, 0, 1, 0.90))
        return save(fig, Path(out_dir) / stem)
