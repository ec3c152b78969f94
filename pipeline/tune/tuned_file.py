"""A tuning run's file (``rwp tune --out``, ``data/processed/tune/<law>_<mode>.yaml``) as one typed value.

:class:`TunedGains` is what ``rwp tune`` writes and ``rwp trial --gains`` reads: the search's
answer (:class:`pipeline.tune.search.TuneResult`) with its region of attraction, the draws, the
weights and the provenance of the model it was tuned on. Its ``overrides`` are what
``--overrides FILE`` / ``--gains FILE`` apply (:func:`pipeline.stages.common.compose_params`).
:func:`write` and :func:`read` are its one writer and reader; the layout (keys, order, the
comment line, every number at its written precision) is the report's and the notebooks'.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import yaml

from pipeline import yamlio
from pipeline.errors import UserError
from pipeline.atomic_files import write_text
from pipeline.precision import rounded

HEADER = "# rwp tune: robust gains (values are the tuned parameters as params.yaml paths)\n"


@dataclasses.dataclass(frozen=True)
class TunedGains:
    """A tuning run's answer as its file holds it.

    Attributes
    ----------
    controller, mode : str
        The law and ``paper`` (the paper's estimator, rest off) or ``tuned``.
    values : dict of str to float
        The tuned values by ``params.yaml`` path.
    overrides : dict of str to value
        ``values`` with the estimator and rest they were tuned with: what ``--gains`` applies.
    cost : dict
        Cost terms on the validation draws: ``tuned`` (with its standard error) and, mode
        ``paper``, the paper's gains as configured and with raw finite differences.
    equally_good : dict of str to [lo, hi]
        Each tuned value's range over the candidates within one standard error of ``best_cost``.
    standard_error, best_cost : float
        The descent's minimum and its Monte Carlo standard error.
    rule : str
        How the answer was picked among the equally good.
    at_search_bound : list of str
        Tuned values at (one grid node of) their search bound.
    region_of_attraction, search, draws, weights, provenance : dict
        The tuned law's region of attraction; the search's record (settle, seconds, CPU
        seconds and simulations by phase); the check and validation draws; the cost's weights;
        where the model came from (source, model, sensing, estimator, identification, params).
    """

    controller: str
    mode: str
    values: dict[str, float]
    overrides: dict[str, Any]
    cost: dict[str, Any]
    equally_good: dict[str, list[float]]
    standard_error: float
    best_cost: float
    rule: str
    at_search_bound: list[str]
    region_of_attraction: dict[str, Any]
    search: dict[str, Any]
    draws: dict[str, Any]
    weights: dict[str, Any]
    provenance: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """The file's mapping, in its key order."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls, doc: dict[str, Any]) -> TunedGains:
        """The tuning run in ``doc``; ``KeyError`` names a missing field (:func:`read` says which file)."""
        return cls(**{f.name: doc[f.name] for f in dataclasses.fields(cls)})


def write(path: str | Path, tuned: TunedGains) -> None:
    """Write ``tuned`` as YAML (the comment line, then every field at its written precision)."""
    write_text(path, HEADER + yaml.safe_dump(rounded(tuned.to_dict()), sort_keys=False))


def read(path: str | Path) -> TunedGains:
    """The tuning run in ``path`` (``rwp tune --out``); anything else is one :class:`UserError` line."""
    path = Path(path)
    try:
        doc = yamlio.load(path.read_text(), where=str(path))
    except OSError as exc:
        raise UserError(f"{path}: cannot read ({exc.strerror})") from None
    except (yaml.YAMLError, UnicodeDecodeError):
        raise UserError(f"{path}: not valid YAML") from None
    if not isinstance(doc, dict):
        raise UserError(f"{path}: not a gains file (expected a mapping with `values`, the output of `rwp tune`)")
    for key in ("values", "overrides"):
        if not isinstance(doc.get(key), dict) or not doc[key]:
            raise UserError(f"{path}: no `{key}` mapping (expected the output of `rwp tune`)")
    try:
        return TunedGains.from_dict(doc)
    except KeyError as exc:
        raise UserError(f"{path}: not the output of `rwp tune` (field {exc} missing)") from None
