"""Raw recordings that survive a crash: stream to a partial file, finalise by rename.

A capture writes ``.<name>.partial`` (CSV rows, handed to the OS after every
read, fsynced every ``FSYNC_S``) and ``.<name>.partial.json`` (the sidecar so
far, counts updated at each fsync) beside the destination. :meth:`RawWriter.finish`
renames the CSV into place and writes ``<name>.meta.json`` with
``complete`` and the final counts. A process that dies leaves the partial
pair; :func:`recover` finalises it as incomplete, keeping every whole row.
Existing raw files are never overwritten.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any, Iterable

from pipeline.errors import UserError
from pipeline.io import write_json

RAW_COLUMNS = ("seq", "tick", "adc", "pwm1", "pwm2", "aux", "mode", "flags", "t_host_s")
FSYNC_S = 1.0


def meta_path(csv_path: Path) -> Path:
    return csv_path.with_name(csv_path.name[:-len(".csv")] + ".meta.json")


def partial_paths(csv_path: Path) -> tuple[Path, Path]:
    return (csv_path.with_name(f".{csv_path.name}.partial"),
            csv_path.with_name(f".{csv_path.name}.partial.json"))


def unique_path(folder: Path, stem: str) -> Path:
    """``folder/stem.csv``, or ``stem-2.csv``, ... if a recording by that name exists."""
    for i in range(1, 1000):
        name = f"{stem}.csv" if i == 1 else f"{stem}-{i}.csv"
        path = folder / name
        if not any(p.exists() for p in (path, meta_path(path), *partial_paths(path))):
            return path
    raise UserError(f"{folder}: too many recordings named {stem}")


class RawWriter:
    """Stream telemetry rows to a partial file; finalise atomically."""

    def __init__(self, path: Path, meta: dict[str, Any]) -> None:
        self.path = Path(path)
        if not self.path.name.endswith(".csv"):
            raise UserError(f"{self.path}: a raw recording must end in .csv")
        self.partial, self.partial_meta = partial_paths(self.path)
        for p in (self.path, meta_path(self.path), self.partial, self.partial_meta):
            if p.exists():
                raise UserError(f"{p}: exists; raw files are never overwritten "
                                f"(remove it, or `rwp capture recover` a partial one)")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.meta = dict(meta)
        self.rows = 0
        self._fh = open(self.partial, "x", encoding="ascii", newline="")
        self._fh.write(",".join(RAW_COLUMNS) + "\n")
        self._t_sync = time.monotonic()
        self._sync({})

    def write_rows(self, rows: Iterable[tuple], counts: dict[str, Any]) -> None:
        """Append rows (one OS write); fsync and refresh the partial sidecar every ``FSYNC_S``."""
        lines = [",".join(_fmt(v) for v in row) for row in rows]
        if lines:
            self._fh.write("\n".join(lines) + "\n")
            self._fh.flush()
            self.rows += len(lines)
        if time.monotonic() - self._t_sync >= FSYNC_S:
            self._sync(counts)

    def _sync(self, counts: dict[str, Any]) -> None:
        os.fsync(self._fh.fileno())
        write_json(self.partial_meta, {**self.meta, **counts, "complete": False,
                                       "rows_synced": self.rows})
        self._t_sync = time.monotonic()

    def finish(self, complete: bool, extra: dict[str, Any]) -> Path:
        """Close, rename the CSV into place, write the sidecar; returns the CSV path."""
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._fh.close()
        # count what is on disk (an interrupt between a write and its bookkeeping cannot skew it)
        self.rows = self.partial.read_bytes().count(b"\n") - 1
        os.replace(self.partial, self.path)
        extra = {**extra, **({"frames_received": self.rows} if "frames_received" in extra else {})}
        write_json(meta_path(self.path), {**self.meta, **extra, "rows": self.rows, "complete": complete})
        self.partial_meta.unlink(missing_ok=True)
        return self.path


def _fmt(v: Any) -> str:
    return f"{v:.6f}" if isinstance(v, float) else str(v)


def recover(folder: Path) -> list[Path]:
    """Finalise every partial recording under ``folder`` as incomplete; returns the CSVs made.

    Rows are kept up to the last whole line; the sidecar keeps the counts of
    the last fsync and says ``recovered: true``.
    """
    done = []
    for partial in sorted(Path(folder).rglob(".*.csv.partial")):
        csv_path = partial.with_name(partial.name[1:-len(".partial")])
        pmeta = partial.with_name(partial.name + ".json")
        meta = _read_partial_meta(pmeta, csv_path)
        data = partial.read_bytes()
        cut = data.rfind(b"\n") + 1
        whole = data[:cut]
        if not whole.startswith(",".join(RAW_COLUMNS).encode() + b"\n"):
            whole = (",".join(RAW_COLUMNS) + "\n").encode()
        if csv_path.exists():
            raise UserError(f"{csv_path}: exists beside its partial file; resolve by hand")
        with open(partial, "r+b") as fh:
            fh.truncate(len(whole))
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(partial, csv_path)
        rows = whole.count(b"\n") - 1
        write_json(meta_path(csv_path), {**meta, "rows": rows, "complete": False, "recovered": True,
                                         "end_reason": "crash (recovered)"})
        pmeta.unlink(missing_ok=True)
        done.append(csv_path)
    # a crash between the CSV rename and the sidecar: the CSV is whole, only the meta is missing
    for pmeta in sorted(Path(folder).rglob(".*.csv.partial.json")):
        csv_path = pmeta.with_name(pmeta.name[1:-len(".partial.json")])
        if csv_path.exists() and not meta_path(csv_path).exists():
            meta = _read_partial_meta(pmeta, csv_path)
            rows = max(csv_path.read_bytes().count(b"\n") - 1, 0)
            write_json(meta_path(csv_path), {**meta, "rows": rows, "complete": False, "recovered": True,
                                             "end_reason": "crash (recovered)"})
            pmeta.unlink()
            done.append(csv_path)
    return done


def _read_partial_meta(pmeta: Path, csv_path: Path) -> dict[str, Any]:
    try:
        return json.loads(pmeta.read_text())
    except (OSError, ValueError):
        return {"note": f"sidecar of {csv_path.name} lost in the crash"}
