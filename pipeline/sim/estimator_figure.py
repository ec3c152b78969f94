"""Figure: truth, first difference, causal filters and smoothers of ``theta_dot`` against time.

Three panels, one column wide: a closed-loop SMC trial from 5 deg and a drop
test from 90 deg (virtual rig, 3-turn pot on the 10-bit ADC at the controller
rate), then the drop test's estimation errors. The estimators: the kinematic
Kalman filter and the model-aided one (causal, as the firmware runs them) and
both their RTS smoothers (offline); panel (c) starts after the filters' start-up
transient. The first difference jumps by one ADC step
per sample period (9.2 rad/s at 500 Hz): it is drawn clipped to the axes, and
the legend says so.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from pipeline.estimate.series import estimate, first_difference
from pipeline.model.params import Params
from pipeline.plotstyle import COLUMN_WIDTH_IN, paper_style, save
from pipeline.sim.estimator_merit import standard_recordings

WINDOWS_S = {"trial": (0.0, 3.0), "drop": (0.0, 4.0)}
TITLES = {"trial": "(a) closed-loop SMC trial from 5 deg", "drop": "(b) drop test from 90 deg"}
START_S = 0.25    # panel (c) from here: the causal filters' start-up transient (about 0.1 s) would set its scale
HEADROOM = 1.35   # panels (a), (b): the truth's peak times this, so the estimates' overshoot shows
# grey-scale safe: the truth wide and black, each estimator its own dash pattern
LINES = (("fd", "first difference (clipped to the axes)", dict(color="0.72", lw=0.5)),
         ("truth", "truth", dict(color="k", lw=1.4)),
         ("filter", "Kalman filter (causal)", dict(color="k", ls="--", lw=0.8)),
         ("model", "model-aided filter (causal)", dict(color="0.35", ls=":", lw=1.1)),
         ("smoother", "RTS smoother", dict(color="0.15", ls="-.", lw=0.8)),
         ("model_smoother", "model-aided RTS smoother", dict(color="0.45", ls=(0, (6, 1.5, 1, 1.5, 1, 1.5)),
                                                            lw=0.9)))
ESTIMATES = ("filter", "model", "smoother", "model_smoother")


def _series(params: Params) -> dict[str, dict[str, np.ndarray]]:
    out = {}
    for name, rec in standard_recordings(params).items():
        out[name] = {
            "t": rec.t, "truth": rec.truth_theta_dot, "fd": first_difference(rec),
            "filter": estimate(rec, params, kind="kinematic").theta_dot,
            "model": estimate(rec, params, kind="model").theta_dot,
            "smoother": estimate(rec, params, kind="kinematic", smooth=True).theta_dot,
            "model_smoother": estimate(rec, params, kind="model", smooth=True).theta_dot,
        }
    return out


def _limit(*arrays: np.ndarray) -> float:
    """The largest finite magnitude among ``arrays``, padded by 5 % (the axes' half-height)."""
    return 1.05 * max(float(np.nanmax(np.abs(a))) for a in arrays)


def estimate_figure(params: Params, out_dir: str | Path, *, stem: str = "estimate_theta_dot") -> list[Path]:
    """Draw the figure and write ``out_dir/stem.png`` and ``.pdf``; returns the paths."""
    data = _series(params)
    with paper_style():
        fig, axes = plt.subplots(3, 1, figsize=(COLUMN_WIDTH_IN, 5.8), gridspec_kw={"height_ratios": [1, 1, 0.8]})
        for ax, name in zip(axes[:2], ("trial", "drop")):
            d = data[name]
            lo, hi = WINDOWS_S[name]
            sel = (d["t"] >= lo) & (d["t"] <= hi)
            lim = max(HEADROOM * float(np.nanmax(np.abs(d["truth"][sel]))),
                      _limit(*(d[k][sel] for k in ESTIMATES)))
            for key, label, style in LINES:
                y = d[key][sel]
                ax.plot(d["t"][sel], np.clip(y, -lim, lim) if key == "fd" else y, label=label, **style)
            ax.set_ylim(-lim, lim)
            ax.set_xlim(lo, hi)
            ax.set_ylabel(r"$\dot\theta$ [rad/s]")
            ax.set_title(TITLES[name], fontsize=8)
        # (c) the drop test's estimation errors, where the curves of (b) overlap
        d = data["drop"]
        lo, hi = START_S, WINDOWS_S["drop"][1]
        sel = (d["t"] >= lo) & (d["t"] <= hi)
        errors = {key: d[key][sel] - d["truth"][sel] for key in ESTIMATES}
        for key, label, style in LINES:
            if key in errors:
                axes[2].plot(d["t"][sel], errors[key], label=label, **style)
        lim = _limit(*errors.values())
        axes[2].set_xlim(lo, hi)
        axes[2].set_ylim(-lim, lim)
        axes[2].set_ylabel(r"error [rad/s]")
        axes[2].set_title(f"(c) drop test after the filters' start (t > {START_S:g} s): estimate minus truth",
                          fontsize=7.5)
        for ax in axes:
            ax.set_xlabel("Time [s]")
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="upper center", ncol=2, handlelength=3.2, fontsize=6.5,
                   bbox_to_anchor=(0.5, 1.0))
        fig.tight_layout(pad=0.4, rect=(0, 0, 1, 0.885), h_pad=0.6)
        return save(fig, Path(out_dir) / stem)
