"""Raw recordings that survive a crash: stream to a partial file, finalise by rename.

A capture writes ``.<name>.partial`` (CSV rows, handed to the OS after every
read, fsynced every ``FSYNC_S``) and ``.<name>.partial.json`` (the sidecar so
far, counts updated at each fsync) beside the destination. :meth:`RawWriter.finish`
renames the CSV into place and writes ``<name>.meta.json`` with
``complete`` and the final counts. The writer holds an exclusive lock on its
partial CSV (:mod:`pipeline.rig.locks`) and names its PID in the partial
sidecar. A process that dies leaves the partial pair and releases the lock;
:func:`recover` finalises as incomplete, keeping every whole row, only the
partial files whose lock it can take (whose writer is gone): a live capture's
files are left alone. Existing raw files are never overwritten.
"""

from __future__ import annotations

import json
import os
import re
import time
from collections import Counter
from pathlib import Path
from typing import Any, Iterable

from pipeline.errors import UserError
from pipeline.atomic_files import check_output, sidecar_path, try_lock, write_json

RAW_COLUMNS = ("seq", "tick", "adc", "pwm1", "pwm2", "aux", "mode", "flags", "t_host_s")
HEADER = (",".join(RAW_COLUMNS) + "\n").encode()
FSYNC_S = 1.0
# one row as the writer writes it: eight integers and the host time (``_fmt``)
ROW = re.compile(rb"(?:-?[0-9]+,){8}-?[0-9]+(?:\.[0-9]+)?")
KIND_OF_MODE = {1: "drop", 2: "step", 3: "trial", 4: "trial"}    # protocol MODE_* (a trial arms first)


