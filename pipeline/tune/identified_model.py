"""The identified model and its uncertainty, from the identification stage's JSON.

Friction (``Cv``, ``Cc``, and ``Cq`` where fitted) and the rod inertia come from ``rwp fit friction``,
the motor's torque per volt ``Kt/Ra`` (and ``Kv``, ``b``) from ``rwp fit
motor``; without them the ``params.yaml`` values stand, with the relative
prior uncertainties of ``tune.prior``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from pipeline.model.fit_overrides import identified_overrides  # noqa: F401 (re-exported)
from pipeline.model.fit_overrides import num as _num
from pipeline.model.params import Params
from pipeline.tune.robust import Uncertainty


def identified_model(params: Params, friction: dict | None, motor: dict | None,
                     prior: dict[str, float]) -> tuple[Params, Uncertainty, dict[str, Any]]:
    """``params`` with identified values applied, their uncertainty, and where they came from."""
    from pipeline.tune.search import with_values

    pr = {**dataclasses.asdict(params.tune.prior), **(prior or {})}    # tune.prior, or what is given
    fr = params.friction
    cv_sd, cc_sd = pr["Cv_rel"] * fr.Cv, pr["Cc_rel"] * fr.Cc
    inertia_rel, torque_rel = pr["inertia_rel"], pr["torque_rel"]
    info: dict[str, Any] = {"friction": "params.yaml (prior)", "motor": "params.yaml (prior)"}
    values = identified_overrides(params, friction, motor)
    if friction is not None:
        where = "friction JSON"
        cv_sd, cc_sd = _num(friction, "Cv_stderr", where), _num(friction, "Cc_stderr", where)
        if "I" in friction:
            inertia_rel = _num(friction, "I_stderr", where) / _num(friction, "I", where)
        info["friction"] = {k: friction.get(k) for k in ("Cv", "Cv_stderr", "Cc", "Cc_stderr", "I",
                                                        "I_stderr", "wheels", "sources",
                                                        "model", "Cq", "Cq_stderr", "verdict")}
    if motor is not None:
        ra = values["motor.Ra"]
        if isinstance(motor.get("Ra_stderr"), (int, float)) and ra > 0:
            torque_rel = float(motor["Ra_stderr"]) / ra
        info["motor"] = {k: motor.get(k) for k in ("K", "tau", "Kt", "Ra", "b", "Ra_stderr", "sources")}
    unc = Uncertainty(Cv=cv_sd, Cc=cc_sd, inertia_rel=inertia_rel, torque_rel=torque_rel,
                      source="identification" if friction is not None else "prior")
    return with_values(params, values), unc, info
