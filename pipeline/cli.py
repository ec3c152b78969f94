"""The ``rwp`` command: one thin sub-command per pipeline stage.

Each stage registers its sub-commands from its own ``commands`` module (listed
in ``COMMAND_MODULES``); a sub-command parses arguments, calls one package
function and writes files. Every failure ends as one line on stderr, never a
traceback, with the exit status of its kind (:mod:`pipeline.errors`): 2 for a
user's mistake, 1 for the rig or the machine (a full disk, no memory), 130 for
Ctrl-C and 143 for SIGTERM, which runs the same clean-up as Ctrl-C.

Only the module of the sub-command that runs is imported (``COMMANDS`` says
which registers what), so ``rwp --help`` and each pipeline stage start without
loading every other stage's libraries. A sub-command missing from
``COMMANDS`` still works: then every module is imported.

A word that is not one of a command's choices is answered with the closest ones
(``rwp simulat`` -> did you mean simulate?). The ``rwp`` process draws its figures
into files with matplotlib's Agg backend (no window, any OS, with or without a
display) unless ``MPLBACKEND`` says otherwise; called in-process (a notebook, the
tests) it leaves the caller's backend alone.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from pipeline import __version__
from pipeline import errors
from pipeline.errors import UserError, did_you_mean

COMMAND_MODULES = (
    "pipeline.stages.simulate",
    "pipeline.stages.tune",
    "pipeline.stages.trial",
    "pipeline.report.commands",
    "pipeline.stages.fit",
    "pipeline.stages.estimate",
    "pipeline.stages.rig_command",
    "pipeline.stages.model",
    "pipeline.stages.export",
    "pipeline.stages.init",
    "pipeline.batch",
)

COMMANDS = {  # top-level sub-command: (the module that registers it, its one-line help)
    "simulate": ("pipeline.stages.simulate", "simulate closed-loop runs"),
    "tune": ("pipeline.stages.tune", "robust gain tuning on the identified model"),
    "trial": ("pipeline.stages.trial", "closed-loop trials on the rig (virtual by default)"),
    "report": ("pipeline.report.commands", "regenerate the paper's tables and figures"),
    "fit": ("pipeline.stages.fit", "identify friction or motor constants from recordings"),
    "synth": ("pipeline.stages.fit",
              "simulated rig recordings (drop tests, motor steps) from params.yaml virtual_rig.truth"),
    "estimate": ("pipeline.stages.estimate", "estimate angle, rate and acceleration; tune; firmware gains"),
    "init": ("pipeline.stages.init", "set up a new rig: write its params.yaml, then check and calibrate it"),
    "ports": ("pipeline.stages.rig_command", "list serial ports"),
    "rig": ("pipeline.stages.rig_command", "the rig itself: calibrate it, check it, or serve the virtual one"),
    "capture": ("pipeline.stages.rig_command", "record a drop test, motor step or trial from the rig"),
    "ingest": ("pipeline.stages.rig_command", "raw recordings to data/processed/"),
    "model": ("pipeline.stages.model", "the model's own evidence for the report (errata, truth, quoted values)"),
    "export": ("pipeline.stages.export",
               "the identified plant as a python-control system and its linearisation (JSON, .mat)"),
    "batch": ("pipeline.batch", "run several independent rwp commands at once, over the cores (one stage, one start-up)"),
}


class OneLineParser(argparse.ArgumentParser):
    """argparse with its errors on one line (``--help`` still prints the usage), and the closest
    choices named when a word is not one of them."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")

    def _check_value(self, action: argparse.Action, value) -> None:  # type: ignore[override]
        if action.choices is not None and value not in action.choices:
            hint = did_you_mean(str(value), [str(c) for c in action.choices])
            if isinstance(action, argparse._SubParsersAction):
                raise argparse.ArgumentError(None, f"unknown command {value!r}{hint}")
            raise argparse.ArgumentError(action, f"invalid choice {value!r}{hint}")


def build_parser(modules: tuple[str, ...] = COMMAND_MODULES) -> argparse.ArgumentParser:
    """The parser with ``modules``' sub-commands in full and every other one by name and help only."""
    parser = OneLineParser(
        prog="rwp", description="Two-reaction-wheel pendulum: identify, estimate, control, report.")
    parser.add_argument("--version", action="version", version=f"rwp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in modules:
        importlib.import_module(name).register(sub)
    for command, (_, help_) in COMMANDS.items():
        if command not in sub.choices:
            sub.add_parser(command, help=help_, add_help=False)
    return parser


def modules_for(argv: list[str]) -> tuple[str, ...]:
    """The command modules ``argv`` needs: none for ``--help``/``--version``, all for an unknown word."""
    words = [a for a in argv if not a.startswith("-")]
    if not words:
        return ()
    return (COMMANDS[words[0]][0],) if words[0] in COMMANDS else COMMAND_MODULES


def main(argv: list[str] | None = None) -> int:
    """``rwp ARGV``; None: this process's own command line (then figures go to files: Agg)."""
    if argv is None and "MPLBACKEND" not in os.environ:
        os.environ["MPLBACKEND"] = "Agg"    # read by matplotlib when a command first imports it
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(modules_for(argv))
    args = parser.parse_args(argv)
    if getattr(args, "params", False) is None:   # no --params: ./params.yaml, else the packaged defaults
        from pipeline.stages.common import default_params_file

        args.params = default_params_file()
    previous = errors.install_sigterm()     # SIGTERM cleans up as Ctrl-C does
    try:
        from pipeline.stages.common import check_outputs

        check_outputs(args)
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"rwp: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt as exc:
        print(f"rwp: {errors.interrupt_word(exc)}", file=sys.stderr)
        return errors.interrupt_code(exc)
    except MemoryError:
        print("rwp: error: out of memory; close other programs or give the command smaller inputs "
              "(nothing saved before was changed)", file=sys.stderr)
        return errors.EXIT_RIG
    except OSError as exc:      # the machine's, not the input's: the stages name their own files
        what = exc.filename or "a file"
        print(f"rwp: error: {errors.os_error(exc, str(what))}", file=sys.stderr)
        return errors.EXIT_RIG
    finally:
        if previous is not None:
            import signal

            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
