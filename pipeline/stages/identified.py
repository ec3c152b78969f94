"""Identified values into a :class:`Params`: what the simulate stage runs on.

The fits' JSON (``rwp fit friction``, ``rwp fit motor``) replace the paper's
friction, rod inertia and motor constants, through the same function the
tune stage uses (:func:`pipeline.tune.identified.identified_model`), so both
stages read the identification alike. The paper's values stay in
``params.yaml`` as the prior and for comparison.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pipeline.model.identified import read_fit  # noqa: F401 (re-exported: the stages' reader)
from pipeline.model.params import Params


def apply_identified(params: Params, friction_path: Path | None,
                     motor_path: Path | None) -> tuple[Params, dict[str, Any]]:
    """``params`` with the identified values; the provenance entry says which files and values."""
    from pipeline.tune.identified import identified_model

    friction, motor = read_fit(friction_path), read_fit(motor_path)
    identified, _, info = identified_model(params, friction, motor, {})
    info["files"] = {"friction": str(friction_path) if friction_path else None,
                     "motor": str(motor_path) if motor_path else None}
    return identified, info


def identified_info(params: Params, identified: dict[str, Any]) -> dict[str, Any]:
    """The provenance entry of identified values already composed into ``params``
    (:func:`pipeline.stages.common.compose_params`): which files and values."""
    from pipeline.tune.identified import identified_model

    _, _, info = identified_model(params, identified["friction"], identified["motor"], {})
    info["files"] = dict(identified["files"])
    return info
