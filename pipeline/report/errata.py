"""The errata figure (docs/model.md section 2) from ``rwp model evidence``'s momentum runs.

The evidence itself (momentum drift, stall torque on the rod, per reading of the
paper's eq. 1) is computed by :mod:`pipeline.model.evidence`; this draws it.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

READINGS = ("lagrange", "paper")


def momentum_figure(momentum: pd.DataFrame, stem: Path, source: str) -> list[Path]:
    """L(t) of both readings (lagrange solid, paper dashed) with the wheels' momentum for scale.

    ``momentum``: ``t_s``, ``L_<reading>_Nms``, ``wheel_momentum_Nms`` [N m s]
    (``momentum.csv`` of ``rwp model evidence``).
    """
    import matplotlib.pyplot as plt

    from pipeline.plotstyle import COLUMN_WIDTH_IN, HEIGHT_IN, label_source, paper_style, save

    t = momentum["t_s"].to_numpy()
    with paper_style():
        fig, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, HEIGHT_IN))
        for model, style in (("lagrange", dict(ls="-", color="black", lw=1.0)),
                             ("paper", dict(ls="--", color="black", lw=1.0))):
            ax.plot(t, 1e3 * momentum[f"L_{model}_Nms"].to_numpy(), label=f"$L$, {model} reading", **style)
        ax.plot(t, 1e3 * momentum["wheel_momentum_Nms"].to_numpy(), label=r"$J_1\dot\alpha + J_2\dot\beta$ (paper)",
                ls=":", color="0.4", lw=1.0)
        ax.set_xlabel("Time [s]")
        ax.set_ylabel(r"Angular momentum [mN m s]")
        ax.set_xlim(0, float(t[-1]))
        ax.legend(loc="lower left")
        label_source(ax, source)
        return save(fig, stem)
