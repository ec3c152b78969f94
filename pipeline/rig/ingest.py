"""Raw recordings to the processed series the identification stage reads.

A raw file keeps the telemetry as it arrived (ticks, ADC counts, PWM counts,
aux, mode, flags); ingest converts it with the calibration in its sidecar:

- ``t_s`` [s]: control periods since the mode started (tick, unwrapped mod 65 536) over the rate;
  lost frames leave gaps, never filled in;
- ``theta_rad`` [rad]: ``(adc - upright_counts) * rad_per_count``, 0 = upright, pi = hanging (a drop
  test too);
- ``v_alpha_V``, ``v_beta_V`` [V]: ``v_max * pwm / 255`` (docs/model.md section 4);
- ``omega_rad_s`` [rad/s]: step mode, the pulse input's wheel speed (``aux`` / 10); NaN otherwise;
- ``voltage_V`` [V]: step mode, the stepped motor's voltage (what the motor fit reads);
- ``theta_dot_hat_rad_s`` [rad/s]: trial mode, the firmware's rate estimate (``aux`` / 1000);
- ``released``: drop mode, the firmware's release flag.

The columns are those of the one recording schema (:mod:`pipeline.recording`).
A trial keeps only its trial-mode rows (the armed wait is dropped; its tick restarts at
TRIAL_STARTED). The processed sidecar names the raw file with its sha256 and
carries the raw sidecar's provenance.
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline.errors import UserError
from pipeline import recording
from pipeline.atomic_files import check_output, file_pair, sha256, write_json
from pipeline.rig import protocol as P
from pipeline.rig.rawfile import RAW_COLUMNS, meta_path

PWM_FULL_SCALE = 255
MODE_OF_KIND = {"drop": P.MODE_DROP, "step": P.MODE_STEP, "trial": P.MODE_TRIAL}


# raw columns: (lowest, highest) allowed; t_host_s is the only real-valued one
RAW_RANGES = {"seq": (0, 255), "tick": (0, 65535), "adc": (0, 65535), "pwm1": (-255, 255),
              "pwm2": (-255, 255), "aux": (-32768, 32767), "mode": (0, 255), "flags": (0, 255)}


def read_raw(path: Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """A raw CSV and its sidecar, every field checked; a bad one is a :class:`UserError` naming
    the file, the line or the field."""
    path = Path(path)
    mpath = meta_path(path)
    if path.is_dir():
        raise UserError(f"{path}: is a folder, not a raw recording")
    if not path.exists():
        raise UserError(f"{path}: no such raw recording")
    try:
        meta = json.loads(mpath.read_text())
    except OSError:
        raise UserError(f"{mpath}: missing (a raw recording needs its sidecar; "
                        f"`rwp capture recover` finalises an interrupted one)") from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise UserError(f"{mpath}: not valid JSON ({exc})") from None
    meta = check_meta(meta, mpath)
    frame = read_raw_csv(path)
    adc_max = 2 ** meta["calibration"]["adc_bits"] - 1
    bad = np.flatnonzero(frame["adc"].to_numpy() > adc_max)
    if bad.size:
        raise UserError(f"{path} line {bad[0] + 2}: adc {frame['adc'].iloc[bad[0]]} above the "
                        f"{meta['calibration']['adc_bits']}-bit ADC's {adc_max}")
    return frame, meta


MAX_RAW_BYTES = 64 * 2 ** 20
"""Ingest's limit on a raw CSV (about 1.3 million rows, 45 minutes at 500 Hz; the firmware's longest
mode is 60 s): a larger file is refused before it is read, so that ingest's memory stays bounded
(it reads :data:`CHUNK_ROWS` rows at a time into compact integer arrays)."""
CHUNK_ROWS = 100_000
RAW_DTYPES = {"seq": np.uint8, "tick": np.uint16, "adc": np.uint16, "pwm1": np.int16, "pwm2": np.int16,
              "aux": np.int16, "mode": np.uint8, "flags": np.uint8, "t_host_s": np.float64}


def read_raw_csv(path: Path) -> pd.DataFrame:
    """The raw CSV with every cell checked: whole lines, integers in range, a finite host time.

    Read :data:`CHUNK_ROWS` rows at a time; a file above :data:`MAX_RAW_BYTES` is refused unread.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_RAW_BYTES:
            raise UserError(f"{path}: {size / 2 ** 20:.0f} MB, above ingest's limit of {MAX_RAW_BYTES >> 20} MB "
                            f"(about 45 minutes at 500 Hz; a capture's longest mode is 60 s): not one capture? "
                            f"split it into recordings")
        data = path.read_bytes()
    except OSError as exc:
        raise UserError(f"{path}: cannot read ({exc.strerror})") from None
    if b"\0" in data:
        raise UserError(f"{path}: a binary file, not a raw CSV")
    try:
        data.decode("ascii")
    except UnicodeDecodeError as exc:
        raise UserError(f"{path}: not an ASCII CSV (byte {exc.start})") from None
    if not data.strip():
        raise UserError(f"{path}: empty (no header line)")
    if not data.endswith(b"\n"):
        lines = data.count(b"\n") + 1
        raise UserError(f"{path} line {lines}: the last line is cut short "
                        f"(a capture ends every row with a newline)")
    del data
    parts: dict[str, list[np.ndarray]] = {c: [] for c in RAW_COLUMNS}
    try:
        chunks = pd.read_csv(path, dtype=str, keep_default_na=False, chunksize=CHUNK_ROWS)
        first = 0
        for chunk in chunks:
            missing = [c for c in RAW_COLUMNS if c not in chunk.columns]
            if missing:
                raise UserError(f"{path}: missing column {missing[0]!r} (a raw file has {', '.join(RAW_COLUMNS)})")
            for col, values in _checked(chunk, path, first).items():
                parts[col].append(values)
            first += len(chunk)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, ValueError) as exc:
        raise UserError(f"{path}: cannot read as CSV ({str(exc).strip().splitlines()[-1]})") from None
    return pd.DataFrame({c: (np.concatenate(v) if v else np.zeros(0, RAW_DTYPES[c])) for c, v in parts.items()})


