"""Processed recordings read for identification: drop tests and motor step responses.

Both are recordings of the one schema (:mod:`pipeline.recording`), read by its reader:
a drop test needs ``t_s`` [s] and ``theta_rad`` [rad, 0 = upright, pi = hanging]; a
step response ``t_s`` [s], ``voltage_V`` [V] and ``omega_rad_s`` [rad/s, wheel speed
relative to the rod]. Other schema columns are carried along. A JSON sidecar
``NAME.meta.json`` beside the CSV, where present, supplies metadata (rig, sample rate,
ADC resolution, which wheel); it travels with the recording into the fit's provenance.

Every problem with a file is a :class:`~pipeline.errors.UserError` whose
message names the file and the problem.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import UserError
from pipeline import recording as schema
from pipeline.atomic_files import sidecar_path
from pipeline.model.params import pot_rad_per_count
from pipeline.recording import (HOST_CLOCK_FIELDS, SIDECAR_NUMBERS, Recording as Recording, check_sidecar,  # noqa: F401
                                from_frame, without_host_clock)

DROP_COLUMNS = schema.DROP
STEP_COLUMNS = schema.STEP


def meta_path(path: str | Path) -> Path:
    """The sidecar of ``NAME.csv``: ``NAME.meta.json`` beside it (:func:`pipeline.atomic_files.sidecar_path`)."""
    return sidecar_path(path)


def read_drop(path: str | Path, min_samples: int = 200) -> Recording:
    """A drop test: ``t_s`` [s], ``theta_rad`` [rad]."""
    return schema.read(path, DROP_COLUMNS, min_samples=min_samples)


def read_step(path: str | Path, min_samples: int = 50) -> Recording:
    """A motor step response: ``t_s`` [s], ``voltage_V`` [V], ``omega_rad_s`` [rad/s]."""
    return schema.read(path, STEP_COLUMNS, min_samples=min_samples)


def step_wheel(recs: list[Recording], wheel: int | None = None) -> int:
    """The wheel the steps drove: ``wheel`` (checked against the sidecars), else the one their
    sidecars name; ``UserError`` naming the first file when they name none, or disagree."""
    sidecar: set[Any] = {r.meta.get("wheel") for r in recs} - {None}
    if wheel is None:
        if len(sidecar) != 1:
            raise UserError(f"{recs[0].path}: give --wheel 1 or 2 (the sidecars do not say which wheel"
                            + (f"; they disagree: {sorted(sidecar)}" if len(sidecar) > 1 else "") + ")")
        return int(next(iter(sidecar)))
    if sidecar and sidecar != {wheel}:
        raise UserError(f"{recs[0].path}: --wheel {wheel} but the sidecar says wheel {sorted(sidecar)}")
    return int(wheel)


def angle_quantum(theta_rad: np.ndarray, meta: dict[str, Any]) -> float:
    """The angle sensor's step [rad]: from the sidecar if it says, else from the data.

    The sidecar may give ``rad_per_count``, ``counts_per_rev`` (an incremental
    encoder) or ``adc_bits`` with ``pot_turns``,
    at its top level or in a ``calibration`` object (as the capture stage
    writes). From the data: the smallest spacing of the distinct values, if
    the values sit on a grid (far fewer distinct values than samples);
    otherwise 0.
    """
    if isinstance(meta.get("calibration"), dict):
        meta = {**meta["calibration"], **{k: v for k, v in meta.items() if k != "calibration"}}
    if "rad_per_count" in meta:
        return float(meta["rad_per_count"])
    if "counts_per_rev" in meta and meta["counts_per_rev"]:     # incremental encoder
        return 2 * math.pi / float(meta["counts_per_rev"])
    if "adc_bits" in meta and "pot_turns" in meta:
        return pot_rad_per_count(float(meta["pot_turns"]), float(meta["adc_bits"]))
    values = np.unique(theta_rad)
    if values.size < 2 or values.size > theta_rad.size / 4:
        return 0.0
    gaps = np.diff(values)
    gaps = gaps[gaps > 1e-12 * max(1.0, float(np.abs(values).max()))]
    return float(gaps.min()) if gaps.size else 0.0
