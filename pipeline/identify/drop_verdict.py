"""The friction fit's verdict: good, or misfit with the cause it can name (as values; words in
:mod:`pipeline.identify.drop_words`).

The causes come from :mod:`pipeline.identify.drop_faults` (tested at the fitted optimum)
and from the candidates' comparison: damping that grows with speed (the drag model
fits better), then a fault of the log (an angle scale error, a non-linear sensor, a
time base that stalls, a push at release), then a structured residual or one far above
the sensor's floor that none of them explains (with what was ruled out). An angle
offset and a clock at another rate leave the residual alone; they are notes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from pipeline.identify.drop_faults import Finding

if TYPE_CHECKING:
    from pipeline.identify.drop_fit import Candidate

MISFIT_FLOOR_RATIO = 5.0    # a residual this many sensor floors above is a misfit whatever its shape

# why the verdict is what it is, in the order they are tried
CAUSES = ("friction_model", "fault", "structured_residual", "far_above_floor", "within_floor")


@dataclass(frozen=True)
class DragEvidence:
    """The drag model (vcq) against the fitted vc: its residual [rad], its BIC less vc's, and ``Cq``'s z."""

    rmse_rad: float
    delta_bic: float
    cq_z: float


@dataclass(frozen=True)
class FrictionVerdict:
    """The verdict (``good`` or ``misfit``), its ``cause`` (one of :data:`CAUSES`) and the numbers it rests on.

    ``model`` the chosen candidate, ``rmse_rad`` its residual's RMS and ``floor_ratio`` that over the
    sensor's floor; ``pattern_deg``, ``p_value`` and ``half_swings`` the residual's swing structure;
    ``findings`` the log's faults (the biasing ones first named when ``cause`` is ``fault``);
    ``drag`` the drag model's evidence when ``cause`` is ``friction_model``.
    """

    verdict: str
    cause: str
    model: str
    rmse_rad: float
    floor_ratio: float
    pattern_deg: float
    p_value: float
    half_swings: int
    findings: tuple[Finding, ...]
    drag: DragEvidence | None = None

    def __post_init__(self) -> None:
        if self.cause not in CAUSES:
            raise ValueError(f"friction verdict cause {self.cause!r}: not one of {', '.join(CAUSES)}")

    @property
    def biasing(self) -> tuple[Finding, ...]:
        """The faults that leave the model misfitted (not notes)."""
        return tuple(f for f in self.findings if f.biases_fit)


def _drag_shows(assessed: dict[str, dict[str, Any]], comparison: dict[str, Any]) -> tuple[bool, float, float]:
    """Does vcq beat vc clearly? (BIC lower by over 10, Cq over 3 stderr); with the BIC gap and z."""
    if "vcq" not in assessed or "vc" not in assessed:
        return False, 0.0, 0.0
    v = assessed["vcq"]
    z = v["vals"]["Cq"] / v["se"]["Cq"] if v["se"]["Cq"] > 0 else 0.0
    dbic = comparison["delta_bic_vcq_minus_vc"]
    return bool(dbic < -10 and z > 3), dbic, z


def judge(fit: Candidate, assessed: dict[str, dict[str, Any]], comparison: dict[str, Any], floor: float,
          findings: list[Finding]) -> FrictionVerdict:
    """The verdict on the chosen ``fit`` and its cause, the first of :data:`CAUSES` that holds."""
    st = assessed[fit.model]["structure"]
    ratio = fit.rmse / floor if floor > 0 else math.inf
    drag, dbic, z = _drag_shows(assessed, comparison)
    evidence = None
    if fit.model == "vc" and drag:
        cause, evidence = "friction_model", DragEvidence(assessed["vcq"]["rmse"], dbic, z)
    elif any(f.biases_fit for f in findings):
        cause = "fault"
    elif st["structured"]:
        cause = "structured_residual"
    elif ratio > MISFIT_FLOOR_RATIO:
        cause = "far_above_floor"
    else:
        cause = "within_floor"
    return FrictionVerdict(verdict="good" if cause == "within_floor" else "misfit", cause=cause, model=fit.model,
                           rmse_rad=fit.rmse, floor_ratio=ratio, pattern_deg=st["pattern_deg"],
                           p_value=st["p_value"], half_swings=st["half_swings"], findings=tuple(findings),
                           drag=evidence)
