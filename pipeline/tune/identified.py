"""The identified model and its uncertainty, from the identification stage's JSON.

Friction (``Cv``, ``Cc``) and the rod inertia come from ``rwp fit friction``,
the motor's torque per volt ``Kt/Ra`` (and ``Kv``, ``b``) from ``rwp fit
motor``; without them the ``params.yaml`` values stand, with the relative
prior uncertainties of ``tune.prior``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from pipeline.errors import UserError
from pipeline.model.params import Params
from pipeline.tune.robust import Uncertainty


def _num(d: dict[str, Any], key: str, where: str) -> float:
    v = d.get(key)
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
        raise UserError(f"{where}: field {key!r} missing or not a number")
    return float(v)


def identified_model(params: Params, friction: dict | None, motor: dict | None,
                     prior: dict[str, float]) -> tuple[Params, Uncertainty, dict[str, Any]]:
    """``params`` with identified values applied, their uncertainty, and where they came from."""
    pr = {"Cv_rel": 0.1, "Cc_rel": 0.1, "inertia_rel": 0.02, "torque_rel": 0.05, **prior}
    fr, pl, mo = params.friction, params.plant, params.motor
    cv_sd, cc_sd = pr["Cv_rel"] * fr.Cv, pr["Cc_rel"] * fr.Cc
    inertia_rel, torque_rel = pr["inertia_rel"], pr["torque_rel"]
    info: dict[str, Any] = {"friction": "params.yaml (prior)", "motor": "params.yaml (prior)"}
    if friction is not None:
        where = "friction JSON"
        cv, cc = _num(friction, "Cv", where), _num(friction, "Cc", where)
        cv_sd, cc_sd = _num(friction, "Cv_stderr", where), _num(friction, "Cc_stderr", where)
        fr = dataclasses.replace(fr, Cv=cv, Cc=cc)
        if "I" in friction:
            inertia = _num(friction, "I", where)
            inertia_rel = _num(friction, "I_stderr", where) / inertia
            wheels = friction.get("wheels", "free")
            i_arm = inertia if wheels == "free" else inertia - pl.J1 - pl.J2
            pl = dataclasses.replace(pl, I_arm_fit=i_arm)
        info["friction"] = {k: friction.get(k) for k in ("Cv", "Cv_stderr", "Cc", "Cc_stderr", "I",
                                                        "I_stderr", "wheels", "sources")}
    if motor is not None:
        where = "motor JSON"
        kt, ra = _num(motor, "Kt", where), _num(motor, "Ra", where)
        changes = {"Kt": kt, "Ra": ra}
        if "Kv" in motor:
            changes["Kv"] = _num(motor, "Kv", where)
        if "b" in motor and isinstance(motor["b"], (int, float)):
            changes["b"] = max(0.0, float(motor["b"]))
        mo = dataclasses.replace(mo, **changes)
        if isinstance(motor.get("Ra_stderr"), (int, float)) and ra > 0:
            torque_rel = float(motor["Ra_stderr"]) / ra
        info["motor"] = {k: motor.get(k) for k in ("K", "tau", "Kt", "Ra", "b", "Ra_stderr", "sources")}
    unc = Uncertainty(Cv=cv_sd, Cc=cc_sd, inertia_rel=inertia_rel, torque_rel=torque_rel,
                      source="identification" if friction is not None else "prior")
    return params.replace(friction=fr, plant=pl, motor=mo), unc, info
