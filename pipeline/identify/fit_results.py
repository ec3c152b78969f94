"""The friction fit and the motor fit as typed values, with one reader and one writer each.

:func:`pipeline.identify.friction.fit_friction` returns a :class:`FrictionFit`,
:func:`pipeline.identify.motor_fit.fit_motor` a :class:`MotorFit`; ``rwp fit friction|motor``
add the held-out validation, the figures and the parameters' provenance with
:func:`dataclasses.replace` and write them with :func:`write`. On disk each is the mapping of
its ``to_dict`` (``data/processed/friction.json``, ``motor.json``): the keys, their order and
the keys present only sometimes (a one-sided ``<name>_upper`` per friction term at its bound,
the motor's dead-zone ``V0`` and its model's extra term, the basis's assumptions) are the
report's, the notebooks' and the CI number check's, and :func:`read_friction` /
:func:`read_motor` take them back to an equal value.

Both also read as a mapping by the file's keys (``fit["Cv"]``, ``fit.get("V0", 0.0)``), so
code written against the JSON reads the typed value unchanged.

What ``--friction`` and ``--motor`` compose into the parameters is read by
:func:`pipeline.model.fit_overrides.read_fit`: the handful of identified values a hand-written
file may hold too, below this layer.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pipeline.atomic_files import read_record, write_json

if TYPE_CHECKING:
    from pipeline.identify.drop_verdict import FrictionVerdict
    from pipeline.identify.motor_findings import MotorFinding

# keys a stage adds after the fit, in the order it adds them
STAGE_FIELDS = ("validation", "params_file", "parameters", "figures")


class _FileMapping(Mapping[str, Any]):
    """Read access by the file's keys (what code written against the JSON expects)."""

    def to_dict(self) -> dict[str, Any]:   # pragma: no cover - each class defines it
        raise NotImplementedError

    def __getitem__(self, key: str) -> Any:
        return self.to_dict()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self.to_dict())

    def __len__(self) -> int:
        return len(self.to_dict())

    def _stage_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in STAGE_FIELDS if getattr(self, k) is not None}


def _take(cls: type, doc: Mapping[str, Any], skip: tuple[str, ...] = ()) -> dict[str, Any]:
    """``doc``'s value of each field of ``cls`` (a required one missing: ``KeyError``)."""
    out = {}
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        if f.name in doc:
            out[f.name] = doc[f.name]
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise KeyError(f.name)
    return out


@dataclasses.dataclass(frozen=True, eq=True)
class FrictionFit(_FileMapping):
    """Friction and rod inertia fitted to free swings (:func:`pipeline.identify.friction.fit_friction`).

    Values in SI units: ``Cv`` [N m s/rad], ``Cc`` [N m], ``Cq`` [N m s^2/rad^2], ``I`` [kg m^2],
    each with ``*_stderr``; the shared ratios of the free response (``G_over_I`` [1/s^2], ...);
    the verdict (``good``, ``misfit``) with its one-line ``verdict_reason``, the ``faults``
    found and the ``notes`` to read before trusting the numbers; the candidates and their
    comparison; the wheel hypotheses; the standard errors by method; the solver's record; each
    recording's window and start (``drops``) and the ``sources`` with their sha256. ``upper``
    holds the one-sided 2-stderr limit of each friction term at its bound 0 (``at_bounds``),
    written as ``<name>_upper``. ``validation``, ``params_file``, ``parameters`` and ``figures``
    are the stage's.
    """

    model: str
    verdict: str
    verdict_reason: str
    faults: list[dict[str, Any]]
    choice: str
    candidates: list[dict[str, Any]]
    comparison: dict[str, Any]
    Cv: float
    Cv_stderr: float
    Cc: float
    Cc_stderr: float
    Cq: float
    Cq_stderr: float | None
    I: float  # noqa: E741 (the paper's symbol)
    I_stderr: float
    G_over_I: float
    G_over_I_stderr: float
    Cv_over_I: float
    Cc_over_I: float
    Cq_over_I: float
    swings_used: float
    wheels: str
    wheels_verdict: str
    wheel_hypotheses: dict[str, Any]
    rmse_deg: float
    sensor_floor_deg: float
    n_samples: int
    n_drops: int
    n_eff: float
    adc_noise_counts: float | None
    stderr_method: str
    stderr_hac: dict[str, float]
    stderr_iid: dict[str, float]
    stderr_optimiser: dict[str, float]
    between_recordings: dict[str, Any] | None
    assumptions: dict[str, Any]
    correlation: dict[str, float]
    at_bounds: list[str]
    notes: list[str]
    solver: dict[str, Any]
    paper: dict[str, float]
    drops: list[dict[str, Any]]
    sources: list[dict[str, str]]
    adc_noise_from: str | None = None
    upper: dict[str, float] = dataclasses.field(default_factory=dict)
    # the verdict and its cause as values, the words were built from: the fit's, not the file's (read back: None)
    judgement: FrictionVerdict | None = dataclasses.field(default=None, compare=False)
    validation: list[dict[str, Any]] | None = None
    params_file: str | None = None
    parameters: dict[str, Any] | None = None
    figures: list[str] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The file's mapping, in its key order."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            name = f.name
            if name in ("adc_noise_from", "upper", "judgement") or name in STAGE_FIELDS:
                continue
            out[name] = getattr(self, name)
            if name == "adc_noise_counts" and self.adc_noise_from is not None:
                out["adc_noise_from"] = self.adc_noise_from
            if name == "at_bounds":
                out.update({f"{k}_upper": u for k, u in self.upper.items()})
        return {**out, **self._stage_dict()}

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> FrictionFit:
        """The fit in ``doc`` (the file's mapping); ``KeyError`` names a missing field."""
        upper = {k[:-len("_upper")]: v for k, v in doc.items() if k.endswith("_upper")}
        return cls(**_take(cls, doc, skip=("upper",)), upper=upper)


