"""``rwp report``'s registration (pipeline/report/commands.py): the sub-command runs the report's build."""

from __future__ import annotations

from pipeline.report import build, commands
from tests.stages.conftest import parse_with


def test_rwp_report_runs_the_reports_build():
    args = parse_with(commands, "report")
    assert args.func is build.run
