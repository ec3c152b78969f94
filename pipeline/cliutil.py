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
