"""The errata figure (pipeline/report/errata.py): both readings' momentum, audited, with its source."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.report.errata import READINGS, momentum_figure


def test_the_momentum_figure_draws_both_readings_inside_its_axes(tmp_path):
    # the shape of ``rwp model evidence``'s runs: Lagrange's reading keeps L at 0, the paper's drifts
    # down to ten times the wheels' own momentum
    t = np.linspace(0.0, 0.5, 501)
    momentum = pd.DataFrame({"t_s": t, "L_lagrange_Nms": np.zeros_like(t), "L_paper_Nms": -6.0 * t ** 1.2,
                             "wheel_momentum_Nms": 0.54 * t})
    assert READINGS == ("lagrange", "paper")
    # plotstyle.save audits the figure: data off the axes would raise (FigureDataWarning is an error here)
    paths = momentum_figure(momentum, tmp_path / "errata_momentum", "virtual rig, params.yaml")
    assert [p.name for p in paths] == ["errata_momentum.png", "errata_momentum.pdf"]
    assert all(p.stat().st_size > 0 for p in paths)
