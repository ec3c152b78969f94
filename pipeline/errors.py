"""What can go wrong, by kind, and the exit status of each kind: the command line's contract.

Every failure ends as one line on stderr, never a traceback, with the status of its kind:

=====  ==========================================================================
code   kind
=====  ==========================================================================
0      done
1      the rig or the machine: a lost or dead rig, a port in use, a full disk, no
       memory (:class:`RigError`); what was saved before is kept
2      bad input: a file, a parameter or the command line (:class:`UserError`)
130    Ctrl-C (128 + SIGINT): the rig is stopped, what was recorded is kept
143    SIGTERM (128 + SIGTERM): the same clean-up as Ctrl-C (:class:`Terminated`)
=====  ==========================================================================
"""

from __future__ import annotations

import errno
import signal
from typing import Any, Callable

EXIT_OK = 0
EXIT_RIG = 1
EXIT_USER = 2
EXIT_INTERRUPTED = 128 + signal.SIGINT
EXIT_TERMINATED = 128 + signal.SIGTERM

# a write that failed because the disk (or the quota, or the file-size limit) is full
FULL_DISK_ERRNOS = frozenset(e for e in (errno.ENOSPC, getattr(errno, "EDQUOT", None), errno.EFBIG) if e)
PATH_ERRNOS = frozenset((errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOENT, errno.ENOTDIR, errno.EISDIR))


class UserError(Exception):
    """A mistake in input, parameters or command line; the message names the culprit."""

    exit_code = EXIT_USER


class RigError(UserError):
    """The rig or the machine failed, not the input (a lost rig, a busy port, a full disk): exit 1.

    A :class:`UserError` too, so every place that turns one into a single line does so for this.
    """

    exit_code = EXIT_RIG


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C would be so that the same clean-up runs; exit 143."""

    exit_code = EXIT_TERMINATED


def interrupt_code(exc: BaseException) -> int:
    """The exit status of a Ctrl-C (130) or a SIGTERM (143)."""
    return getattr(exc, "exit_code", EXIT_INTERRUPTED)


def interrupt_word(exc: BaseException) -> str:
    """``interrupted`` (Ctrl-C) or ``terminated`` (SIGTERM): how a recording says it was cut."""
    return "terminated" if isinstance(exc, Terminated) else "interrupted"


def raise_terminated(signum: int, frame: Any) -> None:
    """A SIGTERM handler: raise :class:`Terminated` in the main thread."""
    raise Terminated()


def install_sigterm() -> Callable | int | None:
    """Make SIGTERM raise :class:`Terminated` (main thread only); returns the previous handler."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, raise_terminated)


def os_error(exc: OSError, what: str, kept: str = "nothing saved before was changed") -> UserError:
    """One line for an OSError met while writing ``what``: the cause, what was kept, the remedy.

    A full disk or a failing one is the machine's (:class:`RigError`, exit 1); a destination that
    cannot be written (permissions, a read-only or missing folder) is the input's (exit 2).
    """
    if exc.errno in FULL_DISK_ERRNOS:
        err: UserError = RigError(f"{what}: the disk is full ({exc.strerror}); {kept}; free some space and run again")
    elif exc.errno in PATH_ERRNOS:      # where the user asked to write: their input
        err = UserError(f"{what}: cannot write there ({exc.strerror}); {kept}")
    else:
        err = RigError(f"{what}: cannot write ({exc.strerror or exc}); {kept}")
    err.os_error = exc          # for a caller that words what it kept itself
    return err


def did_you_mean(word: str, choices: list[str] | tuple[str, ...]) -> str:
    """``" (did you mean X?)"`` naming the choices closest to ``word`` (difflib), else all of them."""
    import difflib

    close = difflib.get_close_matches(word, list(choices), n=3, cutoff=0.7)
    if close:
        return f" (did you mean {' or '.join(close)}?)"
    return f" (choose from {', '.join(choices)})"
