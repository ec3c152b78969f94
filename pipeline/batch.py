"""``rwp batch``: several independent ``rwp`` commands as one pipeline stage, over the cores.

DVC runs a pipeline's stages one after another, and each ``rwp`` process pays its start-up
(pandas, numba, pydantic's schema, numba's cache) before its work. A stage whose command is
``rwp batch "CMD1" "CMD2" ...`` parses every command line first (a bad one stops the stage before
any runs), importing their modules once, then runs each in a child process forked from this one,
as many at a time as there are cores: the children share those imports. On a real rig (a command
whose port is not ``sim``) they run one after another in this process, in the order given: one
port, one operator. Commands after ``--then`` start once every one before has succeeded, so a
stage can ingest its recordings and then fit them without a second start-up. It sits above
:mod:`pipeline.cli` (it runs ``rwp`` commands through :func:`pipeline.cli.main`).
"""

from __future__ import annotations

import argparse
import os
import sys

from pipeline import cli, errors
from pipeline.errors import UserError


def register(sub: argparse._SubParsersAction) -> None:
    """``rwp batch``: the commands of a stage that groups several, each in its own process."""
    p = sub.add_parser(
        "batch", help=cli.COMMANDS["batch"][1],
        description="Run each COMMAND (one quoted rwp command line, without the leading `rwp`) as "
                    "`rwp COMMAND` would, up to --jobs at a time. Every command line is checked before "
                    "any runs; the libraries are imported once and each command runs in a child "
                    "process forked from this one (where the OS cannot fork, a fresh one). The "
                    "commands of one group must not read each other's outputs. When one of them opens a real "
                    "rig (a port other than sim), all run one after another, in the order given. "
                    "Commands after --then run once every command before it has succeeded (they may "
                    "read those outputs). "
                    "Exit status: the first failed command's (in the order given), 0 when all succeed.")
    p.add_argument("--jobs", type=int, default=None,
                   help="commands at once (default: the cores this process may use)")
    p.add_argument("commands", nargs="+", metavar="COMMAND", help="one rwp command line, quoted")
    p.add_argument("--then", action="append", nargs="+", default=[], metavar="COMMAND",
                   help="commands to run after all the ones before have succeeded (repeatable: one "
                        "more step each)")
    p.set_defaults(func=run_batch)


def _batch_argvs(commands: list[str]) -> tuple[list[list[str]], bool]:
    """Each command line split and parsed as ``rwp`` would (its modules imported here, once, for the
    children to share), and whether one of them opens a real rig (not ``sim``); a one-line
    :class:`UserError` naming the first that is not a command."""
    import shlex

    argvs, real_port = [], False
    for i, line in enumerate(commands, 1):
        try:
            argv = shlex.split(line)
        except ValueError as exc:
            raise UserError(f"batch command {i} ({line!r}): {exc}") from None
        if not argv or argv[0] not in cli.COMMANDS or argv[0] == "batch":
            word = argv[0] if argv else ""
            raise UserError(f"batch command {i}: {word!r} is not an rwp command (one of: "
                            f"{', '.join(c for c in cli.COMMANDS if c != 'batch')})")
        args = cli.build_parser(cli.modules_for(argv)).parse_args(argv)    # a bad option exits 2 here
        from pipeline.stages.common import check_outputs, compose, default_params_file

        if getattr(args, "params", False) is None:
            args.params = default_params_file()
        check_outputs(args)
        if hasattr(args, "port"):     # the port as the command resolves it: --port, else rig.port
            port = args.port or compose(args, identified=False, override_files=[]).params.rig.port
            real_port = real_port or str(port) != "sim"
        argvs.append(argv)
    return argvs, real_port


def _forks() -> bool:
    import multiprocessing

    return "fork" in multiprocessing.get_all_start_methods()


