"""Every dvc.yaml stage lists the code it runs, so an edit to that code reruns the stage.

The modules a stage runs are derived, not listed: its command's entry module
(the ``rwp`` sub-command's module, or a ``python`` script's ``pipeline``
imports), everything those import, directly or through others, at module
level or inside functions (grimp reads every import statement), and the
packages' ``__init__`` modules that importing them executes.
"""

from __future__ import annotations

import ast
import re
import shlex
from pathlib import Path

import grimp
import pytest

from pipeline import cli, yamlio
from tests.paths import ROOT

STAGES = yamlio.load((ROOT / "dvc.yaml").read_text())["stages"]


def _graph():
    return grimp.build_graph("pipeline", cache_dir=None, exclude_type_checking_imports=True)


GRAPH = _graph()


def _script_imports(path: Path, files: set[str]) -> set[str]:
    """The ``pipeline`` modules a script imports, following the scripts beside it that it imports."""
    files.add(path.relative_to(ROOT).as_posix())
    mods = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            mods |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            mods.add(node.module)
            mods |= {f"{node.module}.{a.name}" for a in node.names}
    for m in mods:
        sibling = path.with_name(f"{m}.py")
        if sibling.is_file() and sibling.relative_to(ROOT).as_posix() not in files:
            mods = mods | _script_imports(sibling, files)
    return {m for m in mods if m in GRAPH.modules}


def entry_points(cmd: str) -> tuple[set[str], set[str]]:
    """(pipeline modules, other files) a stage command starts from."""
    modules, files = set(), set()
    for part in re.split(r"&&|;", re.sub(r"\$\{[^}]*\}", "X", cmd)):
        argv = shlex.split(part)
        if not argv:
            continue
        if argv[0] == "rwp" and argv[1] == "batch":     # each quoted command line runs as `rwp LINE`
            modules |= {"pipeline.cli", cli.COMMANDS["batch"][0]} | {cli.COMMANDS[shlex.split(line)[0]][0]
                                           for line in argv[2:] if not line.startswith("-")}
        elif argv[0] == "rwp":
            modules |= {"pipeline.cli", cli.COMMANDS[argv[1]][0]}
        elif argv[0] in ("python", "python3") and argv[1].endswith(".py"):
            modules |= _script_imports(ROOT / argv[1], files)
    return modules, files


def closure(modules: set[str]) -> set[str]:
    """``modules``, all they import, and every package ``__init__`` on the way, to a fixed point."""
    todo, seen = set(modules), set()
    while todo:
        m = todo.pop()
        if m in seen:
            continue
        seen.add(m)
        todo |= GRAPH.find_modules_directly_imported_by(m)
        parts = m.split(".")
        todo |= {".".join(parts[:i]) for i in range(1, len(parts))}
    return seen


def module_file(module: str) -> str:
    rel = Path(*module.split("."))
    return (rel / "__init__.py").as_posix() if (ROOT / rel).is_dir() else rel.with_suffix(".py").as_posix()


def uncovered(stage: dict) -> list[str]:
    cmd = stage["cmd"] if isinstance(stage["cmd"], str) else " && ".join(stage["cmd"])
    modules, files = entry_points(cmd)
    deps = [str(d).rstrip("/") for d in stage.get("deps", [])]
    needed = files | {module_file(m) for m in closure(modules)}
    return sorted(f for f in needed if not any(f == d or f.startswith(d + "/") for d in deps))


def test_the_derivation_sees_imports_inside_functions_and_package_inits():
    # pipeline.cli imports pipeline.errors at module level; the package __init__ runs on any import
    found = {module_file(m) for m in closure({"pipeline.cli"})}
    assert {"pipeline/cli.py", "pipeline/errors.py", "pipeline/__init__.py", "pipeline/_jitcache.py"} <= found
    sim = {module_file(m) for m in closure({"pipeline.stages.simulate"})}
    assert "pipeline/stages/fit_provenance.py" in sim      # imported inside a function of stages/simulate.py


@pytest.mark.parametrize("name", sorted(STAGES))
def test_stage_deps_cover_every_pipeline_module_its_command_runs(name):
    missing = uncovered(STAGES[name])
    assert not missing, (f"dvc.yaml stage {name}: add to deps: {', '.join(missing)}"
                         " (python -m tests.system.test_stage_deps rewrites them)")


def derived_deps(stage: dict) -> list[str]:
    """The ``pipeline/`` deps a stage needs: a package's folder when it runs all of it, else files."""
    cmd = stage["cmd"] if isinstance(stage["cmd"], str) else " && ".join(stage["cmd"])
    modules, _ = entry_points(cmd)
    needed = {module_file(m) for m in closure(modules)}
    out = set()
    for f in needed:
        folder = Path(f).parent
        while folder != Path("pipeline") and all(
                p.relative_to(ROOT).as_posix() in needed for p in (ROOT / folder).rglob("*.py")):
            f, folder = folder.as_posix(), folder.parent
        out.add(f)
    return sorted(out)


def test_stage_deps_list_no_code_the_stage_does_not_run():
    """An edit to code a stage does not import must not rerun it.

    ``python -m tests.system.test_stage_deps`` rewrites every stage's ``pipeline/`` deps from the graph.
    """
    for stage_name, stage in STAGES.items():
        listed = {str(d).rstrip("/") for d in stage.get("deps", []) if str(d).startswith("pipeline/")}
        extra = listed - set(derived_deps(stage))
        assert not extra, (f"dvc.yaml stage {stage_name}: deps it does not run: {', '.join(sorted(extra))}"
                           " (python -m tests.system.test_stage_deps rewrites them)")


def write_derived_deps(path: Path = ROOT / "dvc.yaml") -> None:
    """Rewrite each stage's ``pipeline/`` deps in ``dvc.yaml`` to the derived ones, other lines kept."""
    lines, out, stage = path.read_text().split("\n"), [], None
    i = 0
    while i < len(lines):
        line = lines[i]
        m = re.match(r"^  ([A-Za-z0-9_]+):\s*(#.*)?$", line)
        if m:
            stage = m.group(1)
        out.append(line)
        if stage in STAGES and re.match(r"^\s+deps:\s*$", line):
            i += 1
            indent = None
            while i < len(lines) and re.match(r"^\s+- ", lines[i]):
                indent = indent or re.match(r"^(\s+)- ", lines[i]).group(1)
                if not lines[i].strip()[2:].startswith("pipeline/"):
                    out.append(lines[i])
                i += 1
            out += [f"{indent}- {d}" for d in derived_deps(STAGES[stage])]
            continue
        i += 1
    path.write_text("\n".join(out))


if __name__ == "__main__":
    write_derived_deps()
    print("dvc.yaml: pipeline deps rewritten from the import graph")
