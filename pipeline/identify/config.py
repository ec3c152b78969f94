"""The fits' settings (``identify:``) and the synth plan (``synth:``), from the parameter schema.

The sections are typed and validated in :mod:`pipeline.model.params`; here they become
the settings objects of the fits (:class:`~pipeline.identify.friction.FrictionSettings`,
:class:`~pipeline.identify.motor_fit.MotorSettings`). ``rwp synth`` simulates its
recordings from the hidden truth of ``virtual_rig.truth`` (the one truth the virtual rig
also runs), with the drops and steps of ``synth:``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from pipeline.identify.friction import FrictionSettings
from pipeline.identify.motor_fit import MotorSettings  # noqa: F401 (the schema's IdentifyMotor)
from pipeline.model.params import Params, Synth, params_from_dict


@dataclass(frozen=True)
class Identify:
    """``identify:`` of params.yaml, as the fits take it."""

    friction: FrictionSettings
    motor: MotorSettings
    ra_measured: float = 0.0   # ohmmeter reading across the tested motor [ohm]; 0 = none


def _params(data: Mapping[str, Any] | Params) -> Params:
    return data if isinstance(data, Params) else params_from_dict(data)


def load_identify(data: Mapping[str, Any] | Params) -> Identify:
    """``identify`` settings from the parameters (or a parameters mapping)."""
    ident = _params(data).identify
    return Identify(friction=ident.friction,
                    motor=ident.motor,
                    ra_measured=ident.ra_measured)


def load_synth(data: Mapping[str, Any] | Params) -> Synth:
    """``synth``'s recording plan (seed, drops, steps) from the parameters."""
    return _params(data).synth
