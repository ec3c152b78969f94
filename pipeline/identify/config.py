"""The ``identify:`` and ``synth:`` sections of params.yaml.

``identify`` holds how the fits run (:class:`~pipeline.identify.friction.FrictionSettings`,
:class:`~pipeline.identify.motor_fit.MotorSettings`); ``synth`` the
truth that ``rwp synth`` simulates recordings from until the capture stage
supplies real (or virtual-rig) ones. Unknown keys are errors naming the key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

from pipeline.errors import UserError
from pipeline.identify.friction import FrictionSettings
from pipeline.identify.motor_fit import MotorSettings
from pipeline.model.params import _build


@dataclass(frozen=True)
class DropPlan:
    """Drop tests to simulate (``synth.drops``)."""

    theta0_deg: list = field(default_factory=lambda: [90.0, 75.0, 105.0])
    duration_s: float = 30.0
    rate_hz: float = 500.0
    t_release_s: float = 0.5
    offset_deg: float = 0.4
    pot_turns: float = 3.0
    noise_counts: float = 0.3
    wheels: str = "free"


@dataclass(frozen=True)
class StepPlan:
    """Motor steps to simulate (``synth.steps``)."""

    wheel: int = 2
    volts: list = field(default_factory=lambda: [6.0, 9.0])
    t_step_s: float = 1.0
    dead_time_s: float = 0.02
    duration_s: float = 40.0
    rate_hz: float = 100.0
    noise_rad_s: float = 2.0


@dataclass(frozen=True)
class SynthRig:
    """Truth of the simulated rig: friction and motor values that are not the paper's."""

    Cv: float = 0.0042
    Cc: float = 0.0085
    Cq: float = 0.0          # quadratic drag [N m s^2/rad^2]
    Ra: float = 1.2
    b: float = 6.0e-5
    seed: int = 7
    drops: DropPlan = field(default_factory=DropPlan)
    steps: StepPlan = field(default_factory=StepPlan)


@dataclass(frozen=True)
class Identify:
    """``identify:`` of params.yaml."""

    friction: FrictionSettings = field(default_factory=FrictionSettings)
    motor: MotorSettings = field(default_factory=MotorSettings)
    ra_measured: float = 0.0   # ohmmeter reading across the tested motor [ohm]; 0 = none


def _section(data: Mapping[str, Any], name: str, cls: type) -> Any:
    raw = data.get(name, {}) or {}
    return _build(cls, raw, name)


def load_identify(data: Mapping[str, Any]) -> Identify:
    """``identify`` settings from a parameters mapping (defaults where absent)."""
    ident = _section(data, "identify", Identify)
    fr = ident.friction
    for key in ("dt", "rest_check_s", "settle_margin_s", "rel_step", "hac_lag_s"):
        if not getattr(fr, key) > 0:
            raise UserError(f"identify.friction.{key} = {getattr(fr, key)!r}: must be positive")
    if fr.model not in ("auto", "vc", "vcq"):
        raise UserError(f"identify.friction.model = {fr.model!r}: must be auto, vc or vcq")
    if ident.ra_measured < 0:
        raise UserError(f"identify.ra_measured = {ident.ra_measured!r}: must be 0 (none) or positive")
    return ident


def load_synth(data: Mapping[str, Any]) -> SynthRig:
    """``synth`` truth from a parameters mapping."""
    vr = _section(data, "synth", SynthRig)
    if vr.drops.wheels not in ("free", "locked"):
        raise UserError(f"synth.drops.wheels = {vr.drops.wheels!r}: must be free or locked")
    if vr.steps.wheel not in (1, 2):
        raise UserError(f"synth.steps.wheel = {vr.steps.wheel!r}: must be 1 or 2")
    return vr
