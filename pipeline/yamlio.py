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
