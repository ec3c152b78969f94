"""Arguments every sub-command shares: the parameters file and ``--set`` overrides."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import yaml

from pipeline.errors import UserError
from pipeline.model.params import Params, apply_overrides, params_from_dict, read_yaml


PACKAGED_DEFAULTS = Path(__file__).resolve().parent / "defaults.yaml"
"""The defaults that ship inside the package: the file the project's ``params.yaml`` starts from."""


def default_params_file() -> Path:
    """``params.yaml`` in the working folder if there is one, else the package's defaults."""
    here = Path("params.yaml")
    return here if here.is_file() else PACKAGED_DEFAULTS


def positive_float(text: str) -> float:
    """An argparse type: a finite number above 0."""
    import math

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a positive number")
    return value


def positive_int(text: str) -> int:
    """An argparse type: a whole number of at least 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: must be at least 1")
    return value


def add_params_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", default=None, type=Path, metavar="FILE",
                        help="parameters file (default: ./params.yaml, else the defaults shipped "
                             "in the package)")
    parser.add_argument("--overrides", dest="overrides_files", action="append", default=[], type=Path,
                        metavar="FILE",
                        help="a stage's output whose `overrides` mapping (dotted key: value) replaces "
                             "parameters, e.g. the tuned estimator noise (repeatable; before --set)")
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                        help="override a parameter, e.g. --set control.smc.eta=8 (repeatable)")


def file_overrides(path: Path) -> list[str]:
    """``key=value`` items from the ``overrides`` mapping of a YAML or JSON file."""
    data = read_yaml(path)
    over = data.get("overrides")
    if not isinstance(over, dict) or not over:
        raise UserError(f"{path}: no `overrides` mapping of dotted parameter keys")
    return [f"{k}={yaml.safe_dump(v, default_flow_style=True).strip().removesuffix('...').strip()}"
            for k, v in over.items()]


def load_raw(args: argparse.Namespace, extra: list[str] | None = None) -> dict[str, Any]:
    """The parameters mapping with ``--overrides`` files, ``--set`` and ``extra`` applied, in that order."""
    items: list[str] = []
    for path in getattr(args, "overrides_files", []):
        items += file_overrides(path)
    return apply_overrides(read_yaml(Path(args.params or default_params_file())),
                           items + list(args.sets) + list(extra or []))


def load(args: argparse.Namespace, extra: list[str] | None = None) -> Params:
    """:class:`Params` from ``--params`` with ``--set`` and ``extra`` overrides."""
    return params_from_dict(load_raw(args, extra))


# destinations every sub-command may take, checked before any work starts
OUTPUT_FILE_ARGS = ("out", "header")
OUTPUT_DIR_ARGS = ("out_dir", "figures", "processed_dir", "raw_dir", "out_root", "processed_root")
DIR_OUT_COMMANDS = ("report",)    # whose --out is a folder


def check_outputs(args: argparse.Namespace) -> None:
    """One-line :class:`UserError` for a destination that cannot be written (a folder given for
    a file, a file for a folder, a parent that is a file, no permission), before anything runs."""
    from pipeline.io import check_output, check_output_dir

    dirs = OUTPUT_DIR_ARGS + (("out",) if getattr(args, "command", None) in DIR_OUT_COMMANDS else ())
    for name in OUTPUT_FILE_ARGS + OUTPUT_DIR_ARGS + ("out",):
        value = getattr(args, name, None)
        if not isinstance(value, (str, Path)):
            continue
        if name in dirs:
            check_output_dir(value)
        else:
            check_output(value)
