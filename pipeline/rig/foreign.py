"""Another lab's logger file to a recording, in one command (``rwp ingest LOG --columns ...``).

A foreign log is a delimited text file whose columns are mapped to the recording
schema (:mod:`pipeline.recording`) by name or number: ``--columns t_s=Time,theta=Angle``
(a drop test) or ``t_s=time,voltage=V,omega=speed`` (a motor step). What the schema
needs and the log does not say is given once:

- ``--angle-unit deg|rad|counts`` (``counts`` with ``--counts-per-rev``) and
  ``--zero upright|hanging``: the schema's angle is ``theta_rad``, 0 = upright, pi =
  hanging, so a log zeroed hanging becomes ``pi + angle``;
- ``--angle-scale K`` multiplies the readings first (a logger that prints
  ``counts / 11`` as degrees for a 4000-count encoder: ``K = 11 / (4000/360)`` in
  degrees, or ``--angle-unit counts --angle-scale 11 --counts-per-rev 4000``, which
  also gives the sensor's step; counts printed through a rounded unit are rounded
  back to whole counts);
- ``--rate HZ`` for a log without time stamps: ``t_s = k / rate``; ``--time-unit``
  for one stamped in ms or us;
- ``--speed-unit rad/s|rpm|deg/s`` for a step's speed;
- ``--skip-rows N`` lines before the header (or the data, with ``--no-header``).

The sidecar records where the file came from (its sha256), the mapping and every
conversion, the sample rate, and the sensor's step (``rad_per_count``: from
``--counts-per-rev``, or the readings' printed resolution, the smallest step between
the distinct values), so the fits find the quantisation floor as for a rig's own
capture. Cells are data: a text cell, a blank, or time that does not increase is a
one-line error naming the file, the line and the column, and nothing is written.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline import recording
from pipeline.errors import UserError
from pipeline.atomic_files import check_output, output_set, sha256, write_json

ANGLE_UNITS = ("deg", "rad", "counts")
ZEROS = ("upright", "hanging")
SPEED_UNITS = {"rad/s": 1.0, "rpm": 2 * math.pi / 60, "deg/s": math.pi / 180}
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
# What a mapping's left side may name: the schema quantity (or the column itself) and its column.
TARGETS = {"t": "t_s", "t_s": "t_s", "theta": "theta_rad", "theta_rad": "theta_rad",
           "omega": "omega_rad_s", "omega_rad_s": "omega_rad_s", "voltage": "voltage_V", "voltage_V": "voltage_V"}


@dataclass(frozen=True)
class ForeignFormat:
    """How to read one foreign log (the ``rwp ingest`` options)."""

    columns: dict[str, str]              # schema column -> the log's column name, or its 1-based number
    angle_unit: str = "deg"
    zero: str = "upright"
    rate_hz: float | None = None
    angle_scale: float = 1.0
    counts_per_rev: float | None = None
    time_unit: str = "s"
    speed_unit: str = "rad/s"
    skip_rows: int = 0
    header: bool = True


def parse_columns(text: str) -> dict[str, str]:
    """``t_s=Time,theta=Angle`` as ``{"t_s": "Time", "theta_rad": "Angle"}``; a bad pair is a one-line error."""
    out: dict[str, str] = {}
    for pair in (p.strip() for p in text.split(",") if p.strip()):
        if "=" not in pair:
            raise UserError(f"--columns {text!r}: {pair!r} is not NAME=COLUMN (e.g. t_s=Time,theta=Angle)")
        name, col = (s.strip() for s in pair.split("=", 1))
        if name not in TARGETS:
            raise UserError(f"--columns: {name!r} is not a quantity the schema records (t_s, theta, omega, voltage)")
        if not col:
            raise UserError(f"--columns: {name}= names no column of the log")
        target = TARGETS[name]
        if target in out:
            raise UserError(f"--columns: {name} is mapped twice")
        out[target] = col
    if not out:
        raise UserError("--columns: empty (give e.g. t_s=Time,theta=Angle)")
    return out


def check_format(fmt: ForeignFormat) -> str:
    """The recording's kind (drop or step) from the mapping, after checking the options agree."""
    cols = fmt.columns
    if ("t_s" in cols) == (fmt.rate_hz is not None):
        raise UserError("rwp ingest: give the time as a column (--columns t_s=...) or the sample rate "
                        "(--rate HZ, for a log without time stamps), one of the two")
    if fmt.rate_hz is not None and not (math.isfinite(fmt.rate_hz) and fmt.rate_hz > 0):
        raise UserError(f"--rate {fmt.rate_hz!r}: must be a positive number [Hz]")
    if fmt.angle_unit not in ANGLE_UNITS:
        raise UserError(f"--angle-unit {fmt.angle_unit!r}: must be one of {', '.join(ANGLE_UNITS)}")
    if fmt.angle_unit == "counts" and not fmt.counts_per_rev:
        raise UserError("--angle-unit counts needs --counts-per-rev N (the sensor's counts per revolution)")
    if fmt.zero not in ZEROS:
        raise UserError(f"--zero {fmt.zero!r}: must be upright or hanging")
    if not (math.isfinite(fmt.angle_scale) and fmt.angle_scale > 0):
        raise UserError(f"--angle-scale {fmt.angle_scale!r}: must be a positive number")
    if fmt.speed_unit not in SPEED_UNITS:
        raise UserError(f"--speed-unit {fmt.speed_unit!r}: must be one of {', '.join(SPEED_UNITS)}")
    if fmt.time_unit not in TIME_UNITS:
        raise UserError(f"--time-unit {fmt.time_unit!r}: must be one of {', '.join(TIME_UNITS)}")
    if "theta_rad" in cols and "omega_rad_s" not in cols:
        return "drop"
    if "omega_rad_s" in cols and "voltage_V" in cols:
        return "step"
    raise UserError("--columns: map theta (a drop test or free swing) or omega and voltage (a motor step)")


