"""The one recording schema: every processed time series the pipeline writes or reads.

A recording is a CSV whose column names carry their unit (``t_s``, ``theta_rad``,
``v_alpha_V``, ...), with an optional JSON sidecar ``NAME.meta.json`` beside it
(rig, calibration, sample rate, which wheel, provenance). :data:`COLUMNS` declares
every column any writer produces -- ingest of a rig's capture (drop, step, trial),
the simulator (``rwp simulate``), the synthetic recordings (``rwp synth``) -- with
its unit and meaning. A writer writes only declared columns (:func:`write`); every
reader reads through :func:`read`, which checks the names, the numbers and the
time, and reports a bad file in one line naming the file and the column or line.

The raw serial files (``data/raw``: ticks, ADC and PWM counts as they arrived) are
not recordings of this schema; ingest turns them into one.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import pandas as pd

from pipeline.errors import UserError
from pipeline.atomic_files import sha256, sidecar_path, write_csv


@dataclass(frozen=True)
class Column:
    """One declared column: its unit, what it holds, and the largest magnitude any recording of
    this rig holds in it (a larger value is a unit or file mistake, not data)."""

    unit: str
    meaning: str
    limit: float = 1e9


# The limits: a 10-turn pot is 63 rad, the motors' supply 12 V, the wheels' free speed a few
# hundred rad/s, no recording lasts three years; the other columns only exclude nonsense.
COLUMNS: dict[str, Column] = {
    "t_s": Column("s", "time; ingest: control periods since the mode started over the rate "
                       "(a lost frame leaves a gap, never filled in); simulation: the dt grid", 1e8),
    "theta_rad": Column("rad", "rod angle, 0 = upright, pi = hanging: a rig's potentiometer angle "
                               "((adc - upright_counts) * rad_per_count); a simulation's true angle", 1e3),
    "theta_dot_rad_s": Column("rad/s", "rod rate, true (simulation)"),
    "alpha_dot_rad_s": Column("rad/s", "wheel 1 speed relative to the rod, true (simulation)", 1e5),
    "beta_dot_rad_s": Column("rad/s", "wheel 2 speed relative to the rod, true (simulation)", 1e5),
    "v_alpha_V": Column("V", "applied voltage, wheel 1 (rig: v_max * pwm1 / 255)", 1e3),
    "v_beta_V": Column("V", "applied voltage, wheel 2 (rig: v_max * pwm2 / 255)", 1e3),
    "pwm_alpha": Column("count", "signed PWM count, wheel 1 (simulation)"),
    "pwm_beta": Column("count", "signed PWM count, wheel 2 (simulation)"),
    "sigma_rad_s": Column("rad/s", "SMC sliding function (0 for the other laws; simulation)"),
    "theta_meas_rad": Column("rad", "angle the controller measured (simulation; the ADC's with adc "
                                    "sensing)", 1e3),
    "theta_dot_hat_rad_s": Column("rad/s", "controller's rate estimate (simulation; a rig trial: the "
                                           "firmware's, aux / 1000)"),
    "theta_ddot_hat_rad_s2": Column("rad/s^2", "the rod acceleration the controller used (simulation)"),
    "u_Nm": Column("N m", "wheel torque demand (simulation)"),
    "omega_rad_s": Column("rad/s", "motor step: the stepped wheel's speed relative to the rod (rig: the "
                                   "pulse input, aux / 10; NaN without a pulse)", 1e5),
    "voltage_V": Column("V", "motor step: the stepped motor's voltage (v_alpha_V or v_beta_V)", 1e3),
    "released": Column("flag", "drop test: 1 once the firmware flagged the release, else 0"),
}

DROP = ("t_s", "theta_rad")                     # what a drop-test fit reads
STEP = ("t_s", "voltage_V", "omega_rad_s")       # what a motor-step fit reads
CLOSED_LOOP = ("t_s", "theta_rad", "v_alpha_V", "v_beta_V")   # what a trial's metrics read

_UNIT_SUFFIX = ("_rad_s2", "_rad_s", "_rad", "_deg", "_s", "_V", "_Nm", "_ms", "_Hz")


def units(names: Iterable[str]) -> dict[str, str]:
    """``{column: "unit (meaning)"}`` for a sidecar: what each column of a file holds."""
    return {n: f"{COLUMNS[n].unit} ({COLUMNS[n].meaning})" for n in names}


def _quantity(name: str) -> str:
    for suffix in _UNIT_SUFFIX:
        if name.endswith(suffix) and len(name) > len(suffix):
            return name[: -len(suffix)]
    return name


def _unknown(name: str, where: str) -> UserError:
    """Why ``name`` is not a schema column: another unit of a declared quantity, or none at all."""
    q = _quantity(name)
    same = [c for c in COLUMNS if _quantity(c) == q]
    if same:
        return UserError(f"{where}: column {name!r} is not in the recording schema: {q} is recorded "
                         f"as {same[0]!r} [{COLUMNS[same[0]].unit}]")
    return UserError(f"{where}: column {name!r} is not in the recording schema "
                     f"(columns: {', '.join(COLUMNS)})")


def check_names(names: Iterable[str], where: str) -> list[str]:
    """``names`` as schema columns, each once; a one-line error for the first that is not."""
    out: list[str] = []
    for raw in names:
        name = str(raw).strip()
        if name not in COLUMNS:
            raise _unknown(name, where)
        if name in out:
            raise UserError(f"{where}: column {name!r} appears twice")
        out.append(name)
    return out


@dataclass(frozen=True)
class Recording:
    """One recording: its columns as float arrays (schema names), its sidecar and provenance."""

    path: Path
    sha256: str
    columns: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __contains__(self, name: object) -> bool:
        return name in self.columns

    @property
    def t_s(self) -> np.ndarray:
        return self.columns["t_s"]

    @property
    def n(self) -> int:
        return int(self.t_s.size)

    def frame(self) -> pd.DataFrame:
        """The columns as a DataFrame, in the file's order."""
        return pd.DataFrame(self.columns)

    def source(self) -> dict[str, Any]:
        """Provenance entry: file, hash, samples and the sidecar's metadata.

        The sidecar's host-clock fields (:data:`HOST_CLOCK_FIELDS`) are left out:
        they stay in the sidecar, which the entry names. A fit then depends only
        on what its numbers depend on, so recapturing the seeded virtual rig gives
        a byte-identical fit and DVC reruns nothing downstream of it.
        """
        return {"file": str(self.path), "sha256": self.sha256, "samples": self.n,
                "meta": without_host_clock(self.meta), "meta_file": str(sidecar_path(self.path))}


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


