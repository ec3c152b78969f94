"""What the report shows that comes from the model rather than from a stage's data.

* **Errata evidence** (docs/model.md section 2): two tests tell the readings of
  the paper's eq. 1 apart.

  - *Angular momentum.* With gravity and friction removed, nothing outside
    the rod-and-wheels system exerts a torque about the pivot, so
    ``L = I_eq thd + J1 ad + J2 bd`` must stay at its initial value whatever
    the motors do. An open-loop run with both motors at a fixed voltage keeps
    it in the ``lagrange`` reading (to RK4 round-off) and not in ``paper``.
  - *Stall torque on the rod.* At 12 V and standstill each motor gives
    ``Kt 12 / Ra``; the rod receives ``k1 T1 + k2 T2`` (``k = 1`` in
    ``lagrange``, ``I^O_zw / J`` in ``paper``): 0.14 N m, less than ``G``,
    against about 1.8 N m, 12 times more.

* **The virtual rig's truth** as the fits see it (``virtual_rig.truth`` over
  the nominal sections): the apparent rod friction and inertia with free or
  locked wheels, and each wheel's first-order motor constants.

* **The parameter values the report quotes** (derived ones included, such as
  the ADC step), so that the report reads them instead of building the model.

``rwp model evidence`` writes all of it as one JSON and the momentum runs as a CSV.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from pipeline.model import plant
from pipeline.model.params import Params, params_from_dict

READINGS = ("lagrange", "paper")

# dotted parameter names the report quotes (its "what the paper leaves open" table, the errata
# text, the settling band, the simulation section)
REPORTED = ("plant.G", "friction.Cc", "sensor.noise_counts", "sensor.rad_per_count", "sensor.pot_turns",
            "sensor.adc_bits", "sensor.upright_counts", "sim.theta0_deg", "sim.duration", "control.smc.delta",
            "control.pid.kp", "control.pid.ki", "control.pid.kd", "control.pid.integ_max", "control.rate_hz",
            "control.estimator", "control.thdd", "control.allocation")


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


def momentum_series(params: Params) -> dict[str, np.ndarray]:
    """The momentum runs of both readings on one time base, for the errata figure.

    Columns: ``t_s``, ``L_<reading>_Nms`` and ``wheel_momentum_Nms`` (the paper
    reading's ``J1 ad + J2 bd``, the scale the figure shows beside ``L``).
    """
    runs = {model: momentum_run(params, model) for model in READINGS}
    out = {"t_s": runs["paper"].t_s}
    out.update({f"L_{model}_Nms": run.L_Nms for model, run in runs.items()})
    out["wheel_momentum_Nms"] = runs["paper"].wheel_momentum_Nms
    return out


def truth_params(raw: Mapping[str, Any]) -> Params:
    """The virtual rig's hidden true parameters: ``virtual_rig.truth`` over the nominal sections."""
    return params_from_dict(raw).truth()


def truth_as_fitted(raw: Mapping[str, Any]) -> dict[str, Any]:
    """The truth in the terms the fits estimate, for each wheel condition and each wheel.

    The drop fit sees the rod's apparent viscous friction: with free wheels the
    bearings' drag adds about ``2 b`` (docs/model.md section 3); its inertia is
    ``I_arm`` (free) or ``I_eq`` (locked). The step fit sees
    ``K = (Kt/Ra) / (Kt Kv/Ra + b)`` and ``tau = J / (Kt Kv/Ra + b)`` (section 4).
    """
    t = truth_params(raw)
    pl, fr, mo = t.plant, t.friction, t.motor
    damping = mo.Kt * mo.Kv / mo.Ra + mo.b
    common = {"Cc": fr.Cc, "Kt": mo.Kt, "Kv": mo.Kv, "Ra": mo.Ra, "b": mo.b}
    if hasattr(fr, "Cq"):
        common["Cq"] = float(fr.Cq)
    return {"common": common,
            "wheels": {"free": {"Cv": fr.Cv + 2 * mo.b, "I": pl.I_arm},
                       "locked": {"Cv": fr.Cv, "I": pl.I_eq}},
            "wheel": {str(w): {"K": (mo.Kt / mo.Ra) / damping, "tau": J / damping}
                      for w, J in ((1, pl.J1), (2, pl.J2))}}


def reported_values(params: Params) -> dict[str, Any]:
    """``{dotted name: value}`` of the parameters the report quotes (:data:`REPORTED`)."""
    out = {}
    for name in REPORTED:
        value: Any = params
        for part in name.split("."):
            value = getattr(value, part)
        out[name] = value if isinstance(value, (str, int)) else float(value)
    return out


def report_evidence(params: Params, raw: Mapping[str, Any]) -> dict[str, Any]:
    """Everything above as one JSON-ready mapping (the momentum series apart: see :func:`momentum_series`)."""
    vr = raw.get("virtual_rig") or {}
    return {"errata": evidence(params), "values": reported_values(params),
            "truth": truth_as_fitted(raw) if "virtual_rig" in raw else None,
            "operator": dict(vr.get("operator") or {}),
            "rig_trial": dict((raw.get("rig") or {}).get("trial") or {})}
