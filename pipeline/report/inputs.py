"""The computing stages' outputs written for the report (``data/processed/report_inputs/``).

The report reads files only. What it shows that is computed rather than measured
comes from these stages, each in the package that owns the computation:

* ``rwp model evidence`` -> ``model/evidence.json`` (errata evidence, the virtual
  rig's truth as the fits see it, the parameter values quoted) and
  ``model/momentum.csv`` (the errata figure's runs);
* ``rwp estimate smooth`` -> ``smoothed/index.json`` and one CSV per SMC trial
  repeat (the offline smoothed angle and rate of Figs. 7-8);
* ``rwp estimate figure`` -> ``estimate_figure/estimate_theta_dot.{png,pdf}``;
* ``rwp fit figures`` -> ``fit_figures/fig2_drop_fit_<i>.{png,pdf}``, ``motor_step_fit.{png,pdf}``.
"""

from __future__ import annotations

import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from pipeline.errors import UserError
from pipeline.atomic_files import atomic_path, sha256
from pipeline.report.loaders import read_json

DEFAULT_ROOT = Path("data/processed/report_inputs")


@dataclass
class ModelEvidence:
    """``rwp model evidence``'s output: see :mod:`pipeline.model.evidence`."""

    errata: dict[str, dict[str, float]]
    values: dict[str, Any]          # dotted parameter name -> value
    truth: dict[str, Any] | None
    operator: dict[str, Any]
    rig_trial: dict[str, Any]
    momentum: pd.DataFrame = field(repr=False)
    source: dict[str, Any] = field(default_factory=dict)


def load_model_evidence(folder: Path) -> ModelEvidence:
    path = Path(folder) / "evidence.json"
    if not path.is_file():
        raise UserError(f"{path}: no model evidence; run `rwp model evidence --out-dir {folder}` "
                        "(the sims stage)")
    ev = read_json(path)
    try:
        momentum = pd.read_csv(Path(folder) / "momentum.csv")
        return ModelEvidence(errata=ev["errata"], values=ev["values"], truth=ev.get("truth"),
                             operator=ev.get("operator") or {}, rig_trial=ev.get("rig_trial") or {},
                             momentum=momentum, source=ev.get("source") or {})
    except (OSError, ValueError) as exc:
        raise UserError(f"{Path(folder) / 'momentum.csv'}: cannot read it ({exc})") from None
    except KeyError as exc:
        raise UserError(f"{path}: not rwp model evidence's output (no {exc})") from None


def load_smoothed(folder: Path | None) -> dict[str, pd.DataFrame]:
    """``{processed recording path: smoothed frame}`` from ``rwp estimate smooth``'s folder (empty if none).

    A recording changed since it was smoothed (sha256) is refused: the curve would not be its own.
    """
    if folder is None:
        return {}
    index_path = Path(folder) / "index.json"
    if not index_path.is_file():
        raise UserError(f"{index_path}: no smoothed series; run `rwp estimate smooth` (the report stage runs it first)")
    out = {}
    for rec, entry in (read_json(index_path).get("series") or {}).items():
        if Path(rec).exists() and sha256(rec) != entry.get("recording_sha256"):
            raise UserError(f"{rec}: changed since it was smoothed ({index_path}); rerun rwp estimate smooth")
        path = Path(folder) / entry["file"]
        try:
            out[rec] = pd.read_csv(path)
        except (OSError, ValueError) as exc:
            raise UserError(f"{path}: cannot read the smoothed series ({exc})") from None
    return out


def _figure_order(path: Path) -> tuple[str, int, bool]:
    m = re.fullmatch(r"(.*?)(\d*)", path.stem)
    return m.group(1), int(m.group(2) or -1), path.suffix != ".png"


def copy_figures(folder: Path, stems: tuple[str, ...] | None, fig_dir: Path, what: str) -> list[Path]:
    """Copy a stage's figures (only ``stems``' if given) into ``fig_dir``: in the drawing stage's
    order (by name, a trailing number as a number), each PNG before its PDF."""
    found = sorted((p for p in Path(folder).glob("*") if p.suffix in (".png", ".pdf")
                    and (stems is None or p.stem in stems)), key=_figure_order) if Path(folder).is_dir() else []
    if not found:
        raise UserError(f"{folder}: no figures ({what})")
    out = []
    fig_dir.mkdir(parents=True, exist_ok=True)
    for src in found:
        dst = fig_dir / src.name
        with atomic_path(dst, "wb") as fh, open(src, "rb") as fin:
            shutil.copyfileobj(fin, fh)
        out.append(dst)
    return out
