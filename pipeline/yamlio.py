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
