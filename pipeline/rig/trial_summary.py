"""A set of trials' summary (``rwp trial``, ``data/processed/trial/<label>_<law>.json``) as one typed value.

:class:`TrialSummary` holds what the set ran (law, gains, estimator, allocation, start angle,
the firmware model composed from the identification and the overrides), where (a virtual rig
or hardware, its id and firmware), each repeat's metrics (:func:`pipeline.rig.trial_metrics.trial_metrics`)
and their mean and spread (:func:`pipeline.sim.metrics.summarise`). :func:`write` and
:func:`read` are its one writer and reader; the layout is the report's, the notebooks' and the CI
number check's. :func:`summary_line` is its words.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from pipeline.atomic_files import read_record, write_json

METRICS_FROM = "measured angle (ADC) and PWM voltages, as the paper's experiment"


@dataclasses.dataclass(frozen=True)
class TrialSummary:
    """A set of trials, as its summary file holds it.

    Attributes
    ----------
    controller, label : str
        The law, and the set's name (``params``, ``tuned``, ``published``, ...).
    gains : dict of str to float
        The law's gains by name, as the host sent them.
    gains_file : str or None
        The ``rwp tune`` output they came from, if any.
    source : dict
        ``port``, ``kind`` (``virtual_rig`` or ``hardware``), ``rig_id``, ``firmware``, ``params_file``.
    estimator, allocation : str
        ``control.estimator`` and ``control.allocation`` of the set.
    theta0_deg, duration_s : float
        The operator's hold angle [deg] and each repeat's length [s].
    firmware_model : dict
        The identified values, the override files, the parameters' provenance and the model
        sections the rig's firmware model ran with.
    repeats : list of dict
        Each complete repeat's metrics with its ``raw`` and ``processed`` recordings, ``repeat``
        and ``seed`` (the metrics' keys are :data:`pipeline.sim.metrics.METRIC_KEYS` and the
        link's counters).
    summary : dict
        Mean, standard deviation, min, max and count of each metric over ``repeats``.
    incomplete_repeats : list of dict
        Repeats an interruption or a lost rig cut short, redone by ``--resume``: not averaged.
    metrics_from : str
        What the metrics were computed from (the measured angle and PWM voltages).
    lqr : dict or None
        The LQR's design (weights, gain, closed-loop poles) when the law is ``lqr``.
    """

    controller: str
    label: str
    gains: dict[str, float]
    gains_file: str | None
    source: dict[str, Any]
    estimator: str
    allocation: str
    theta0_deg: float
    firmware_model: dict[str, Any]
    duration_s: float
    repeats: list[dict[str, Any]]
    summary: dict[str, dict[str, Any]]
    incomplete_repeats: list[dict[str, Any]]
    metrics_from: str = METRICS_FROM
    lqr: dict[str, Any] | None = None

    @property
    def virtual(self) -> bool:
        """Whether the trials ran on a virtual rig."""
        return self.source.get("kind") == "virtual_rig"

    def to_dict(self) -> dict[str, Any]:
        """The file's mapping, in its key order (``lqr`` only for the LQR)."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "lqr"}
        if self.lqr is not None:
            out["lqr"] = self.lqr
        return out

    @classmethod
    def from_dict(cls, doc: dict[str, Any]) -> TrialSummary:
        """The set of trials in ``doc``; ``KeyError`` names a missing field (:func:`read` says which file)."""
        fields = {f.name: f for f in dataclasses.fields(cls)}
        return cls(**{name: doc[name] for name, f in fields.items()
                      if name in doc or f.default is dataclasses.MISSING})


def write(path: str | Path, summary: TrialSummary) -> None:
    """Write ``summary`` as JSON at the written precision (:func:`pipeline.atomic_files.write_json`)."""
    write_json(path, summary.to_dict())


def read(path: str | Path) -> TrialSummary:
    """The set of trials in ``path`` (``rwp trial``'s summary); anything else is one :class:`UserError` line."""
    return read_record(path, "a trial result", TrialSummary.from_dict)


def summary_line(summary: TrialSummary, where: str | Path) -> str:
    """The set's one line: IAE, ITAE and RMS volts, mean and spread over the repeats."""
    s = summary.summary
    return (f"{summary.controller} ({summary.label}): IAE {s['iae']['mean']:.3f} +- {s['iae']['std']:.3f} deg s, "
            f"ITAE {s['itae']['mean']:.3f} +- {s['itae']['std']:.3f} deg s^2, RMS V "
            f"{s['rms_v_alpha']['mean']:.2f}/{s['rms_v_beta']['mean']:.2f} V over {len(summary.repeats)} "
            f"repeats -> {where}")