def _warm(argvs: list[list[str]]) -> None:
    """What the commands import when they run, imported here once for the forked children to share:
    each command module's ``warm()`` where it has one, and numba's compiler context (which loading
    the first compiled function from the cache would otherwise build in every child)."""
    import importlib

    for name in dict.fromkeys(cli.modules_for(argv)[0] for argv in argvs):
        warm = getattr(importlib.import_module(name), "warm", None)
        if warm is not None:
            warm()
    if "numba" in sys.modules:
        from numba.core.registry import cpu_target

        cpu_target.target_context.refresh()


def _run_one(argv: list[str]) -> None:
    sys.exit(cli.main(argv))


def _run_all(argvs: list[list[str]], jobs: int) -> list[int]:
    """Each of ``argvs`` in a child process of its own, ``jobs`` at a time; their exit statuses.
    Ctrl-C (which the children receive too) starts no more and waits for the running ones."""
    import multiprocessing
    from multiprocessing.connection import wait

    # forked, a child shares the libraries this process imported in parsing the command lines; a
    # fresh one (where the OS cannot fork) imports its own
    method = "fork" if _forks() else "spawn"
    ctx = multiprocessing.get_context(method)
    todo = list(enumerate(argvs))
    running: dict[int, multiprocessing.process.BaseProcess] = {}
    codes = [errors.EXIT_RIG] * len(argvs)
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        while todo or running:
            while todo and len(running) < jobs:
                i, argv = todo.pop(0)
                running[i] = ctx.Process(target=_run_one, args=(argv,), name=f"rwp {argv[0]}")
                running[i].start()
            wait([proc.sentinel for proc in running.values()])
            for i, proc in list(running.items()):
                if proc.exitcode is not None:
                    proc.join()
                    codes[i] = proc.exitcode if proc.exitcode >= 0 else 128 - proc.exitcode
                    if proc.exitcode < 0:
                        print(f"rwp batch: error: `rwp {' '.join(argvs[i][:2])} ...` was killed "
                              f"(signal {-proc.exitcode})", file=sys.stderr)
                    del running[i]
    finally:
        for proc in running.values():     # interrupted: the children end as Ctrl-C ends them
            proc.join()
    return codes


def _run_in_turn(argvs: list[list[str]]) -> list[int]:
    """Each of ``argvs`` in this process, in order; an interrupted one (Ctrl-C, SIGTERM) starts no more."""
    codes = []
    for argv in argvs:
        codes.append(cli.main(argv))
        if codes[-1] in (errors.EXIT_INTERRUPTED, errors.EXIT_TERMINATED):
            break
    return codes


def run_batch(args: argparse.Namespace) -> int:
    """Run ``args.commands``, then each ``--then`` group, over ``args.jobs`` processes; the first
    failure's exit status (a failed group runs no later one)."""
    if args.jobs is not None and args.jobs < 1:
        raise UserError(f"--jobs must be at least 1, not {args.jobs}")
    groups = [args.commands, *args.then]
    argvs, real_port = _batch_argvs([line for group in groups for line in group])
    steps, start = [], 0
    for group in groups:
        steps.append(argvs[start:start + len(group)])
        start += len(group)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    # a real rig is one port and one operator: its commands run one after another, as they are given
    jobs = 1 if real_port else min(max(map(len, steps)), args.jobs or cores)
    if jobs > 1 and _forks():     # a fresh (spawned) child would import everything again anyway
        _warm(argvs)
    codes: list[int] = []
    for step in steps:
        codes += _run_in_turn(step) if jobs == 1 else _run_all(step, min(jobs, len(step)))
        if any(codes):
            break
    failed = [(argv, code) for argv, code in zip(argvs, codes) if code]
    if failed:
        argv, code = failed[0]
        left = len(argvs) - len(codes)
        print(f"rwp batch: {len(failed)} of {len(argvs)} commands failed, the first `rwp {' '.join(argv[:2])} ...` "
              f"(exit {code})" + (f"; {left} after --then not run" if left else ""), file=sys.stderr)
        return code
    return 0
