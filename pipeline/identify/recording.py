"""Processed recordings read for identification: drop tests and motor step responses.

A drop test is a CSV with columns ``t`` [s] and ``theta`` [rad, 0 = upright,
pi = hanging]; a step response has ``t`` [s], ``voltage`` [V] and ``omega``
[rad/s, wheel speed relative to the rod]. Extra columns are ignored. A JSON
sidecar ``NAME.meta.json`` beside the CSV, where present, supplies metadata
(rig, sample rate, ADC resolution, which wheel); it travels with the
recording into the fit's provenance.

Every problem with a file is a :class:`~pipeline.errors.UserError` whose
message names the file and the problem.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline.errors import UserError
from pipeline.io import sha256, sidecar_path

DROP_COLUMNS = ("t", "theta")
STEP_COLUMNS = ("t", "voltage", "omega")


@dataclass(frozen=True)
class Recording:
    """One recording: named columns as float arrays, its sidecar and provenance."""

    path: Path
    sha256: str
    columns: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def t_s(self) -> np.ndarray:
        return self.columns["t"]

    @property
    def n(self) -> int:
        return int(self.t_s.size)

    def source(self) -> dict[str, Any]:
        """Provenance entry: file, hash, samples and the sidecar's metadata.

        The sidecar's host-clock fields (:data:`HOST_CLOCK_FIELDS`) are left out:
        they stay in the sidecar, which the entry names. A fit then depends only
        on what its numbers depend on, so recapturing the seeded virtual rig gives
        a byte-identical fit and DVC reruns nothing downstream of it.
        """
        return {"file": str(self.path), "sha256": self.sha256, "samples": self.n,
                "meta": without_host_clock(self.meta), "meta_file": str(meta_path(self.path))}


# When a capture ran and when its frames reached the host, and the raw files' hashes (the raw
# CSV has a host-time column): true of one capture, not of the data a fit is computed from.
HOST_CLOCK_FIELDS = ("started_utc", "source_sha256", "source_meta_sha256")


def without_host_clock(meta: dict[str, Any]) -> dict[str, Any]:
    """``meta`` without :data:`HOST_CLOCK_FIELDS` and the events' ``t_host_s``."""
    out = {k: v for k, v in meta.items() if k not in HOST_CLOCK_FIELDS}
    if isinstance(out.get("events"), list):
        out["events"] = [{k: v for k, v in e.items() if k != "t_host_s"} if isinstance(e, dict) else e
                         for e in out["events"]]
    return out


# no recording of this rig holds a larger magnitude (units of the column): a 10-turn pot is
# 63 rad, the motors' supply 12 V, the wheels' free speed a few hundred rad/s
MAGNITUDE_LIMITS = {"theta": 1e3, "voltage": 1e3, "omega": 1e5, "t": 1e8}


def meta_path(path: str | Path) -> Path:
    """The sidecar of ``NAME.csv``: ``NAME.meta.json`` beside it (:func:`pipeline.io.sidecar_path`)."""
    return sidecar_path(path)


