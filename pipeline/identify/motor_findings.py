"""What the motor fit's checks find, as values: a kind, the step or steps it is about, its numbers.

Each check of :mod:`pipeline.identify.motor_prep`, :mod:`pipeline.identify.motor_ceiling` and
:mod:`pipeline.identify.motor_fit` returns a :class:`MotorFinding` rather than a sentence; the
words are built from it in one place, :mod:`pipeline.identify.motor_words`. A finding is a
warning (the fit's verdict becomes ``misfit``) unless its kind is one of :data:`NOTE_KINDS`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

# each kind and the numbers (or names) it rests on, in the order its words give them
FIELDS: dict[str, tuple[str, ...]] = {
    # a step refused by its preparation (its refusal's own words) and left out of a fit of several
    "step_left_out": ("refusal",),
    # motor_ceiling.saturation: a plateau arrived at without slowing
    "sensor_saturates": ("plateau_rad_s", "arrival_slope", "samples_left_out"),
    # motor_prep: the speed falls against the step / the reading collapses while still rising
    "speed_falls": ("from_rad_s", "to_rad_s", "t_cut_s"),
    "reading_collapses": ("peak_rad_s", "to_rad_s", "arrival_slope", "t_cut_s"),
    # the sensor's limits: a ceiling several steps share, K extrapolated beyond the speeds seen
    "sensor_ceiling": ("level_rad_s", "count_rate_per_s", "counts_per_rev", "voltages_V", "v_max_V"),
    "k_extrapolated": ("kv_rad_s", "beyond", "last_rad_s"),
    # the model's choice and the solver
    "structured_residual": ("model", "bic_gap", "n_effective"),
    "not_converged": ("gain_variances",),
    "dead_time_at_upper": ("dead_time_s",),
    "dead_time_at_lower": (),
    # the steps together
    "dead_zone": ("V0_V", "V0_stderr_V"),
    "steps_disagree": ("parameter", "values", "birge_ratio", "p_value"),
    # the derived values
    "drag_negative_rated": ("K_Kv", "b", "no_load_rpm", "v_rated_V"),
    "drag_negative_measured": ("b", "Ra_measured"),
    "ra_not_positive": ("Ra", "assumption"),
    "extra_undetermined": ("term", "value", "model"),
    # notes
    "plateau_below_ceiling": ("plateau_rad_s", "ceiling_rad_s", "kv_rad_s", "kv_stderr_rad_s"),
    "drag_near_zero": ("K_Kv",),
}
NOTE_KINDS = frozenset({"plateau_below_ceiling", "drag_near_zero"})


@dataclass(frozen=True)
class MotorFinding:
    """One thing a check found: its ``kind`` (a key of :data:`FIELDS`), what it is ``about`` (a step's
    recording, or the fitted steps' names joined) and ``values``, the numbers it rests on by name.

    Raises ``ValueError`` for a kind it does not know or values that are not that kind's.
    """

    kind: str
    about: str
    values: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in FIELDS:
            raise ValueError(f"motor finding kind {self.kind!r}: not one of {', '.join(FIELDS)}")
        if tuple(self.values) != FIELDS[self.kind]:
            raise ValueError(f"motor finding {self.kind}: values {tuple(self.values)}, expected {FIELDS[self.kind]}")

    @property
    def is_note(self) -> bool:
        """A note to read, not a warning that makes the fit a misfit."""
        return self.kind in NOTE_KINDS