def meta_path(csv_path: Path) -> Path:
    """The sidecar of a data file: ``x.csv`` -> ``x.meta.json``, any other ``name`` -> ``name.meta.json``."""
    return sidecar_path(csv_path)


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

    @staticmethod
    def check(path: Path) -> Path:
        """``path`` as a new raw recording: a one-line :class:`UserError` if it cannot be one."""
        path = Path(path)
        if not path.name.endswith(".csv") or path.name == ".csv":
            raise UserError(f"{path}: a raw recording must end in .csv")
        check_output(path, overwrite=False)
        for p in (path, meta_path(path), *partial_paths(path)):
            if p.exists():
                raise UserError(f"{p}: exists; raw files are never overwritten "
                                f"(remove it, or `rwp capture recover` a partial one)")
        return path

    def __init__(self, path: Path, meta: dict[str, Any]) -> None:
        self.path = self.check(path)
        self.partial, self.partial_meta = partial_paths(self.path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(self.partial, "x", encoding="ascii", newline="")
        except OSError as exc:
            raise UserError(f"{self.path}: cannot write there ({exc.strerror})") from None
        if not try_lock(self._fh):   # cannot happen after "x", unless the file system ignores locks
            self._fh.close()
            raise UserError(f"{self.partial}: locked by another writer")
        self.meta = dict(meta)
        self.rows = 0
        self._t_sync = time.monotonic()
        try:
            self._fh.write(",".join(RAW_COLUMNS) + "\n")
            self._sync({})
        except BaseException:        # a full disk before the first row: nothing to keep
            self.abandon()
            raise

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
        write_json(self.partial_meta, {**self.meta, **counts, "complete": False, "writer_pid": os.getpid(),
                                       "rows_synced": self.rows}, exact=True)
        self._t_sync = time.monotonic()

    def close(self) -> None:
        """Close the partial file (its lock goes with it), leaving the partial pair for :func:`recover`.

        On a full disk the rows still buffered cannot be written; they are given up (the file keeps
        what reached the disk, which :func:`recover` cuts at the last whole row).
        """
        if not self._fh.closed:
            try:
                self._fh.close()
            except OSError:
                pass

    def abandon(self) -> None:
        """Nothing was recorded (the rig refused, or the operator cancelled): remove the partial pair."""
        self.close()
        self.partial.unlink(missing_ok=True)
        self.partial_meta.unlink(missing_ok=True)

    def finish(self, complete: bool, extra: dict[str, Any]) -> Path:
        """Close, rename the CSV into place, write the sidecar; returns the CSV path."""
        self._fh.flush()
        os.fsync(self._fh.fileno())
        # count what is on disk (an interrupt between a write and its bookkeeping cannot skew it)
        try:
            self.rows = self.partial.read_bytes().count(b"\n") - 1
            os.replace(self.partial, self.path)
        except OSError as exc:
            self._fh.close()
            raise UserError(f"{self.partial}: lost before it was finalised ({exc.strerror}); "
                            f"was it moved or removed by hand?") from None
        extra = {**extra, **({"frames_received": self.rows} if "frames_received" in extra else {})}
        try:
            write_json(meta_path(self.path), {**self.meta, **extra, "rows": self.rows, "complete": complete},
                       exact=True)      # raw data: every bit the rig reported
            self.partial_meta.unlink(missing_ok=True)
        finally:
            self.close()       # the lock is held until the recording and its sidecar are in place
        return self.path


def _fmt(v: Any) -> str:
    return f"{v:.6f}" if isinstance(v, float) else str(v)


def recover(folder: Path, busy: list[tuple[Path, str]] | None = None) -> list[Path]:
    """Finalise the partial recordings under ``folder`` whose writer is gone; returns the CSVs made.

    A partial file whose lock is held belongs to a capture still running: it
    is left alone and, when ``busy`` is given, listed there with its writer.
    Rows are kept up to the last whole line; the sidecar keeps the counts of
    the last fsync and says ``recovered: true``.
    """
    done = []
    for partial in sorted(Path(folder).rglob(".*.csv.partial")):
        csv_path = partial.with_name(partial.name[1:-len(".partial")])
        pmeta = partial.with_name(partial.name + ".json")
        try:
            fh = open(partial, "r+b")
        except FileNotFoundError:    # its writer finished meanwhile
            continue
        except OSError as exc:
            raise UserError(f"{partial}: cannot open to recover ({exc.strerror})") from None
        with fh:
            meta = _read_partial_meta(pmeta, csv_path)
            if not try_lock(fh) or not partial.exists():
                if busy is not None:
                    busy.append((partial, f"PID {meta.get('writer_pid', '?')}"))
                continue
            if csv_path.exists():
                raise UserError(f"{csv_path}: exists beside its partial file; resolve by hand")
            data = fh.read()
            whole, restored, dropped = whole_rows(data)
            fh.seek(0)
            fh.write(whole)
            fh.truncate(len(whole))
            fh.flush()
            os.fsync(fh.fileno())
            os.replace(partial, csv_path)
        rows = whole.count(b"\n") - 1
        meta = _flag_lost_sidecar(meta, whole)
        meta.pop("writer_pid", None)
        if restored or dropped:
            meta["recovery"] = {"header_restored": restored, "lines_dropped": dropped,
                                "note": "lines that are not whole raw rows (a crash's cut) were dropped"}
        write_json(meta_path(csv_path), {**meta, "rows": rows, "complete": False, "recovered": True,
                                         "end_reason": "crash (recovered)"}, exact=True)
        pmeta.unlink(missing_ok=True)
        done.append(csv_path)
    # a crash between the CSV rename and the sidecar: the CSV is whole, only the meta is missing
    for pmeta in sorted(Path(folder).rglob(".*.csv.partial.json")):
        csv_path = pmeta.with_name(pmeta.name[1:-len(".partial.json")])
        if csv_path.exists() and not meta_path(csv_path).exists():
            with open(csv_path, "rb") as fh:
                if not try_lock(fh):     # its writer is between the rename and the sidecar
                    continue
            meta = _flag_lost_sidecar(_read_partial_meta(pmeta, csv_path), csv_path.read_bytes())
            meta.pop("writer_pid", None)
            rows = max(csv_path.read_bytes().count(b"\n") - 1, 0)
            write_json(meta_path(csv_path), {**meta, "rows": rows, "complete": False, "recovered": True,
                                             "end_reason": "crash (recovered)"}, exact=True)
            pmeta.unlink()
            done.append(csv_path)
    return done


def whole_rows(data: bytes) -> tuple[bytes, bool, int]:
    """A crashed capture's bytes as a raw CSV: the header, then every whole row, in order.

    Returns the bytes, whether the header had to be restored (the file's start was lost) and how
    many lines that are no whole row were dropped (a cut last line is not counted: it is the crash's).
    """
    lines = data[:data.rfind(b"\n") + 1].split(b"\n")[:-1]
    restored = not (lines and lines[0] + b"\n" == HEADER)
    body = lines if restored else lines[1:]
    keep = [ln for ln in body if ROW.fullmatch(ln)]
    dropped = len(body) - len(keep) - (1 if restored and body and not ROW.fullmatch(body[0]) else 0)
    return HEADER + b"".join(ln + b"\n" for ln in keep), restored, max(dropped, 0)


def _read_partial_meta(pmeta: Path, csv_path: Path) -> dict[str, Any]:
    try:
        meta = json.loads(pmeta.read_text())
        if isinstance(meta, dict):
            return meta
    except (OSError, ValueError):
        pass
    return {"sidecar_lost": True,
            "note": f"the sidecar of {csv_path.name} was lost in the crash: no rig, calibration or rate"}


def _flag_lost_sidecar(meta: dict[str, Any], csv_bytes: bytes) -> dict[str, Any]:
    """A lost sidecar's ``kind``, from the rows' modes (what the data itself says); the rest stays lost."""
    if not meta.get("sidecar_lost") or "kind" in meta:
        return meta
    modes = Counter(ln.split(b",")[6] for ln in csv_bytes.split(b"\n")[1:] if ROW.fullmatch(ln))
    kinds = Counter()
    for mode, n in modes.items():
        kind = KIND_OF_MODE.get(int(mode))
        if kind:
            kinds[kind] += n
    return {**meta, **({"kind": kinds.most_common(1)[0][0]} if kinds else {})}