def _read_meta(path: Path) -> dict[str, Any]:
    mp = meta_path(path)
    if not mp.exists():
        return {}
    try:
        meta = json.loads(mp.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise UserError(f"{mp}: unreadable metadata sidecar ({exc})") from None
    if not isinstance(meta, dict):
        raise UserError(f"{mp}: metadata sidecar must be a JSON object")
    return check_sidecar(meta, mp)


# sidecar fields the fits and the estimator read: (must be positive, must be whole)
SIDECAR_NUMBERS = {"rad_per_count": (True, False), "adc_bits": (True, True), "pot_turns": (True, False),
                   "sample_rate_hz": (True, False), "rate_hz": (True, False), "upright_counts": (False, False)}


def check_sidecar(meta: dict[str, Any], where: Path) -> dict[str, Any]:
    """The sidecar's calibration and wheel, type- and range-checked (top level or ``calibration``)."""
    scopes = [("", meta)] + ([("calibration.", meta["calibration"])]
                             if isinstance(meta.get("calibration"), dict) else [])
    for prefix, scope in scopes:
        for key, (positive, whole) in SIDECAR_NUMBERS.items():
            if key not in scope:
                continue
            v = scope[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise UserError(f"{where}: field {prefix}{key} must be a finite number, not {json.dumps(v)}")
            if positive and not v > 0:
                raise UserError(f"{where}: field {prefix}{key} must be positive, not {v}")
            if whole and v != int(v):
                raise UserError(f"{where}: field {prefix}{key} must be a whole number, not {v}")
    if "wheel" in meta and meta["wheel"] not in (1, 2):
        raise UserError(f"{where}: field wheel must be 1 or 2, not {json.dumps(meta['wheel'])}")
    return meta


def read_recording(path: str | Path, required: tuple[str, ...], min_samples: int) -> Recording:
    """Read and validate a recording with the ``required`` columns.

    Raises
    ------
    UserError
        Missing file or columns, non-numeric values or NaNs, time not strictly
        increasing, or fewer than ``min_samples`` rows.
    """
    path = Path(path)
    try:
        frame = pd.read_csv(path)
    except FileNotFoundError:
        raise UserError(f"{path}: no such file") from None
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: not a readable CSV ({str(exc).splitlines()[0]})") from None
    frame.columns = [str(c).strip() for c in frame.columns]
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise UserError(f"{path}: missing column{'s' if len(missing) > 1 else ''} "
                        f"{', '.join(missing)} (need {', '.join(required)})")
    columns = {}
    for name in required:
        values = pd.to_numeric(frame[name], errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise UserError(f"{path}: column {name} has {bad.size} NaN or non-numeric value(s), "
                            f"first at line {bad[0] + 2}")
        limit = MAGNITUDE_LIMITS.get(name, 1e9)
        bad = np.flatnonzero(np.abs(values) > limit)
        if bad.size:
            raise UserError(f"{path} line {bad[0] + 2}: {name} = {values[bad[0]]:.6g} is beyond any "
                            f"recording (|{name}| <= {limit:g})")
        columns[name] = values
    t = columns["t"]
    if t.size < min_samples:
        raise UserError(f"{path}: {t.size} samples, too few (need at least {min_samples})")
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        raise UserError(f"{path}: time not increasing at line {bad[0] + 3} "
                        f"(t = {t[bad[0]]:.6g} then {t[bad[0] + 1]:.6g})")
    return Recording(path=path, sha256=sha256(path), columns=columns, meta=_read_meta(path))


def read_drop(path: str | Path, min_samples: int = 200) -> Recording:
    """A drop test: ``t`` [s], ``theta`` [rad]."""
    return read_recording(path, DROP_COLUMNS, min_samples)


def read_step(path: str | Path, min_samples: int = 50) -> Recording:
    """A motor step response: ``t`` [s], ``voltage`` [V], ``omega`` [rad/s]."""
    return read_recording(path, STEP_COLUMNS, min_samples)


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
        return 2 * math.pi * float(meta["pot_turns"]) / 2.0 ** float(meta["adc_bits"])
    values = np.unique(theta_rad)
    if values.size < 2 or values.size > theta_rad.size / 4:
        return 0.0
    gaps = np.diff(values)
    gaps = gaps[gaps > 1e-12 * max(1.0, float(np.abs(values).max()))]
    return float(gaps.min()) if gaps.size else 0.0


def from_frame(frame: pd.DataFrame, meta: dict[str, Any] | None = None, name: str = "<memory>") -> Recording:
    """A recording held in memory (tests, synthetic data); its hash is of the CSV text."""
    import hashlib

    text = frame.to_csv(index=False)
    columns = {c: frame[c].to_numpy(dtype=float) for c in frame.columns}
    return Recording(path=Path(name), sha256=hashlib.sha256(text.encode()).hexdigest(),
                     columns=columns, meta=dict(meta or {}))
