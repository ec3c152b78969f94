"""Evidence for the model errata (docs/model.md section 2), computed from the package.

Two tests tell the readings of the paper's eq. 1 apart:

* **Angular momentum.** With gravity and friction removed, nothing outside
  the rod-and-wheels system exerts a torque about the pivot, so
  ``L = I_eq thd + J1 ad + J2 bd`` must stay at its initial value whatever
  the motors do. An open-loop run with both motors at a fixed voltage keeps
  it in the ``lagrange`` reading (to RK4 round-off) and not in ``paper``.
* **Stall torque on the rod.** At 12 V and standstill each motor gives
  ``Kt 12 / Ra``; the rod receives ``k1 T1 + k2 T2`` (``k = 1`` in
  ``lagrange``, ``I^O_zw / J`` in ``paper``): 0.14 N m, less than ``G``,
  against about 1.8 N m, 12 times more.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.model import plant
from pipeline.model.params import Params

READINGS = ("lagrange", "paper")


@dataclass(frozen=True)
class MomentumRun:
    """An open-loop run without gravity and friction: times [s], angular momentum [N m s]."""

    model: str
    t_s: np.ndarray
    L_Nms: np.ndarray
    wheel_momentum_Nms: np.ndarray  # J1 ad + J2 bd: the scale the drift is compared with

    @property
    def drift_rel(self) -> float:
        """Final drift of ``L`` over the wheels' final momentum (0 when conserved)."""
        return float(abs(self.L_Nms[-1] - self.L_Nms[0]) / abs(self.wheel_momentum_Nms[-1]))


def momentum_run(params: Params, model: str, volts: float = 6.0, duration_s: float = 0.5,
                 dt: float = 1e-3) -> MomentumRun:
    """Both motors at ``volts`` from rest, ``G = Cv = Cc = 0``, RK4 at ``dt`` (the simulator's step)."""
    p = plant.plant_vector(params, model)
    p[plant.G] = p[plant.CV] = p[plant.CC] = 0.0
    pl = params.plant
    n = int(round(duration_s / dt)) + 1
    x = np.zeros(4)
    xs = np.empty((n, 4))
    xs[0] = x
    for i in range(1, n):
        plant.step(x, volts, volts, 1.0, 1.0, p, dt)
        xs[i] = x
    return MomentumRun(model, np.arange(n) * dt, plant.angular_momentum(xs, params),
                       pl.J1 * xs[:, 2] + pl.J2 * xs[:, 3])


def stall_torque_on_rod(params: Params, model: str) -> float:
    """Torque both stalled motors at ``v_max`` put on the rod [N m] in reading ``model``."""
    p = plant.plant_vector(params, model)
    return float(params.motor.stall_torque * (p[plant.K1] + p[plant.K2]))


def evidence(params: Params) -> dict[str, dict[str, float]]:
    """Per reading: momentum drift (relative), stall torque on the rod [N m], its ratio to ``G``."""
    out = {}
    for model in READINGS:
        run = momentum_run(params, model)
        torque = stall_torque_on_rod(params, model)
        out[model] = {"momentum_drift_rel": run.drift_rel, "stall_torque_on_rod_Nm": torque,
                      "stall_over_G": torque / params.plant.G}
    out["paper_over_lagrange_torque"] = {
        "ratio": out["paper"]["stall_torque_on_rod_Nm"] / out["lagrange"]["stall_torque_on_rod_Nm"]}
    return out


def momentum_figure(params: Params, stem, source: str) -> list:
    """L(t) of both readings (lagrange solid, paper dashed) with the wheels' momentum for scale."""
    import matplotlib.pyplot as plt

    from pipeline.plotstyle import COLUMN_WIDTH_IN, HEIGHT_IN, label_source, paper_style, save

    with paper_style():
        fig, ax = plt.subplots(figsize=(COLUMN_WIDTH_IN, HEIGHT_IN))
        for model, style in (("lagrange", dict(ls="-", color="black", lw=1.0)),
                             ("paper", dict(ls="--", color="black", lw=1.0))):
            run = momentum_run(params, model)
            ax.plot(run.t_s, 1e3 * run.L_Nms, label=f"$L$, {model} reading", **style)
        ax.plot(run.t_s, 1e3 * run.wheel_momentum_Nms, label=r"$J_1\dot\alpha + J_2\dot\beta$ (paper)",
                ls=":", color="0.4", lw=1.0)
        ax.set_xlabel("Time [s]")
        ax.set_ylabel(r"Angular momentum [mN m s]")
        ax.set_xlim(0, float(run.t_s[-1]))
        ax.legend(loc="lower left")
        label_source(ax, source)
        return save(fig, stem)
