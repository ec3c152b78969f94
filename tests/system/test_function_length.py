"""No function of the package runs over 80 lines without saying why.

A body of more than ``LIMIT`` lines (its docstring not counted) computes and presents, or does
several things in turn, unless it is a compiled inner loop that splitting would slow: such a
function says so in its docstring, under ``Notes``, in a paragraph starting "Kept as one function".
"""

from __future__ import annotations

import ast
from pathlib import Path

from tests.paths import ROOT

PACKAGE = ROOT / "pipeline"
LIMIT = 80
REASON = "Kept as one function"


def _body_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    n = (node.end_lineno or node.lineno) - node.lineno + 1
    doc = node.body[0]
    if isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant) and isinstance(doc.value.value, str):
        n -= (doc.end_lineno or doc.lineno) - doc.lineno + 1
    return n


def long_functions(root: Path) -> list[str]:
    """``file:line name (n lines)`` of every function over the limit whose docstring gives no reason."""
    out = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = _body_lines(node)
                if n > LIMIT and REASON not in (ast.get_docstring(node) or ""):
                    out.append(f"{path.relative_to(root.parent)}:{node.lineno} {node.name} ({n} lines)")
    return out


def test_no_function_runs_over_the_limit_without_a_reason():
    assert long_functions(PACKAGE) == []


def test_the_check_finds_a_long_function_and_accepts_its_reason(tmp_path):
    body = "".join(f"    x{i} = {i}\n" for i in range(LIMIT + 1))
    (tmp_path / "long.py").write_text(f"def f():\n    \"\"\"Long.\"\"\"\n{body}")
    (tmp_path / "kept.py").write_text(f"def g():\n    \"\"\"Long.\n\n    {REASON}: a loop.\n    \"\"\"\n{body}")
    (tmp_path / "short.py").write_text("def h():\n    \"\"\"Short.\"\"\"\n" + "".join(f"    y{i} = {i}\n" for i in range(LIMIT - 1)))
    found = long_functions(tmp_path)
    assert len(found) == 1 and " f (" in found[0]
    assert found[0].endswith(f"({LIMIT + 2} lines)")      # its def line and its 81 statements
