"""The errata figure (pipeline/report/errata.py): both readings' momentum, audited, with its source."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.report.errata import READINGS, momentum_figure


def test_the_momentum_figure_draws_both_readings_inside_its_axes(tmp_path, drawn_figures):
    # the shape of ``rwp model evidence``'s runs: Lagrange's reading keeps L at 0, the paper's drifts
    # down to ten times the wheels' own momentum
    t = np.linspace(0.0, 0.5, 501)
    momentum = pd.DataFrame({"t_s": t, "L_lagrange_Nms": np.zeros_like(t), "L_paper_Nms": -6.0 * t ** 1.2,
                             "wheel_momentum_Nms": 0.54 * t})
    assert READINGS == ("lagrange", "paper")
    # plotstyle.save audits the figure: data off the axes would raise (FigureDataWarning is an error here)
    paths = momentum_figure(momentum, tmp_path / "errata_momentum", "virtual rig, params.yaml")
    assert [p.name for p in paths] == ["errata_momentum.png", "errata_momentum.pdf"]
    [(stem, fig)] = drawn_figures
    ax = fig.axes[0]
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels[:2] == ["$L$, lagrange reading", "$L$, paper reading"]
    paper = ax.get_lines()[1]
    assert paper.get_linestyle() == "--"
    # drawn in mN m s: the paper reading's last value, -6 * 0.5**1.2 N m s, times 1e3
    assert paper.get_ydata()[-1] == 1e3 * momentum["L_paper_Nms"].iloc[-1]
    assert ax.get_xlim() == (0.0, 0.5)