def _read_table(path: Path, fmt: ForeignFormat) -> tuple[pd.DataFrame, int]:
    """The log as text cells, and the file line of its first data row."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise UserError(f"{path}: cannot read ({exc.strerror})") from None
    if b"\0" in data:
        raise UserError(f"{path}: a binary file, not a text log")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise UserError(f"{path}: not a UTF-8 or ASCII text log (byte {exc.start})") from None
    lines = text.splitlines()[fmt.skip_rows:]
    body = "\n".join(lines)
    if not body.strip():
        raise UserError(f"{path}: no data after the {fmt.skip_rows} skipped line(s)")
    try:
        dialect = csv.Sniffer().sniff(lines[0] if fmt.header else body[:2000], delimiters=",;\t ")
        sep = dialect.delimiter
    except csv.Error:
        sep = ","
    try:
        frame = pd.read_csv(io.StringIO(body), sep=sep, header=0 if fmt.header else None, dtype=str,
                            keep_default_na=False, skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, ValueError) as exc:
        raise UserError(f"{path}: cannot read as a table ({str(exc).strip().splitlines()[-1]})") from None
    frame.columns = [str(c).strip() for c in frame.columns]
    return frame, fmt.skip_rows + (2 if fmt.header else 1)


def _column(frame: pd.DataFrame, path: Path, ref: str, first_line: int) -> np.ndarray:
    """The log's column ``ref`` (its name, or its 1-based number) as finite floats."""
    names = list(frame.columns)
    if ref in names:
        name = ref
    elif ref.isdigit() and 1 <= int(ref) <= len(names):
        name = names[int(ref) - 1]
    else:
        raise UserError(f"{path}: no column {ref!r} (columns: {', '.join(map(str, names)) or 'none'}; "
                        "a number counts from 1)")
    cells = frame[name].astype(str).str.strip()
    values = pd.to_numeric(cells, errors="coerce").to_numpy(float)
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        k = int(bad[0])
        what = "is empty" if cells.iloc[k] == "" else f"= {cells.iloc[k]!r} is not a finite number"
        raise UserError(f"{path} line {first_line + k}: column {name!r} {what}")
    return values


def _resolution(values: np.ndarray) -> float:
    """The readings' printed step: the smallest gap between distinct values (0 if they are not on a grid)."""
    u = np.unique(values)
    if u.size < 2 or u.size > values.size / 4:
        return 0.0
    gaps = np.diff(u)
    gaps = gaps[gaps > 1e-9 * max(1.0, float(np.abs(u).max()))]
    if not gaps.size:
        return 0.0
    step = float(gaps.min())
    # Printed decimals: round the step to the grid the values sit on (0.1 printed as 0.09999999).
    digits = max(0, -int(math.floor(math.log10(step))) + 3)
    return round(step, digits)


