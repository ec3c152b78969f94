"""File output that never leaves a partial file: write beside, then rename."""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import signal
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

from pipeline.errors import UserError


def sidecar_path(path: str | Path) -> Path:
    """The sidecar of a data file, from its full name: ``x.csv`` -> ``x.meta.json``, any other
    ``name`` -> ``name.meta.json`` (so ``x.dat`` and ``x.txt`` never share one)."""
    path = Path(path)
    name = path.name
    stem = name[:-len(".csv")] if name.endswith(".csv") and len(name) > len(".csv") else name
    return path.with_name(stem + ".meta.json")


def check_output(path: str | Path, *, overwrite: bool = True) -> Path:
    """``path`` as a destination, checked before any work: a one-line :class:`UserError` if it
    is a folder, if a parent is a file, if its folder cannot be written, or (``overwrite``
    False) if it exists. Creates no folder."""
    path = Path(path)
    if path.name in ("", ".", ".."):
        raise UserError(f"{path}: a file name is needed, not a folder")
    if path.is_dir():
        raise UserError(f"{path}: is a folder; give a file name")
    if not overwrite and path.exists():
        raise UserError(f"{path}: exists; it is never overwritten")
    parent = path.parent
    while not parent.exists():
        if parent == parent.parent:
            break
        parent = parent.parent
    if not parent.is_dir():
        raise UserError(f"{path}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UserError(f"{path}: cannot write in {parent} (permission denied)")
    return path


def check_output_dir(path: str | Path) -> Path:
    """``path`` as an output folder, checked before any work (it may not exist yet)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UserError(f"{path}: is a file, not a folder")
    check_output(path / "x")
    return path


@contextmanager
def atomic_path(path: str | Path, mode: str = "w") -> Iterator[Any]:
    """Open a temporary file beside ``path``; it replaces ``path`` only if the block succeeds."""
    path = check_output(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise UserError(f"{path}: cannot write there ({exc.strerror})") from None
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        with os.fdopen(fd, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


@contextmanager
def output_set(folder: str | Path, last: str = "metrics.json") -> Iterator[Path]:
    """Write several files as one set: all new or all old.

    The block writes into a hidden temporary folder inside ``folder``; only when it
    succeeds are the files moved into place (renames, ``last`` -- the file that says
    the set is complete -- at the end), with Ctrl-C held off for those few renames.
    A failure or Ctrl-C inside the block leaves ``folder`` as it was (a folder it had
    to create is removed again). Files of the folder that the set does not write, in
    it or in its subfolders, are left alone; subfolders are merged, never replaced.
    """
    folder = check_output_dir(folder)
    created = [p for p in (folder, *folder.parents) if not p.exists()]
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".set-", suffix=".tmp", dir=folder))
    except OSError as exc:
        raise UserError(f"{folder}: cannot write there ({exc.strerror})") from None
    try:
        try:
            yield tmp
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            for p in created:           # innermost first; only if still empty
                try:
                    p.rmdir()
                except OSError:
                    break
            raise
        files = sorted((p for p in tmp.rglob("*") if p.is_file()),
                       key=lambda p: (p.relative_to(tmp).as_posix() == last, p.relative_to(tmp).as_posix()))
        # Ctrl-C during the renames is recorded, not raised, and raised once every file is in place
        # (a handler of our own: the default one could fire inside a finaliser, which swallows it)
        main = threading.current_thread() is threading.main_thread()
        interrupted: list[int] = []
        previous = signal.signal(signal.SIGINT, lambda *_: interrupted.append(1)) if main else None
        try:
            for src in files:
                dst = folder / src.relative_to(tmp)
                dst.parent.mkdir(parents=True, exist_ok=True)
                os.replace(src, dst)
        finally:
            if main:
                signal.signal(signal.SIGINT, signal.default_int_handler if previous is None else previous)
        if interrupted:
            raise KeyboardInterrupt
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _clean(obj: Any) -> Any:
    """JSON has no NaN or infinity: write them as null."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item):  # numpy scalars
        return _clean(obj.item())
    return obj


def dumps_json(obj: Any) -> str:
    return json.dumps(_clean(obj), indent=2, sort_keys=False) + "\n"


def write_json(path: str | Path, obj: Any) -> None:
    """Write ``obj`` as JSON atomically (NaN and infinity become null)."""
    with atomic_path(path) as fh:
        fh.write(dumps_json(obj))


def write_text(path: str | Path, text: str) -> None:
    with atomic_path(path) as fh:
        fh.write(text)


def write_csv(path: str | Path, frame: Any, **kwargs: Any) -> None:
    """Write a DataFrame as CSV atomically."""
    with atomic_path(path) as fh:
        frame.to_csv(fh, index=False, **kwargs)


def sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes (provenance of inputs)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
