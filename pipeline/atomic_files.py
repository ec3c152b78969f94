"""File output that never leaves a partial file: write beside, then rename; sets and pairs of files
that are all new or all old, whatever kills the writer; JSON, text and CSV written so, every number
at its written precision (:mod:`pipeline.precision`), and read back (:func:`read_json`)."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import sys
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any, Callable, Iterator

from pipeline.errors import Terminated, UserError, os_error
from pipeline.precision import CSV_FLOAT_FORMAT, _rounded, rounded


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


def try_lock(fh: IO) -> bool:
    """Take an exclusive lock on an open file without waiting; False if another process holds it.

    The kernel releases it when the holder closes the file or exits, however it exits, so a
    lock that can be taken means its holder is gone. ``flock`` on POSIX, ``msvcrt.locking``
    on Windows (imported here: the module loads on either).
    """
    if os.name == "nt":
        import msvcrt

        try:
            fh.seek(0)
            msvcrt.locking(fh.fileno(), msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        return True
    import fcntl

    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


@contextmanager
def atomic_path(path: str | Path, mode: str = "w") -> Iterator[Any]:
    """Open a temporary file beside ``path``; it replaces ``path`` only if the block succeeds.

    A write that fails (a full disk) removes the temporary and is one :class:`RigError` line
    naming ``path``; the file that was there is untouched.
    """
    path = check_output(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise os_error(exc, str(path)) from None
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        with os.fdopen(fd, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError):
            raise os_error(exc, str(path)) from None
        raise


@contextmanager
def file_pair(data: str | Path, sidecar: str | Path) -> Iterator[tuple[Path, Path]]:
    """Write a data file and its sidecar so that a reader never sees the new one beside the old other.

    The block writes the two temporary paths it is given (beside the destinations); when it
    succeeds the old sidecar is removed first, then the data and the new sidecar are renamed
    into place. A kill at any instant leaves the old pair, the new pair, or a data file
    without a sidecar (which every reader refuses), never a mix. A failure leaves the old pair.
    """
    data, sidecar = check_output(data), check_output(sidecar)
    tag = f"{os.getpid()}-{threading.get_ident()}"
    tmp_data = data.with_name(f".{data.name}.{tag}.tmp{data.suffix}")
    tmp_side = sidecar.with_name(f".{sidecar.name}.{tag}.tmp{sidecar.suffix}")
    try:
        try:
            yield tmp_data, tmp_side
        except UserError as exc:           # a write that failed names the destination, not the temporary
            if getattr(exc, "os_error", None) is None:
                raise
            raise os_error(exc.os_error, str(data)) from None
        if not (tmp_data.is_file() and tmp_side.is_file()):
            raise RuntimeError(f"file_pair({data}): the block must write both {tmp_data.name} and {tmp_side.name}")
        with hold_signals():
            sidecar.unlink(missing_ok=True)
            os.replace(tmp_data, data)
            os.replace(tmp_side, sidecar)
    finally:
        for p in (tmp_data, tmp_side):
            p.unlink(missing_ok=True)


SET_PREFIX, SET_SUFFIX = ".set-", ".tmp"
SET_LOCK = ".lock"            # held by the writing process for the set's whole life
SET_COMMITTED = ".committed"  # every file of the set is written and synced: only renames remain


def _set_files(tmp: Path, last: str) -> list[Path]:
    """The set's files in the order they move in (``last`` at the end); the bookkeeping files excluded."""
    own = {tmp / SET_LOCK, tmp / SET_COMMITTED}
    files = [p for p in tmp.rglob("*") if p.is_file() and p not in own]
    return sorted(files, key=lambda p: (p.relative_to(tmp).as_posix() == last, p.relative_to(tmp).as_posix()))


def _move_in(tmp: Path, folder: Path, last: str) -> int:
    files = _set_files(tmp, last)
    for src in files:
        dst = folder / src.relative_to(tmp)
        dst.parent.mkdir(parents=True, exist_ok=True)
        os.replace(src, dst)
    return len(files)


def settle_sets(folder: str | Path) -> list[str]:
    """Finish what killed runs left in ``folder``: returns one line per temporary folder settled.

    A set killed while moving in (it had reached :data:`SET_COMMITTED`) is moved in the rest
    of the way, so the folder holds the whole new set, not a mix; one killed before is
    removed (the old set was never touched). A temporary folder whose writer is alive (its
    lock held) is left alone.
    """
    folder = Path(folder)
    said = []
    for tmp in sorted(folder.glob(f"{SET_PREFIX}*{SET_SUFFIX}")):
        if not tmp.is_dir():
            continue
        lock = tmp / SET_LOCK
        try:
            fh = open(lock, "a+b")
        except OSError:
            fh = None
        try:
            if fh is not None and not try_lock(fh):
                continue               # a live run's
            if (tmp / SET_COMMITTED).exists():
                n = _move_in(tmp, folder, _committed_last(tmp))
                said.append(f"{folder}: finished moving in the set a killed run left ({n} more files)")
            else:
                said.append(f"{folder}: removed {tmp.name}, the unfinished set of a killed run")
        finally:
            if fh is not None:
                fh.close()
        shutil.rmtree(tmp, ignore_errors=True)
    return said


def _committed_last(tmp: Path) -> str:
    try:
        return json.loads((tmp / SET_COMMITTED).read_text()).get("last", "")
    except (OSError, ValueError):
        return ""