def convert(path: Path, fmt: ForeignFormat) -> tuple[pd.DataFrame, dict[str, Any]]:
    """The recording (schema columns) and what its sidecar says about the conversion."""
    kind = check_format(fmt)
    frame, first_line = _read_table(path, fmt)
    n = len(frame)
    out: dict[str, np.ndarray] = {}
    if "t_s" in fmt.columns:
        t = _column(frame, path, fmt.columns["t_s"], first_line) * TIME_UNITS[fmt.time_unit]
        step = np.diff(t)
        bad = np.flatnonzero(~(step > 0))
        if bad.size:
            k = int(bad[0]) + 1
            raise UserError(f"{path} line {first_line + k}: column {fmt.columns['t_s']!r} does not increase "
                            f"({t[k - 1]:.9g} then {t[k]:.9g} s)")
        rate = float((n - 1) / (t[-1] - t[0])) if n > 1 else math.nan
    else:
        t = np.arange(n) / fmt.rate_hz
        rate = float(fmt.rate_hz)
    out["t_s"] = t
    meta: dict[str, Any] = {"kind": kind, "sample_rate_hz": rate}
    if kind == "drop":
        raw = _column(frame, path, fmt.columns["theta_rad"], first_line) * fmt.angle_scale
        if fmt.angle_unit == "counts" and np.all(np.abs(raw - np.round(raw)) <= 0.25):
            raw = np.round(raw)        # counts printed through a rounded unit (e.g. counts / 11 to 2 decimals)
        per_unit = {"deg": math.pi / 180, "rad": 1.0,
                    "counts": 2 * math.pi / fmt.counts_per_rev if fmt.counts_per_rev else 1.0}[fmt.angle_unit]
        theta = raw * per_unit + (math.pi if fmt.zero == "hanging" else 0.0)
        out["theta_rad"] = theta
        if fmt.angle_unit == "counts":
            meta["rad_per_count"] = per_unit
            meta["counts_per_rev"] = fmt.counts_per_rev
        else:
            step = _resolution(raw / fmt.angle_scale) * fmt.angle_scale * per_unit
            if step > 0:
                meta["rad_per_count"] = step
        meta["theta_from"] = (f"{'pi + ' if fmt.zero == 'hanging' else ''}{fmt.angle_scale:g} x "
                              f"{fmt.columns['theta_rad']} [{fmt.angle_unit}] in rad"
                              + (f" ({fmt.counts_per_rev:g} counts per revolution)" if fmt.angle_unit == "counts" else "")
                              + f"; zero {fmt.zero} in the log, 0 = upright here")
    else:
        out["voltage_V"] = _column(frame, path, fmt.columns["voltage_V"], first_line)
        out["omega_rad_s"] = _column(frame, path, fmt.columns["omega_rad_s"], first_line) * SPEED_UNITS[fmt.speed_unit]
        meta["omega_from"] = f"{fmt.columns['omega_rad_s']} [{fmt.speed_unit}] in rad/s"
    return pd.DataFrame(out), meta


def ingest_foreign(path: Path, fmt: ForeignFormat, out: Path | None = None,
                   processed_root: Path = Path("data/processed")) -> Path:
    """Convert the foreign log at ``path`` into ``out`` (default ``processed_root/<kind>/<stem>.csv``)
    and its sidecar, both or neither."""
    path = Path(path)
    if path.is_dir():
        raise UserError(f"{path}: is a folder, not a log")
    if not path.exists():
        raise UserError(f"{path}: no such log")
    kind = check_format(fmt)
    out = Path(out) if out is not None else Path(processed_root) / kind / (path.stem + ".csv")
    check_output(out)
    frame, extra = convert(path, fmt)
    if len(frame) < 2:
        raise UserError(f"{path}: fewer than two rows of data")
    meta = {
        **extra,
        "source": f"external log {path.name}",
        "source_file": str(path), "source_sha256": sha256(path),
        "produced_by": "rwp ingest --columns",
        "mapping": dict(fmt.columns),
        "conversion": {"angle_unit": fmt.angle_unit, "zero": fmt.zero, "angle_scale": fmt.angle_scale,
                       "counts_per_rev": fmt.counts_per_rev, "rate_hz": fmt.rate_hz, "time_unit": fmt.time_unit,
                       "speed_unit": fmt.speed_unit, "skip_rows": fmt.skip_rows, "header": fmt.header},
        "columns": recording.units(frame.columns),
    }
    with output_set(out.parent, last="") as tmp:
        recording.write(tmp / out.name, frame, float_format=None)      # raw data keeps every bit
        write_json(tmp / (out.stem + ".meta.json"), meta, exact=True)
    return out
