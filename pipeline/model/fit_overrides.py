"""The identification's values as parameters: what ``--friction`` and ``--motor`` put into a run.

The fits' JSON (``rwp fit friction``, ``rwp fit motor``) give friction (``Cv``, ``Cc``,
``Cq`` where fitted), the rod inertia and the motor constants; here they become dotted
``params.yaml`` keys, one layer of the composition every command runs
(``pipeline.stages.common.compose_params``). Their uncertainty is the tuning's business
(:mod:`pipeline.tune.identified_model`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from pipeline.errors import UserError
from pipeline.atomic_files import read_json
from pipeline.model.params import Params


def read_fit(path: Path | None) -> dict[str, Any] | None:
    """A fit's JSON, or None without a path; unreadable is a :class:`UserError`."""
    if path is None:
        return None
    fit: dict[str, Any] = read_json(path, "the identification")   # a fit's JSON is an object
    return fit


def num(d: dict[str, Any], key: str, where: str) -> float:
    """``d[key]`` as a finite number; missing or not a number is a :class:`UserError`."""
    v = d.get(key)
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
        raise UserError(f"{where}: field {key!r} missing or not a number")
    return float(v)


def identified_overrides(params: Params, friction: dict[str, Any] | None,
                         motor: dict[str, Any] | None) -> dict[str, float]:
    """The identified values as dotted ``params.yaml`` keys (what a re-flashed rig is built with)."""
    out: dict[str, float] = {}
    if friction is not None:
        where = "friction JSON"
        out["friction.Cv"] = num(friction, "Cv", where)
        out["friction.Cc"] = num(friction, "Cc", where)
        if "Cq" in friction:      # quadratic drag, when the fit chose (or was told) the vcq model
            out["friction.Cq"] = num(friction, "Cq", where)
        if "I" in friction:
            inertia = num(friction, "I", where)
            pl = params.plant
            locked = friction.get("wheels", "free") != "free"
            out["plant.I_arm_fit"] = inertia - pl.J1 - pl.J2 if locked else inertia
    if motor is not None:
        where = "motor JSON"
        out["motor.Kt"] = num(motor, "Kt", where)
        out["motor.Ra"] = num(motor, "Ra", where)
        if "Kv" in motor:
            out["motor.Kv"] = num(motor, "Kv", where)
        if isinstance(motor.get("b"), (int, float)):
            out["motor.b"] = max(0.0, float(motor["b"]))
    return out
