"""The import contracts of pyproject.toml ``[tool.importlinter]`` hold, and they cover every package.

The report reads files only: it imports no package that computes (model,
control, estimate, identify, sim, tune, rig, nor the command-line helpers that
build parameters), and no pipeline module imports the report. ``lint-imports``
reads every import statement, those inside functions included.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import grimp

from tests.conftest import ROOT

# what the report may import from the pipeline besides itself: the bottom layer
REPORT_MAY_IMPORT = {"pipeline.errors", "pipeline.io", "pipeline.yamlio", "pipeline.plotstyle"}


def _contracts() -> dict[str, dict]:
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    return {c["name"]: c for c in conf["contracts"]}


def _top_level_modules() -> set[str]:
    graph = grimp.build_graph("pipeline", cache_dir=None)
    return set(graph.find_children("pipeline"))


def test_the_import_contracts_are_kept():
    exe = Path(sys.executable).with_name("lint-imports")
    r = subprocess.run([str(exe), "--config", str(ROOT / "pyproject.toml"), "--no-cache"], cwd=ROOT,
                       capture_output=True, text=True)
    broken = re.findall(r"^(.+?) BROKEN$", r.stdout, flags=re.M)
    assert r.returncode == 0 and not broken, (
        f"import contracts broken: {', '.join(broken) or '(see output)'}\n{r.stdout[-3000:]}{r.stderr[-1000:]}")


def test_the_contracts_name_every_package_but_the_bottom_layer():
    """A new package (vrig, stages, ...) must be placed in the contracts, not slip past them."""
    contracts = _contracts()
    report_out = next(c for c in contracts.values() if c["source_modules"] == ["pipeline.report"])
    into_report = next(c for c in contracts.values() if c["forbidden_modules"] == ["pipeline.report"])
    others = _top_level_modules() - {"pipeline.report"}
    assert others - REPORT_MAY_IMPORT == set(report_out["forbidden_modules"])
    assert others == set(into_report["source_modules"])
