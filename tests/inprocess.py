"""Run ``rwp`` in this process (through ``main()``), as a subprocess would, minus the interpreter start.

A fresh interpreter per command costs seconds (imports, numba's cache) and
adds nothing to what a CLI test checks: the exit status, stdout and stderr.
Tests that need a real process (signals, a pty served while another reads it)
keep one.
"""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
from pathlib import Path

from pipeline.cli import main


def rwp(*args: str | Path, cwd: str | Path | None = None,
        env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """``rwp ARGS`` run in-process: a :class:`subprocess.CompletedProcess` with the captured output."""
    argv = [str(a) for a in args]
    out, err = io.StringIO(), io.StringIO()
    here, saved = os.getcwd(), dict(os.environ)
    try:
        if cwd is not None:
            os.chdir(cwd)
        if env is not None:
            os.environ.clear()
            os.environ.update(env)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:       # argparse: --help, usage errors
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    finally:
        os.chdir(here)
        os.environ.clear()
        os.environ.update(saved)
    return subprocess.CompletedProcess(["rwp", *argv], code, out.getvalue(), err.getvalue())
