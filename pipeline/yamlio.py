"""Reading YAML (and JSON, a subset of it) with numbers as YAML 1.2 and JSON write them.

PyYAML implements YAML 1.1, for which a float needs a dot: ``1e-08`` and
``1e-6`` (how JSON, Python's ``repr`` and YAML 1.2 write small numbers) are
read back as *strings*, so a tuned value written to a JSON file, or typed as
``--set plant.m2=1e-6``, would be refused as "not a number". The loader here
is PyYAML's safe loader with the YAML 1.2 core schema's float forms added
(exponent without a dot, unsigned exponent, signed ``.5``); everything else
(ints, booleans, null, strings) resolves as before. Every place the project
reads YAML or a JSON file through YAML uses :func:`load`.
"""

from __future__ import annotations

import re
from typing import IO, Any

import yaml

_BASE = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

FLOAT_12 = re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+
                          |[-+]?\.[0-9][0-9_]*)$""", re.X)
"""The YAML 1.2 core-schema floats YAML 1.1 misses (the others it already resolves)."""


class Loader(_BASE):  # type: ignore[misc, valid-type]
    """PyYAML's safe loader, resolving YAML 1.2 / JSON floats such as ``1e-08``."""


# a copy, so that PyYAML's own SafeLoader keeps its resolvers
Loader.yaml_implicit_resolvers = {k: list(v) for k, v in _BASE.yaml_implicit_resolvers.items()}
Loader.add_implicit_resolver("tag:yaml.org,2002:float", FLOAT_12, list("-+0123456789."))


def load(stream: str | bytes | IO[Any]) -> Any:
    """Parse one YAML document (``yaml.safe_load`` with YAML 1.2 floats)."""
    return yaml.load(stream, Loader=Loader)  # noqa: S506 - a safe loader


def scalar_text(value: Any) -> str:
    """``value`` as a YAML scalar that :func:`load` reads back equal (bool, int, float, str)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        text = repr(value)
        if load(text) != value:
            raise ValueError(f"{value!r} does not survive YAML")
        return text
    if isinstance(value, str):
        if value and load(value) == value and not re.search(r"[#:{}\[\],&*!|>'\"%@`]|^\s|\s$", value):
            return value
        import json

        return json.dumps(value)      # a double-quoted YAML scalar
    raise TypeError(f"{type(value).__name__} is not a YAML scalar here")


def set_values(text: str, values: dict[str, Any]) -> str:
    """The YAML document ``text`` with the dotted keys of ``values`` set, comments and layout kept.

    An existing scalar is replaced where it stands (the rest of its line, a comment, stays);
    a missing key is added at the end of its block mapping (its missing parents with it).
    Raises ``ValueError`` for a key whose parent is not a block mapping.
    """
    for dotted, value in values.items():
        text = _set_one(text, dotted.split("."), scalar_text(value))
    return text


def _set_one(text: str, path: list[str], scalar: str) -> str:
    root = yaml.compose(text, Loader=Loader) if text.strip() else None
    node, depth = root, 0
    while depth < len(path):
        if not isinstance(node, yaml.MappingNode):
            break
        child = next((v for k, v in node.value if isinstance(k, yaml.ScalarNode) and k.value == path[depth]), None)
        if child is None:
            break
        node, depth = child, depth + 1
    if depth == len(path):
        if not isinstance(node, yaml.ScalarNode):
            raise ValueError(f"{'.'.join(path)}: a section, not a value")
        start, end = node.start_mark.index, node.end_mark.index
        rest = text[end:]
        gap = len(rest) - len(rest.lstrip(" "))
        if gap and rest[gap:gap + 1] == "#":        # keep the line's comment in its column
            rest = " " * max(1, gap - (len(scalar) - (end - start))) + rest[gap:]
        return text[:start] + scalar + rest
    # add path[depth:] under ``node`` (a block mapping, or the document when it is empty)
    if node is not None and not (isinstance(node, yaml.MappingNode) and not node.flow_style):
        raise ValueError(f"{'.'.join(path[:depth]) or 'the document'}: not a block mapping to add "
                         f"{'.'.join(path[depth:])} to")
    if node is None or not node.value:
        indent = 0 if depth == 0 else _indent_of(text, node) + 2
        at = len(text) if node is None else node.end_mark.index
    else:
        indent = node.value[0][0].start_mark.column
        at = _line_end(text, node.value[-1][1].end_mark.index)
    lines = [" " * (indent + 2 * i) + f"{key}:" for i, key in enumerate(path[depth:])]
    lines[-1] += f" {scalar}"
    block = "\n".join(lines) + "\n"
    head = text[:at]
    if head and not head.endswith("\n"):
        head += "\n"
    return head + block + text[at:]


def _line_end(text: str, index: int) -> int:
    """The index after the end of the line that holds ``index - 1`` (its comment included)."""
    end = text.find("\n", max(index - 1, 0))
    return len(text) if end < 0 else end + 1


def _indent_of(text: str, node: Any) -> int:
    line = text.rfind("\n", 0, node.start_mark.index) + 1
    return len(text[line:]) - len(text[line:].lstrip(" "))
