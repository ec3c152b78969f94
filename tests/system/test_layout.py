"""The tests mirror the package: a folder per subpackage, a file per module, every module imported.

The rule (docs/architecture.md, "Tests"): the tests of ``pipeline/<package>/<module>.py`` are in
``tests/<package>/test_<module>.py`` (or ``test_<module>_<aspect>.py`` when one module has several
suites), those of a top-level module ``pipeline/<module>.py`` in ``tests/test_<module>.py``;
the suites that cut across the package (the CLI, the bad-input battery, lint, types, import
contracts, notebooks, benchmarks, end to end) in ``tests/system/``. Every folder is a package,
so two test files of one basename cannot clash. Read statically (``ast``): nothing is imported.
"""

from __future__ import annotations

import ast
from pathlib import Path

from tests.paths import ROOT

PACKAGE = ROOT / "pipeline"
TESTS = ROOT / "tests"
CROSS_CUTTING = "system"


def package_modules(package: Path = PACKAGE) -> set[str]:
    """Every module of the package, dotted (``pipeline.rig.capture``; a package by its ``__init__``)."""
    mods = set()
    for path in package.rglob("*.py"):
        parts = path.relative_to(package.parent).with_suffix("").parts
        mods.add(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return mods


def imported_modules(source: str, known: set[str]) -> set[str]:
    """The modules of ``known`` that ``source`` imports (at any depth, ``importorskip`` included).

    ``from a.b import c`` imports ``a.b`` and, when ``a.b.c`` is a module, that too; each
    import also imports the packages above it.
    """
    names: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", None))
              in ("importorskip", "import_module", "run_module") and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            names.add(node.args[0].value)
    found = set()
    for name in names:
        parts = name.split(".")
        found.update(".".join(parts[:i]) for i in range(1, len(parts) + 1))
    return found & known


def test_the_module_list_and_the_import_reader_see_what_they_should():
    mods = package_modules()
    assert {"pipeline", "pipeline.rig", "pipeline.rig.capture", "pipeline.__main__"} <= mods
    src = ("import pipeline.sim.core\nfrom pipeline.rig import capture, Request\n"
           "x = pytest.importorskip('pipeline.identify.friction')\nfrom pipelinex import y\n")
    assert imported_modules(src, mods) == {"pipeline", "pipeline.sim", "pipeline.sim.core", "pipeline.rig",
                                           "pipeline.rig.capture", "pipeline.identify",
                                           "pipeline.identify.friction"}


def test_every_module_of_the_package_is_imported_by_a_test():
    known = package_modules()
    seen: set[str] = set()
    for path in TESTS.rglob("*.py"):
        seen |= imported_modules(path.read_text(), known)
    missing = sorted(known - seen)
    assert not missing, f"modules no test imports: {', '.join(missing)}"


def test_every_test_file_is_named_for_a_module_of_its_folder():
    """``tests/<package>/test_<module>[_<aspect>].py`` names a module of ``pipeline/<package>``."""
    misplaced = []
    for path in sorted(TESTS.rglob("test_*.py")):
        folder = path.parent.relative_to(TESTS)
        if folder.parts[:1] == (CROSS_CUTTING,):
            continue
        stems = {p.stem.strip("_") for p in (PACKAGE / folder).glob("*.py") if p.stem != "__init__"}
        name = path.stem.removeprefix("test_")
        if not any(name == s or name.startswith(s + "_") for s in stems):
            misplaced.append(path.relative_to(ROOT).as_posix())
    assert not misplaced, f"test files named for no module of their folder: {', '.join(misplaced)}"


def test_every_test_folder_is_a_package_and_mirrors_one():
    for folder in sorted({p.parent for p in TESTS.rglob("*.py")}):
        rel = folder.relative_to(TESTS)
        assert (folder / "__init__.py").is_file(), f"{folder.relative_to(ROOT)} has no __init__.py"
        assert rel.parts[:1] == (CROSS_CUTTING,) or (PACKAGE / rel / "__init__.py").is_file(), (
            f"{folder.relative_to(ROOT)} mirrors no package of pipeline/")
