"""The provenance of identified values composed into the parameters.

The fits' JSON (``rwp fit friction``, ``rwp fit motor``) replace the paper's
friction, rod inertia and motor constants in
:func:`pipeline.stages.common.compose_params`; this says which files and values,
through the same function the tune stage uses
(:func:`pipeline.tune.identified_model.identified_model`), so both stages describe the
identification alike. The paper's values stay in ``params.yaml`` as the prior
and for comparison.
"""

from __future__ import annotations

from typing import Any

from pipeline.model.params import Params


def identified_info(params: Params, identified: dict[str, Any]) -> dict[str, Any]:
    """The provenance entry of identified values already composed into ``params``
    (:func:`pipeline.stages.common.compose_params`): which files and values."""
    from pipeline.tune.identified_model import identified_model

    _, _, info = identified_model(params, identified["friction"], identified["motor"], {})
    info["files"] = dict(identified["files"])
    return info
