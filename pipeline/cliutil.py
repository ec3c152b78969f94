"""Arguments every sub-command shares: the parameters file and ``--set`` overrides."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from pipeline.model.params import Params, apply_overrides, params_from_dict, read_yaml


def add_params_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", default="params.yaml", metavar="FILE",
                        help="parameters file (default: params.yaml)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a parameter, e.g. --set control.smc.eta=8 (repeatable)")


def load_raw(args: argparse.Namespace, extra: list[str] | None = None) -> dict[str, Any]:
    """The parameters mapping with ``--set`` and ``extra`` overrides applied (extras last)."""
    return apply_overrides(read_yaml(Path(args.params)), list(args.overrides) + list(extra or []))


def load(args: argparse.Namespace, extra: list[str] | None = None) -> Params:
    """:class:`Params` from ``--params`` with ``--set`` and ``extra`` overrides."""
    return params_from_dict(load_raw(args, extra))
