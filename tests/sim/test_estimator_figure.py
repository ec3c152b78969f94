"""The estimator figure (pipeline/sim/estimator_figure.py): every estimate drawn inside its axes.

The figure's own recordings (a simulated trial and drop) are replaced by short known swings:
what is tested is the drawing (its limits, its files, the audit of ``plotstyle.save``, an error
in the tests when data leave the axes), not the simulator.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.estimate.samples import from_arrays
from pipeline.sim import estimator_figure


def test_the_limit_is_the_largest_finite_magnitude_padded_by_five_percent():
    assert estimator_figure._limit(np.array([1.0, -3.0, np.nan]), np.array([2.0])) == pytest.approx(3.15, rel=1e-15)


def _swing(duration_s: float, amplitude_rad: float) -> object:
    ts = 0.002                # 500 Hz, the estimator's rate
    t = np.arange(int(duration_s / ts)) * ts
    w = 2 * math.pi * 1.2
    theta = amplitude_rad * np.exp(-0.5 * t) * np.cos(w * t)
    rate = amplitude_rad * np.exp(-0.5 * t) * (-0.5 * np.cos(w * t) - w * np.sin(w * t))
    return from_arrays(t, theta, ts=ts, truth_theta=theta, truth_theta_dot=rate)


def test_the_figure_draws_every_estimate_inside_its_axes(params, tmp_path, monkeypatch, drawn_figures):
    from pipeline import plotstyle

    recordings = {"trial": _swing(3.2, 0.09), "drop": _swing(4.2, 1.5)}
    monkeypatch.setattr(estimator_figure, "standard_recordings", lambda p: recordings)
    monkeypatch.setattr(estimator_figure, "save", plotstyle.save)     # the audit, without rendering
    paths = estimator_figure.estimate_figure(params, tmp_path)
    assert sorted(p.name for p in paths) == ["estimate_theta_dot.pdf", "estimate_theta_dot.png"]
    [(stem, fig)] = drawn_figures
    trial, drop = fig.axes[:2]
    for ax, name in ((trial, "trial"), (drop, "drop")):
        assert ax.get_xlim() == estimator_figure.WINDOWS_S[name]
        # the axes leave the truth's peak HEADROOM to show the estimates' overshoot
        rec, (lo, hi) = recordings[name], estimator_figure.WINDOWS_S[name]
        truth = rec.truth_theta_dot[(rec.t >= lo) & (rec.t <= hi)]
        assert ax.get_ylim()[1] >= estimator_figure.HEADROOM * np.nanmax(np.abs(truth)) * (1 - 1e-12)