@dataclasses.dataclass(frozen=True, eq=True)
class MotorFit(_FileMapping):
    """A wheel's motor fitted to voltage steps (:func:`pipeline.identify.motor_fit.fit_motor`).

    ``K`` [rad/s/V], ``tau`` [s], ``dead_time`` [s] with ``*_stderr``; the derived ``Kt``
    [N m/A], ``Kv`` [V s/rad], ``Ra`` [ohm], ``b`` [N m s/rad] on the stated ``basis`` and
    ``assumption``; the verdict with its ``verdict_reason``, ``warnings`` and ``notes``; the
    candidate models and the one kept (``model``); the steps' scatter and the voltage check; the
    solver's record, each step (``steps``) and the ``sources``. Present only sometimes: ``V0``
    (a dead zone the steps show), the kept model's ``extra`` term (its name, value and stderr:
    ``tau_e_ratio``, ``inv_accel``), and the basis's stderrs and assumptions
    (``Kt_stderr``, ``Ra_assumption`` with a measured Ra; ``Ra_stderr``, ``Kt_assumption``
    from the rated no-load speed; ``Kv_assumption`` with either).
    """

    wheel: int
    verdict: str
    verdict_reason: str
    warnings: list[str]
    model: str
    model_description: str
    K: float
    K_stderr: float
    tau: float
    tau_stderr: float
    dead_time: float
    dead_time_stderr: float
    Kt: float
    Kv: float
    Ra: float
    b: float
    b_stderr: float
    drag_ratio: float
    K_Kv: float
    K_Kv_stderr: float
    J: float
    J_assumption: str
    basis: str
    assumption: str
    from_no_load_speed: dict[str, Any]
    from_measured_Ra: dict[str, Any] | None
    rmse_rad_s: float
    n_samples: int
    n_effective: float
    stderr_method: str
    stderr_iid: dict[str, float]
    stderr_optimiser: dict[str, float]
    hac_lag_samples: list[int]
    notes: list[str]
    candidates: list[dict[str, Any]]
    between_steps: dict[str, Any] | None
    voltage_check: dict[str, Any] | None
    solver: dict[str, Any]
    paper: dict[str, float]
    steps: list[dict[str, Any]]
    sources: list[dict[str, str]]
    V0: float | None = None
    V0_stderr: float | None = None
    extra: tuple[str, float, float | None] | None = None      # (name, value, stderr or None at a bound)
    Kt_stderr: float | None = None
    Ra_assumption: str | None = None
    Ra_stderr: float | None = None
    Kt_assumption: str | None = None
    Kv_assumption: str | None = None
    # the checks' findings the words were built from: the fit's, not the file's (read back: none)
    findings: tuple[MotorFinding, ...] = dataclasses.field(default=(), compare=False)
    validation: list[dict[str, Any]] | None = None
    params_file: str | None = None
    parameters: dict[str, Any] | None = None
    figures: list[str] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The file's mapping, in its key order."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
               if f.name not in _MOTOR_TAIL and f.name not in STAGE_FIELDS}
        if self.V0 is not None:
            out["V0"], out["V0_stderr"] = self.V0, self.V0_stderr
        if self.extra is not None:
            name, value, stderr = self.extra
            out[name], out[f"{name}_stderr"] = value, stderr
        if self.from_measured_Ra:
            out.update({"Kt_stderr": self.Kt_stderr, "Ra_assumption": self.Ra_assumption,
                        "Kv_assumption": self.Kv_assumption})
        else:
            out.update({"Ra_stderr": self.Ra_stderr, "Kt_assumption": self.Kt_assumption,
                        "Kv_assumption": self.Kv_assumption})
        return {**out, **self._stage_dict()}

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> MotorFit:
        """The fit in ``doc`` (the file's mapping); ``KeyError`` names a missing field."""
        from pipeline.identify.motor_models import EXTRA

        model: Any = doc.get("model")      # any JSON value: EXTRA names the models with an extra parameter
        name = EXTRA.get(model)
        extra = (name, doc[name], doc.get(f"{name}_stderr")) if name else None
        return cls(**_take(cls, doc, skip=("extra",)), extra=extra)


_MOTOR_TAIL = ("V0", "V0_stderr", "extra", "findings", "Kt_stderr", "Ra_assumption", "Ra_stderr", "Kt_assumption",
               "Kv_assumption")


def write(path: str | Path, fit: FrictionFit | MotorFit) -> None:
    """Write a fit as JSON at the written precision (:func:`pipeline.atomic_files.write_json`)."""
    write_json(path, fit.to_dict())


def read_friction(path: str | Path) -> FrictionFit:
    """The friction fit in ``path`` (``rwp fit friction``); anything else is one :class:`UserError` line."""
    fit: FrictionFit = read_record(path, "a friction fit", FrictionFit.from_dict)
    return fit


def read_motor(path: str | Path) -> MotorFit:
    """The motor fit in ``path`` (``rwp fit motor``); anything else is one :class:`UserError` line."""
    fit: MotorFit = read_record(path, "a motor fit", MotorFit.from_dict)
    return fit
