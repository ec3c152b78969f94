"""``python -m pipeline`` (pipeline/__main__.py) is ``rwp``: same parser, same exit status."""

from __future__ import annotations

import runpy
import sys

import pytest

from pipeline import __version__


def test_python_m_pipeline_runs_the_command_line_and_exits_with_its_status(monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["rwp", "--version"])
    with pytest.raises(SystemExit) as exc:
        runpy.run_module("pipeline.__main__", run_name="__main__")
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"rwp {__version__}"
    monkeypatch.setattr(sys, "argv", ["rwp"])
    with pytest.raises(SystemExit) as exc:
        runpy.run_module("pipeline.__main__", run_name="__main__")
    assert exc.value.code == 2 and "the following arguments are required: COMMAND" in capsys.readouterr().err