@contextmanager
def hold_signals() -> Iterator[None]:
    """Ctrl-C and SIGTERM recorded, not raised, inside the block; the first is raised after it.

    A handler of our own: the default one could fire inside a finaliser, which swallows it.
    Outside the main thread (no signal handlers there) the block just runs.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    previous = {s: signal.signal(s, lambda signum, _: got.append(signum)) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, signal.default_int_handler if h is None else h)
    if got:
        raise Terminated() if got[0] == signal.SIGTERM else KeyboardInterrupt()


@contextmanager
def output_set(folder: str | Path, last: str = "metrics.json") -> Iterator[Path]:
    """Write several files as one set: all new or all old.

    The block writes into a hidden temporary folder inside ``folder``; only when it
    succeeds are the files moved into place (renames, ``last`` -- the file that says
    the set is complete -- at the end), with Ctrl-C and SIGTERM held off for those
    few renames. A failure, Ctrl-C or SIGTERM inside the block leaves ``folder`` as it
    was (a folder it had to create is removed again). A kill -9 cannot be held off:
    the set is marked committed before the first rename, and the next set written
    into ``folder`` moves the rest in first (:func:`settle_sets`); a set killed before
    that mark is removed. Files of the folder that the set does not write, in it or
    in its subfolders, are left alone; subfolders are merged, never replaced.
    """
    folder = check_output_dir(folder)
    created = [p for p in (folder, *folder.parents) if not p.exists()]
    if not created:
        for line in settle_sets(folder):
            print(f"rwp: {line}", file=sys.stderr)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=SET_PREFIX, suffix=SET_SUFFIX, dir=folder))
        lock = open(tmp / SET_LOCK, "a+b")
        try_lock(lock)
    except OSError as exc:
        raise os_error(exc, str(folder)) from None
    try:
        try:
            yield tmp
            _sync_json(tmp / SET_COMMITTED, {"last": last})
        except BaseException as exc:
            lock.close()
            shutil.rmtree(tmp, ignore_errors=True)
            for p in created:           # innermost first; only if still empty
                try:
                    p.rmdir()
                except OSError:
                    break
            if isinstance(exc, OSError):
                raise os_error(exc, str(folder)) from None
            if isinstance(exc, UserError) and getattr(exc, "os_error", None) is not None:
                # name the file where it was to go, not inside the temporary folder
                raise type(exc)(str(exc).replace(str(tmp), str(folder))) from None
            raise
        with hold_signals():
            _move_in(tmp, folder, last)
    finally:
        lock.close()
        shutil.rmtree(tmp, ignore_errors=True)


def _sync_json(path: Path, obj: Any) -> None:
    """Write ``obj`` to ``path`` and sync it and its folder (the commit mark of a set)."""
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(json.dumps(obj))
        fh.flush()
        os.fsync(fh.fileno())
    if os.name != "nt":
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def dumps_json(obj: Any, *, exact: bool = False) -> str:
    """``obj`` as indented JSON, every number at its written precision (:func:`rounded`), or with
    ``exact`` every bit of it (a capture's sidecar: raw data, a calibration the rig reported)."""
    return json.dumps(_rounded(obj, "exact", "", None) if exact else rounded(obj), indent=2, sort_keys=False) + "\n"


def write_json(path: str | Path, obj: Any, *, exact: bool = False) -> None:
    """Write ``obj`` as JSON atomically, at the written precision (:func:`rounded`; NaN and
    infinity become null), or with ``exact`` every bit (:func:`dumps_json`)."""
    with atomic_path(path) as fh:
        fh.write(dumps_json(obj, exact=exact))


def read_json(path: str | Path, what: str = "JSON") -> Any:
    """The JSON in ``path``; a file that cannot be read or parsed is one :class:`UserError` line
    naming the file and ``what`` it should have held (``cannot read the fit (...)``)."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserError(f"{path}: cannot read {what} ({exc})") from None


def read_record(path: str | Path, what: str, from_dict: Callable[[dict[str, Any]], Any]) -> Any:
    """The typed result ``from_dict`` makes of the JSON object in ``path``: a file that cannot be
    read, holds no object or lacks a field is one :class:`UserError` line naming the file, ``what``
    it should have been (``a friction fit``) and the field (``from_dict`` raises ``KeyError`` for a missing one)."""
    doc = read_json(path, what)
    if not isinstance(doc, dict):
        raise UserError(f"{path}: not {what} (not a JSON object)")
    try:
        return from_dict(doc)
    except KeyError as exc:
        raise UserError(f"{path}: not {what} (field {exc} missing)") from None
    except (TypeError, ValueError, AttributeError) as exc:
        raise UserError(f"{path}: not {what} ({exc})") from None


def write_text(path: str | Path, text: str) -> None:
    with atomic_path(path) as fh:
        fh.write(text)


def write_csv(path: str | Path, frame: Any, **kwargs: Any) -> None:
    """Write a DataFrame as CSV atomically, its floats at :data:`CSV_FLOAT_FORMAT` unless the
    caller says otherwise (``float_format``; None keeps every bit, as a recording's samples do:
    :func:`pipeline.recording.write`)."""
    kwargs.setdefault("float_format", CSV_FLOAT_FORMAT)
    with atomic_path(path) as fh:
        frame.to_csv(fh, index=False, **kwargs)


LIBRARIES = ("numpy", "scipy", "numba")
"""The libraries whose arithmetic a result's last digits depend on (vector maths, BLAS and
LAPACK, the compiled simulator): their versions go into every output's provenance, and
``constraints.txt`` fixes them."""


def library_versions() -> dict[str, str | None]:
    """The installed versions of :data:`LIBRARIES` (None for one that is not installed), read from
    the installed packages' metadata without importing them."""
    from importlib import metadata

    out: dict[str, str | None] = {}
    for name in LIBRARIES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes (provenance of inputs)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
