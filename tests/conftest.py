"""Shared fixtures: the paper's parameters, loaded the way the CLI loads them."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.model.params import Params, load_params

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def params() -> Params:
    """The committed params.yaml (the paper's rig)."""
    return load_params(ROOT / "params.yaml")


def with_overrides(*overrides: str) -> Params:
    return load_params(ROOT / "params.yaml", list(overrides))
