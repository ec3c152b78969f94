"""Fixtures of the command modules' tests: a module's sub-command registered alone, and parsed."""

from __future__ import annotations

import argparse
from types import ModuleType

import pytest

from pipeline.cli import OneLineParser


def parse_with(module: ModuleType, *argv: str) -> argparse.Namespace:
    """``argv`` parsed by a parser holding only ``module``'s sub-commands (its ``register``)."""
    parser = OneLineParser(prog="rwp")
    module.register(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args(list(argv))


@pytest.fixture
def parse():
    """:func:`parse_with`, as a fixture."""
    return parse_with