def read_meta(path: str | Path) -> dict[str, Any]:
    """The sidecar of ``path`` (checked), or ``{}`` if it has none."""
    mp = sidecar_path(path)
    if not mp.exists():
        return {}
    try:
        meta = json.loads(mp.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserError(f"{mp}: unreadable metadata sidecar ({exc})") from None
    if not isinstance(meta, dict):
        raise UserError(f"{mp}: metadata sidecar must be a JSON object")
    return check_sidecar(meta, mp)


def _checked(frame: pd.DataFrame, where: str, required: tuple[str, ...], finite: tuple[str, ...],
             min_samples: int, line0: int) -> dict[str, np.ndarray]:
    """The frame's columns as float arrays, every check of :func:`read` applied."""
    names = check_names(frame.columns, where)
    missing = [c for c in required if c not in names]
    if missing:
        raise UserError(f"{where}: missing column{'s' if len(missing) > 1 else ''} "
                        f"{', '.join(missing)} (need {', '.join(required)})")
    if "t_s" not in names:
        raise UserError(f"{where}: missing column t_s (every recording has its time)")
    columns: dict[str, np.ndarray] = {}
    for raw, name in zip(frame.columns, names):
        cells = frame[raw]
        values = pd.to_numeric(cells, errors="coerce").to_numpy(dtype=float)
        if name in finite or name == "t_s":
            bad = np.flatnonzero(~np.isfinite(values))
            if bad.size:
                raise UserError(f"{where}: column {name} has {bad.size} NaN or non-numeric value(s), "
                                f"first at line {bad[0] + line0}")
        text = np.asarray(cells.notna()) & ~np.isfinite(values)
        bad = np.flatnonzero(text & ~np.isinf(values))
        if bad.size:
            raise UserError(f"{where} line {bad[0] + line0}: column {name}: {cells.iloc[bad[0]]!r} "
                            f"is not a number")
        limit = COLUMNS[name].limit
        with np.errstate(invalid="ignore"):
            bad = np.flatnonzero(np.abs(values) > limit)
        if bad.size:
            raise UserError(f"{where} line {bad[0] + line0}: {name} = {values[bad[0]]:.6g} is beyond any "
                            f"recording (|{name}| <= {limit:g} {COLUMNS[name].unit})")
        columns[name] = values
    t = columns["t_s"]
    if t.size < min_samples:
        raise UserError(f"{where}: {t.size} samples, too few (need at least {min_samples})")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        raise UserError(f"{where}: time not increasing at line {bad[0] + line0 + 1} "
                        f"(t_s = {t[bad[0]]:.6g} then {t[bad[0] + 1]:.6g})")
    return columns


def read(path: str | Path, required: tuple[str, ...] = ("t_s",), *, finite: tuple[str, ...] | None = None,
         min_samples: int = 1) -> Recording:
    """Read and validate the recording at ``path``, with its sidecar.

    Every column must be declared in :data:`COLUMNS` (a column of the old unit-less
    layout, or another unit of a declared quantity, is named in the error); the
    ``required`` ones must be there and, with those in ``finite`` (default: the
    required ones), hold finite numbers; any other cell may be empty (NaN: not
    recorded at that sample) but not text. ``t_s`` strictly increases; every value
    lies within its column's limit; at least ``min_samples`` rows.

    Raises
    ------
    UserError
        One line naming the file and the column or line.
    """
    path = Path(path)
    if path.is_dir():
        raise UserError(f"{path}: is a folder, not a recording")
    try:
        frame = pd.read_csv(path)
        header = pd.read_csv(path, header=None, nrows=1, dtype=str, keep_default_na=False).iloc[0]
    except FileNotFoundError:
        raise UserError(f"{path}: no such file") from None
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: not a readable CSV ({str(exc).strip().splitlines()[0]})") from None
    frame.columns = check_names(header, str(path))     # as written: pandas renames a repeated one
    columns = _checked(frame, str(path), required, required if finite is None else finite, min_samples, 2)
    return Recording(path=path, sha256=sha256(path), columns=columns, meta=read_meta(path))


def from_frame(frame: pd.DataFrame, meta: Mapping[str, Any] | None = None, name: str = "<memory>",
               required: tuple[str, ...] = ("t_s",), min_samples: int = 1) -> Recording:
    """A recording held in memory (tests, synthetic data, other rigs' files after their importer),
    checked as :func:`read` checks a file; its hash is of its CSV text."""
    columns = _checked(frame, name, required, required, min_samples, 2)
    text = frame.to_csv(index=False)
    return Recording(path=Path(name), sha256=hashlib.sha256(text.encode()).hexdigest(),
                     columns=columns, meta=dict(meta or {}))


def write(path: str | Path, frame: pd.DataFrame | Mapping[str, Any], *,
          float_format: str | None = None) -> Path:
    """Write a recording atomically; every column must be declared in :data:`COLUMNS`, ``t_s`` first.

    A column outside the schema is a programming error (ValueError), never a file a reader
    would refuse later.
    """
    frame = frame if isinstance(frame, pd.DataFrame) else pd.DataFrame(dict(frame))
    try:
        names = check_names(frame.columns, "recording")
    except UserError as exc:
        raise ValueError(str(exc)) from None
    if not names or names[0] != "t_s":
        raise ValueError(f"recording: the first column must be t_s, not {names[:1]}")
    write_csv(path, frame, float_format=float_format)
    return Path(path)

