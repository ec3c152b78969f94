"""The ``rwp`` command: one thin sub-command per pipeline stage.

Each stage registers its sub-commands from its own ``commands`` module (listed
in ``COMMAND_MODULES``); a sub-command parses arguments, calls one package
function and writes files. User mistakes raise :class:`UserError` and end as
one line on stderr with exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from pipeline import __version__
from pipeline.errors import UserError

COMMAND_MODULES = (
    "pipeline.sim.commands",
    "pipeline.tune.commands",
    "pipeline.rig.trial_commands",
    "pipeline.report.commands",
    "pipeline.identify.commands",
    "pipeline.estimate.commands",
    "pipeline.rig.commands",
)


class OneLineParser(argparse.ArgumentParser):
    """argparse with its errors on one line (``--help`` still prints the usage)."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="rwp", description="Two-reaction-wheel pendulum: identify, estimate, control, report.")
    parser.add_argument("--version", action="version", version=f"rwp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        from pipeline.cliutil import check_outputs

        check_outputs(args)
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"rwp: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rwp: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
