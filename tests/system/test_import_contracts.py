"""The import contracts of pyproject.toml ``[tool.importlinter]`` hold, and they cover every package.

The packages form layers that import downwards only (the contract is
exhaustive: a new package must be given its layer); the report, second from the
top, reads files only: it imports no package that computes, and nothing but the
command line (by name) reaches it. ``lint-imports`` reads every import
statement, those inside functions included.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import grimp

from tests.paths import ROOT

# what the report may import from the pipeline besides itself: the bottom layer
REPORT_MAY_IMPORT = {"pipeline.errors", "pipeline.atomic_files", "pipeline.precision", "pipeline.yamlio", "pipeline.plotstyle", "pipeline.recording"}
ABOVE_REPORT = {"pipeline.cli", "pipeline.__main__"}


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
    """A new package (or module) must be placed in the contracts, not slip past them."""
    contracts = _contracts()
    layers = next(c for c in contracts.values() if c["type"] == "layers")
    assert layers.get("exhaustive") is True and layers["containers"] == ["pipeline"]
    report_out = next(c for c in contracts.values() if c.get("source_modules") == ["pipeline.report"])
    others = _top_level_modules() - {"pipeline.report"} - ABOVE_REPORT
    assert others - REPORT_MAY_IMPORT == set(report_out["forbidden_modules"])


def test_an_upward_import_breaks_the_layers(tmp_path):
    """The layers contract fails on a module of a lower layer importing a higher one."""
    import shutil

    shutil.copytree(ROOT / "pipeline", tmp_path / "pipeline", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    (tmp_path / "pipeline" / "model" / "upward.py").write_text("from pipeline.sim import runner\n")
    exe = Path(sys.executable).with_name("lint-imports")
    r = subprocess.run([str(exe), "--config", str(tmp_path / "pyproject.toml"), "--no-cache"], cwd=tmp_path,
                       capture_output=True, text=True, env={"PYTHONPATH": str(tmp_path), "PATH": ""})
    assert r.returncode != 0 and "layers import downwards only BROKEN" in r.stdout, r.stdout[-2000:]
    assert "pipeline.model.upward -> pipeline.sim.runner" in r.stdout
