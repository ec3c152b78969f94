"""Shared fixtures: the paper's parameters, loaded the way the CLI loads them."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.model.params import Params, load_params

from tests.paths import ROOT


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def params() -> Params:
    """The committed params.yaml (the paper's rig)."""
    return load_params(ROOT / "params.yaml")


def params_data() -> dict:
    """The committed params.yaml as its raw mapping (a fresh copy each call: a test may edit it)."""
    from pipeline import yamlio

    data: dict = yamlio.load((ROOT / "params.yaml").read_text())
    return data


def with_overrides(*overrides: str) -> Params:
    return load_params(ROOT / "params.yaml", list(overrides))


def sigint_as_default() -> None:
    """``preexec_fn`` for a child that a test interrupts: SIGINT back to its default action.

    A shell runs a background job (``cmd &``) with SIGINT ignored, and an ignored
    signal is inherited: a Python child would then never see Ctrl-C.
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture
def sigint_raises():
    """In-process: SIGINT raises KeyboardInterrupt, as in a terminal (whatever the runner inherited)."""
    import signal

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


KILL_AT_NTH_REPLACE = """
import os, sys
import pipeline.atomic_files as io
_real, _n, _k = os.replace, [0], int(sys.argv[-1])
def _replace(a, b):
    _n[0] += 1
    if _n[0] == _k:
        os.kill(os.getpid(), 9)
    _real(a, b)
io.os.replace = _replace
"""
"""The prelude of a child script (``python -c PRELUDE + BODY ... N``) that kill -9s itself at its N-th
rename (``os.replace``, what every atomic write ends with): a kill between any two files."""
