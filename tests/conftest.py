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


@pytest.fixture
def drawn_figures(monkeypatch):
    """``plotstyle.save`` audits each figure as it does (a problem is a ``FigureDataWarning``, an error in
    the tests) and keeps it instead of rendering PNG and PDF: ``[(stem, figure)]``, for the tests of what a
    figure shows (rendering is ``plotstyle.save``'s own, tested with the report's figures)."""
    import warnings

    import matplotlib.pyplot as plt

    from pipeline import plotstyle

    drawn: list = []

    def save(fig, stem):
        for problem in plotstyle.audit(fig):
            warnings.warn(f"{Path(stem).name}: {problem}", plotstyle.FigureDataWarning, stacklevel=2)
        drawn.append((Path(stem), fig))
        plt.close(fig)
        return [Path(stem).with_suffix(".png"), Path(stem).with_suffix(".pdf")]

    monkeypatch.setattr(plotstyle, "save", save)
    return drawn
