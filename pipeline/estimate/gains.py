"""The fixed-gain estimator's numbers as one typed value, and its one reader and writer.

:func:`pipeline.estimate.loop.fixed_gains` computes an :class:`EstimatorGains`; the
controller vector, the firmware header, the virtual firmware, the tuner and the
trial's request read its fields by name. On disk (``rwp estimate gains --out``,
``data/processed/estimator_gains.json``) it is the mapping of :meth:`EstimatorGains.to_dict`,
with the estimator's name and the parameters' provenance beside it; those extra keys
are the file's, not the gains', and :meth:`EstimatorGains.from_dict` passes over them.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from pipeline.atomic_files import read_record, write_json

Vector3 = tuple[float, float, float]

# the noise intensities each model kind is tuned by (params.estimate)
NOISE_FIELDS = {"kinematic": ("jerk_psd",), "model": ("bias_psd", "accel_psd")}


def _floats(values: Any, n: int, name: str) -> tuple[float, ...]:
    out = tuple(float(v) for v in values)
    if len(out) != n:
        raise ValueError(f"{name}: {len(out)} values, not {n}")
    return out


@dataclasses.dataclass(frozen=True)
class EstimatorGains:
    """A fixed-gain estimator at the controller rate.

    Attributes
    ----------
    kind : {"kinematic", "model"}
        The state space: constant acceleration, or model-aided (disturbance acceleration).
    ts : float
        Sample period [s].
    rate_hz : float
        Controller rate [Hz] (``1 / ts``).
    F : tuple of three 3-tuples
        State transition over one period.
    B : 3-tuple
        Input column (the known wheel reaction, model-aided; zeros kinematic).
    K : 3-tuple
        The gain the loop applies (steady-state Kalman gain with the update's variance).
    deadzone_rad : float
        Half an ADC step with the dead-zone update, else 0 [rad].
    law_uses_estimate : bool
        Whether the law reads the estimated angle instead of the raw code's.
    friction : 3-tuple
        ``(Cv, Cc, Cq) / I_rod`` in the prediction [1/s, rad/s^2, 1/rad], or zeros.
    R, R_update : float
        Measurement variance of the plain Kalman filter and of the loop's update [rad^2].
    jerk_psd : float or None
        White jerk PSD [rad^2/s^5] (kinematic only).
    bias_psd, accel_psd : float or None
        Disturbance random-walk PSD [rad^2/s^5] and white acceleration PSD [rad^2/s^3]
        (model-aided only).
    K_linear : 3-tuple or None
        The plain steady-state Kalman gain (None when computed ``loop_only``).
    std_filt : 3-tuple or None
        Steady-state standard deviations of ``(theta, thd, a)`` of the linear filter
        [rad, rad/s, rad/s^2] (None when computed ``loop_only``).
    """

    kind: str
    ts: float
    rate_hz: float
    F: tuple[Vector3, Vector3, Vector3]
    B: Vector3
    K: Vector3
    deadzone_rad: float
    law_uses_estimate: bool
    friction: Vector3
    R: float
    R_update: float
    jerk_psd: float | None = None
    bias_psd: float | None = None
    accel_psd: float | None = None
    K_linear: Vector3 | None = None
    std_filt: Vector3 | None = None

    def __post_init__(self) -> None:
        if self.kind not in NOISE_FIELDS:
            raise ValueError(f"kind {self.kind!r}: must be one of {', '.join(NOISE_FIELDS)}")
        missing = [f for f in NOISE_FIELDS[self.kind] if getattr(self, f) is None]
        if missing:
            raise ValueError(f"{self.kind} gains need {', '.join(missing)}")

    @property
    def noise(self) -> dict[str, float]:
        """The noise intensities of this kind, by name (``params.estimate``'s keys)."""
        return {f: float(getattr(self, f)) for f in NOISE_FIELDS[self.kind]}

    def to_dict(self) -> dict[str, Any]:
        """The on-disk mapping: plain floats and lists, in the file's key order."""
        out: dict[str, Any] = {
            "kind": self.kind, "ts": self.ts, "rate_hz": self.rate_hz,
            "F": [list(row) for row in self.F], "B": list(self.B), "K": list(self.K),
            "deadzone_rad": self.deadzone_rad, "law_uses_estimate": self.law_uses_estimate,
            "friction": list(self.friction), "R": self.R, "R_update": self.R_update,
            **self.noise,
        }
        if self.K_linear is not None:
            out["K_linear"] = list(self.K_linear)
        if self.std_filt is not None:
            out["std_filt"] = list(self.std_filt)
        return out

    @classmethod
    def from_dict(cls, doc: dict[str, Any]) -> EstimatorGains:
        """The gains of an on-disk mapping (other keys, the file's provenance, are passed over).

        Raises ``KeyError``, ``TypeError`` or ``ValueError`` on a mapping that is not gains;
        :func:`read` turns them into one line naming the file.
        """
        kind = doc["kind"]
        fric = list(doc["friction"])
        if len(fric) == 2:          # gains written before the drag term have two
            fric.append(0.0)
        opt = {f: float(doc[f]) for f in ("jerk_psd", "bias_psd", "accel_psd") if doc.get(f) is not None}
        for f in ("K_linear", "std_filt"):
            if doc.get(f) is not None:
                opt[f] = _floats(doc[f], 3, f)
        F = tuple(_floats(row, 3, "F") for row in doc["F"])
        if len(F) != 3:
            raise ValueError(f"F: {len(F)} rows, not 3")
        return cls(kind=str(kind), ts=float(doc["ts"]), rate_hz=float(doc["rate_hz"]),
                   F=F,  # type: ignore[arg-type]
                   B=_floats(doc["B"], 3, "B"), K=_floats(doc["K"], 3, "K"),  # type: ignore[arg-type]
                   deadzone_rad=float(doc["deadzone_rad"]), law_uses_estimate=bool(doc["law_uses_estimate"]),
                   friction=_floats(fric, 3, "friction"),  # type: ignore[arg-type]
                   R=float(doc["R"]), R_update=float(doc["R_update"]), **opt)


def write(path: str | Path, gains: EstimatorGains, **beside: Any) -> None:
    """Write ``gains`` to ``path`` at the written precision, ``beside`` (the estimator's name first,
    the parameters' provenance after) around them as the file has always held them."""
    first = {k: beside.pop(k) for k in ("estimator",) if k in beside}
    write_json(path, {**first, **gains.to_dict(), **beside})


def read(path: str | Path) -> EstimatorGains:
    """The gains in ``path`` (the output of ``rwp estimate gains --out``); a clear ``UserError`` if not."""
    return read_record(path, "estimator gains", EstimatorGains.from_dict)
