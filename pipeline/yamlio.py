"""Reading YAML (and JSON, a subset of it) with numbers as YAML 1.2 and JSON write them.

PyYAML implements YAML 1.1, for which a float needs a dot: ``1e-08`` and
``1e-6`` (how JSON, Python's ``repr`` and YAML 1.2 write small numbers) are
read back as *strings*, so a tuned value written to a JSON file, or typed as
``--set plant.m2=1e-6``, would be refused as "not a number". The loader here
is PyYAML's safe loader with the YAML 1.2 core schema's float forms added
(exponent without a dot, unsigned exponent, signed ``.5``); everything else
(ints, booleans, null, strings) resolves as before. Every place the project
reads YAML or a JSON file through YAML uses :func:`load`.

YAML read from a file is data and may be hostile: :func:`load` refuses, before
building anything, a text above :data:`MAX_BYTES`, nesting deeper than
:data:`MAX_DEPTH` and a document of more than :data:`MAX_NODES` nodes once its
aliases are expanded (a "billion laughs" of nested aliases is a few hundred
bytes that expand to billions of nodes for whatever walks the result).
"""

from __future__ import annotations

import re
from typing import IO, Any

import yaml

from pipeline.errors import UserError

_BASE = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

FLOAT_12 = re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+
                          |[-+]?\.[0-9][0-9_]*)$""", re.X)
"""The YAML 1.2 core-schema floats YAML 1.1 misses (the others it already resolves)."""


class Loader(_BASE):  # type: ignore[misc, valid-type]
    """PyYAML's safe loader, resolving YAML 1.2 / JSON floats such as ``1e-08``."""


# a copy, so that PyYAML's own SafeLoader keeps its resolvers
Loader.yaml_implicit_resolvers = {k: list(v) for k, v in _BASE.yaml_implicit_resolvers.items()}
Loader.add_implicit_resolver("tag:yaml.org,2002:float", FLOAT_12, list("-+0123456789."))


MAX_BYTES = 8 * 2 ** 20     # the largest YAML the project writes (a tune result) is about 10 kB
MAX_DEPTH = 64              # params.yaml nests 4 deep
MAX_NODES = 1_000_000       # scalars and collections, aliases expanded


def check_limits(text: str | bytes, where: str = "YAML input") -> None:
    """Refuse (:class:`UserError`) YAML too large, too deep, or whose aliases expand past :data:`MAX_NODES`.

    One pass over the parser's events (no document is built): every node counts once, an alias
    counts the nodes of what it names.
    """
    if len(text) > MAX_BYTES:
        raise UserError(f"{where}: {len(text) / 2 ** 20:.1f} MB of YAML, above the limit of "
                        f"{MAX_BYTES >> 20} MB; not a parameters or results file?")
    sizes: dict[str, int] = {}
    opened: list[tuple[int, str | None]] = []     # (node count when the collection opened, its anchor)
    nodes = 0
    for ev in yaml.parse(text, Loader=_BASE):
        if isinstance(ev, yaml.AliasEvent):
            nodes += sizes.get(ev.anchor, 1)
        elif isinstance(ev, yaml.ScalarEvent):
            nodes += 1
            if ev.anchor:
                sizes[ev.anchor] = 1
        elif isinstance(ev, yaml.CollectionStartEvent):
            opened.append((nodes, ev.anchor))
            nodes += 1
            if len(opened) > MAX_DEPTH:
                line = ev.start_mark.line + 1 if ev.start_mark else "?"
                raise UserError(f"{where} line {line}: nested more than {MAX_DEPTH} levels deep")
        elif isinstance(ev, yaml.CollectionEndEvent):
            start, anchor = opened.pop()
            if anchor:
                sizes[anchor] = nodes - start
        if nodes > MAX_NODES:
            raise UserError(f"{where}: more than {MAX_NODES:,} values once its aliases (*name) are expanded "
                            f"(nested aliases, a \"billion laughs\"?); write the values out")


def load(stream: str | bytes | IO[Any], where: str = "YAML input") -> Any:
    """Parse one YAML document (``yaml.safe_load`` with YAML 1.2 floats), within :func:`check_limits`.

    ``where`` names the input (a file, ``--set key``) in the refusal.
    """
    text = stream if isinstance(stream, (str, bytes)) else stream.read()
    check_limits(text, str(where))
    return yaml.load(text, Loader=Loader)  # noqa: S506 - a safe loader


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
    Raises ``ValueError`` for a key whose parent is not a block mapping (and :func:`check_limits`'
    :class:`UserError` for a text no parameters file is).
    """
    check_limits(text, "the YAML to edit")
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