def _checked(frame: pd.DataFrame, path: Path, first: int) -> dict[str, np.ndarray]:
    """One chunk's columns as compact arrays (:data:`RAW_DTYPES`); ``first``: its first row's index."""
    out = {}
    for col in RAW_COLUMNS:
        cells = frame[col].fillna("")
        values = pd.to_numeric(cells, errors="coerce")
        v = values.to_numpy(float)
        if col == "t_host_s":
            ok = np.isfinite(v)
        else:
            lo, hi = RAW_RANGES[col]
            with np.errstate(invalid="ignore"):
                ok = np.isfinite(v) & (v == np.round(v)) & (v >= lo) & (v <= hi)
        if not ok.all():
            i = int(np.flatnonzero(~ok)[0])
            cell = cells.iloc[i]
            what = ("empty" if cell == "" else f"{cell!r} is not a finite number" if col == "t_host_s"
                    else f"{cell!r} is not an integer in [{RAW_RANGES[col][0]}, {RAW_RANGES[col][1]}]")
            raise UserError(f"{path} line {first + i + 2}: {col} {what}")
        out[col] = v.astype(RAW_DTYPES[col])
    return out


def _number(meta: dict, key: str, where: Path, *, section: str = "", positive: bool = False,
            integer: bool = False, lo: float | None = None, hi: float | None = None) -> float:
    """``meta[key]`` as a finite number within its range, or a one-line error naming the field."""
    value = meta.get(key)
    name = f"{section}.{key}" if section else key
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise UserError(f"{where}: field {name!r} must be a number, not {json.dumps(value)}")
    if not math.isfinite(value):
        raise UserError(f"{where}: field {name!r} must be finite, not {value}")
    if positive and not value > 0:
        raise UserError(f"{where}: field {name!r} must be positive, not {value}")
    if integer and value != int(value):
        raise UserError(f"{where}: field {name!r} must be a whole number, not {value}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise UserError(f"{where}: field {name!r} = {value} outside [{lo}, {hi}]")
    return value


def check_meta(meta: Any, mpath: Path) -> dict[str, Any]:
    """The raw sidecar's fields that ingest uses, type- and range-checked."""
    if not isinstance(meta, dict):
        raise UserError(f"{mpath}: not a sidecar (a JSON object with kind, rate_hz, calibration, limits)")
    if meta.get("sidecar_lost") and not all(k in meta for k in ("rate_hz", "calibration", "limits")):
        raise UserError(f"{mpath}: the capture's sidecar was lost in a crash (`rwp capture recover` kept "
                        f"the rows), and with it the rig's rate and calibration, without which ADC counts "
                        f"are no angle: copy 'rate_hz', 'calibration' and 'limits' from a sidecar of the "
                        f"same rig into it, or capture again")
    for key in ("kind", "rate_hz", "calibration", "limits"):
        if key not in meta:
            raise UserError(f"{mpath}: missing field {key!r}")
    if meta["kind"] not in MODE_OF_KIND:
        raise UserError(f"{mpath}: field 'kind' {meta['kind']!r}: expected one of {', '.join(MODE_OF_KIND)}")
    _number(meta, "rate_hz", mpath, positive=True)
    for key in ("calibration", "limits"):
        if not isinstance(meta[key], dict):
            raise UserError(f"{mpath}: field {key!r} must be an object")
    cal, lim = meta["calibration"], meta["limits"]
    for key in ("adc_bits", "rad_per_count", "upright_counts"):
        if key not in cal:
            raise UserError(f"{mpath}: missing field 'calibration.{key}'")
    _number(cal, "adc_bits", mpath, section="calibration", integer=True, lo=1, hi=16)
    _number(cal, "rad_per_count", mpath, section="calibration", positive=True)
    _number(cal, "upright_counts", mpath, section="calibration")
    if "v_max" not in lim:
        raise UserError(f"{mpath}: missing field 'limits.v_max'")
    _number(lim, "v_max", mpath, section="limits", positive=True)
    req = meta.get("request") or {}
    if not isinstance(req, dict):
        raise UserError(f"{mpath}: field 'request' must be an object")
    if meta["kind"] == "step" and req.get("motor", 2) not in (1, 2):
        raise UserError(f"{mpath}: field 'request.motor' must be 1 or 2, not {json.dumps(req.get('motor'))}")
    return meta


def unwrap_ticks(tick: np.ndarray) -> np.ndarray:
    """Ticks mod 65 536 to a monotone count (a gap of more than 65 535 frames is not recoverable)."""
    tick = np.asarray(tick, dtype=np.int64)
    if tick.size == 0:
        return tick
    step = np.diff(tick) % 65536
    return tick[0] + np.concatenate([[0], np.cumsum(step)])


def check_ticks(rows: pd.DataFrame, where: Path | str) -> tuple[pd.DataFrame, list[int]]:
    """The mode's rows with their ticks in order: a repeated row is dropped, any other disorder refused.

    A raw file keeps the frames as the host received them, each once, so ticks only go forward
    (modulo 65 536; a gap is lost frames). A row repeated whole is dropped (a copy, not a frame: the
    link drops repeated frames itself), and its line named in the result. A tick that goes back is
    refused, naming the lines: if the rows after it never come back past where the ticks were, the rig
    restarted (a reset) and they are another run; otherwise rows are out of order. Neither may become a jump in time. ``rows``' index is the
    row's position in the file (line = index + 2).
    """
    tick = rows["tick"].to_numpy(np.int64)
    if tick.size < 2:
        return rows, []
    step = np.diff(tick) % 65536
    same = step == 0
    dropped: list[int] = []
    if same.any():
        data = rows.drop(columns="t_host_s").to_numpy()
        copies = np.flatnonzero(same & (data[1:] == data[:-1]).all(axis=1)) + 1
        other = np.flatnonzero(same)[~np.isin(np.flatnonzero(same) + 1, copies)] + 1
        if other.size:
            i = int(other[0])
            raise UserError(f"{where} line {rows.index[i] + 2}: tick {tick[i]} twice with different data "
                            f"(lines {rows.index[i - 1] + 2} and {rows.index[i] + 2}): two frames cannot share a "
                            f"tick; the file was edited or merged, use the capture's own file")
        dropped = [int(rows.index[i]) + 2 for i in copies]
        rows = rows.drop(rows.index[copies])
        tick = rows["tick"].to_numpy(np.int64)
        step = np.diff(tick) % 65536
    back = np.flatnonzero(step > 32768)        # backwards: more than half the tick counter "ahead"
    if back.size:
        i = int(back[0]) + 1
        a, b = rows.index[i - 1] + 2, rows.index[i] + 2
        ahead = (tick[i + 1:i + 51] - tick[i - 1]) % 65536
        if not ((ahead > 0) & (ahead < 32768)).any():      # it never comes back past where it was: a restart
            raise UserError(f"{where} line {b}: tick {tick[i]} after {tick[i - 1]} (line {a}): the rig's tick "
                            f"restarted (a reset mid-mode?); the rows from line {b} on are another run: split "
                            f"the file there, or capture again")
        raise UserError(f"{where} lines {a}-{b}: tick {tick[i]} after {tick[i - 1]}: rows out of order (a raw "
                        f"file keeps the frames in the order received; was it edited or merged?); "
                        f"restore the capture's own file")
    return rows, dropped


def process(frame: pd.DataFrame, meta: dict[str, Any], where: Path | str = "raw file") -> tuple[pd.DataFrame, dict[str, Any]]:
    """The processed series and what ingest adds to the sidecar (``where`` names the raw file in errors)."""
    kind = meta["kind"]
    if kind not in MODE_OF_KIND:
        raise UserError(f"sidecar kind {kind!r}: expected one of {', '.join(MODE_OF_KIND)}")
    cal, lim, rate = meta["calibration"], meta["limits"], float(meta["rate_hz"])
    rows, dropped = check_ticks(frame[frame["mode"] == MODE_OF_KIND[kind]], where)
    ticks = unwrap_ticks(rows["tick"].to_numpy())
    out = pd.DataFrame({
        "t_s": ticks / rate,
        "theta_rad": (rows["adc"].to_numpy(float) - cal["upright_counts"]) * cal["rad_per_count"],
        "v_alpha_V": lim["v_max"] * rows["pwm1"].to_numpy(float) / PWM_FULL_SCALE,
        "v_beta_V": lim["v_max"] * rows["pwm2"].to_numpy(float) / PWM_FULL_SCALE,
        "omega_rad_s": np.nan,
    })
    pulse = (rows["flags"].to_numpy() & P.FLAG_PULSE) != 0
    if kind == "step":
        out["omega_rad_s"] = np.where(pulse, rows["aux"].to_numpy(float) / 10.0, np.nan)
        wheel = int((meta.get("request") or {}).get("motor", 2))
        out["voltage_V"] = out["v_alpha_V" if wheel == 1 else "v_beta_V"]   # the stepped motor's
    if kind == "trial":
        out["theta_dot_hat_rad_s"] = rows["aux"].to_numpy(float) / 1000.0
    # flat calibration keys, as the identification stage reads them
    extra: dict[str, Any] = {"rows": len(out), "gaps": int(np.count_nonzero(np.diff(ticks) > 1)),
                             "rad_per_count": cal["rad_per_count"], "adc_bits": cal["adc_bits"],
                             "sample_rate_hz": rate}
    if dropped:
        extra["repaired"] = {"duplicate_rows_dropped": len(dropped), "lines": dropped[:100],
                             "note": "rows repeated whole in the raw file, dropped (a frame is recorded once)"}
    if kind == "step":
        extra["wheel"] = int((meta.get("request") or {}).get("motor", 2))
    if kind == "drop":
        released = (rows["flags"].to_numpy() & P.FLAG_RELEASED) != 0
        out["released"] = released.astype(int)
        extra.update(_release(out, released, float(cal["rad_per_count"])))
    return out, extra


def _release(out: pd.DataFrame, released: np.ndarray, q: float) -> dict[str, Any]:
    """When the rod was let go: the last sample still at the held code before the RELEASED flag."""
    if not released.any():
        return {"released": False, "t_release": None}
    first = int(np.argmax(released))
    theta = out["theta_rad"].to_numpy()
    held = theta[0]
    still = np.flatnonzero(theta[:first] == held)
    t_rel = float(out["t_s"].iloc[still[-1]]) if still.size else float(out["t_s"].iloc[0])
    # From rest only if the log opens with the rod held: its samples before the flag (the first 50)
    # within two ADC steps (a code flickering under noise). A log that opens moving (mid-swing, or a
    # hand still carrying it) says so: the fit finds the start itself.
    lead = theta[:max(2, min(first, 50))]
    from_rest = bool(np.ptp(lead) <= 2 * q + 1e-12)
    note = ("t_release = last sample at the held ADC code; the rod starts from rest there" if from_rest else
            "the log starts with the rod moving (mid-swing or hand-held): no rest, no release instant "
            "in it; the fit takes the start angle and rate from the data")
    return {"released": True, "t_release": t_rel if from_rest else None, "theta_hold": float(held),
            "starts_from_rest": bool(from_rest),
            "t_release_flag": float(out["t_s"].iloc[first]), "note_release": note}


def processed_path(raw: Path, processed_root: Path, kind: str) -> Path:
    return Path(processed_root) / kind / raw.name


def ingest(raw: Path, out: Path | None = None, processed_root: Path = Path("data/processed")) -> Path:
    """Convert ``raw`` into ``out`` (default ``processed_root/<kind>/<name>``) and its sidecar."""
    raw = Path(raw)
    if out is not None:
        check_output(out)
        check_output(meta_path(Path(out)))
    frame, meta = read_raw(raw)
    series, extra = process(frame, meta, raw)
    if series.empty:
        raise UserError(f"{raw}: no {meta['kind']}-mode rows to ingest")
    out = Path(out) if out is not None else processed_path(raw, processed_root, meta["kind"])
    check_output(out)
    provenance = {
        "source_file": str(raw), "source_sha256": sha256(raw),
        "source_meta": str(meta_path(raw)), "source_meta_sha256": sha256(meta_path(raw)),
        "produced_by": "rwp ingest",
        "columns": recording.units(series.columns),
    }
    keep = {k: meta.get(k) for k in ("kind", "source", "rig_id", "firmware", "protocol", "rate_hz",
                                     "calibration", "limits", "request", "started_utc", "complete",
                                     "end_reason", "frames_received", "frames_lost", "frames_rejected",
                                     "events")}
    with file_pair(out, meta_path(out)) as (tmp_csv, tmp_meta):     # never the new CSV beside the old sidecar
        recording.write(tmp_csv, series, float_format="%.9g")
        write_json(tmp_meta, {**keep, **extra, **provenance}, exact=True)   # the capture's own numbers
    return out
