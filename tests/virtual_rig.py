"""A capture from the virtual rig, as the tests of the rig, the stages and the end-to-end suites take one.

:func:`params_data` (in :mod:`tests.conftest`) gives the committed ``params.yaml`` as the raw
mapping the rig's truth is built from; :func:`capture_virtual` serves the virtual rig on its
default transport, handshakes and records one request, the way ``rwp capture`` does.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pipeline.model.params import params_from_dict
from pipeline.rig.capture import Request, capture
from pipeline.rig.link import RigLink
from pipeline.stages.rig_port import open_rig
from tests.conftest import params_data


def quiet(message: str) -> None:
    """A ``say`` that says nothing (the tests read the result, not the operator's lines)."""


def capture_virtual(path: Path, req: Request, data: dict[str, Any] | None = None, *, speed: float = 0,
                    **serve: Any):
    """Capture ``req`` into ``path`` from the virtual rig of ``data`` (default the committed params.yaml).

    ``speed`` 0 runs as fast as the host reads (real time is 1); ``serve`` goes to
    :func:`~pipeline.stages.rig_port.open_rig` (``seed``, ``transport``). Returns the capture's
    result and the bench server (its ``error``, its rig's state after the capture).
    """
    with open_rig("sim", params_from_dict(params_data() if data is None else data), speed=speed,
                  **serve) as (ser, source, server):
        link = RigLink(ser)
        out = capture(link, link.handshake(), req, path, source, progress=False, say=quiet)
    return out, server


def fit_captured_drop(raw: Path, data: dict[str, Any], folder: Path):
    """A captured drop ingested into ``folder`` and fitted as ``rwp fit friction`` does; with the rig's truth.

    Returns ``(fit, truth)``: the friction fit's result and the virtual rig's hidden truth
    (:class:`~pipeline.model.params.Params`) that the fit should recover.
    """
    from pipeline.identify.config import load_identify
    from pipeline.identify.fit_recordings import read_drop
    from pipeline.identify.friction import fit_friction
    from pipeline.rig.ingest import ingest
    from pipeline.vrig.bench import spec_of

    processed = ingest(raw, folder / "processed" / raw.name)
    params = params_from_dict(data)
    fit = fit_friction([read_drop(processed)], params, load_identify(data).friction)
    return fit, spec_of(params).truth
