"""Arguments every sub-command shares, and the one composition of parameters from their sources."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipeline.errors import UserError
from pipeline.model.params import Params, params_from_dict, parse_sets, read_yaml, with_values


PACKAGED_DEFAULTS = Path(__file__).resolve().parents[1] / "defaults.yaml"   # pipeline/defaults.yaml
"""The defaults that ship inside the package: the file the project's ``params.yaml`` starts from."""


def default_params_file() -> Path:
    """``params.yaml`` in the working folder if there is one, else the package's defaults."""
    here = Path("params.yaml")
    return here if here.is_file() else PACKAGED_DEFAULTS


def add_progress_arg(parser: argparse.ArgumentParser, what: str = "progress bar") -> None:
    """``--no-progress``: no progress display (it is off anyway when stderr is not a terminal)."""
    parser.add_argument("--no-progress", action="store_true",
                        help=f"no {what} (off anyway when stderr is not a terminal, as in a log)")


def bar_disable(args: argparse.Namespace) -> bool | None:
    """tqdm's ``disable`` for a command's bars: True with ``--no-progress``, else None (shown only
    on a terminal: nothing, ANSI codes included, goes into a redirected log)."""
    return True if getattr(args, "no_progress", False) else None


def positive_float(text: str) -> float:
    """An argparse type: a finite number above 0."""
    import math

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a positive number")
    return value


def positive_int(text: str) -> int:
    """An argparse type: a whole number of at least 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: must be at least 1")
    return value


def add_port_arg(parser: argparse.ArgumentParser) -> None:
    """``--port``: where the rig is (every command that talks to one)."""
    parser.add_argument("--port", help="serial port, socket:// URL, or sim for the virtual rig (default rig.port)")


def add_identified_args(parser: argparse.ArgumentParser, use: str = "") -> None:
    """``--friction`` and ``--motor``: the fits' JSON composed into the parameters (third in the
    precedence, :func:`compose_params`); ``use`` says what this command does with them."""
    tail = f": {use}" if use else ""
    parser.add_argument("--friction", type=Path, metavar="FILE.json",
                        help=f"identified friction (rwp fit friction's JSON){tail}")
    parser.add_argument("--motor", type=Path, metavar="FILE.json",
                        help=f"identified motor (rwp fit motor's JSON){tail}")


def add_params_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", default=None, type=Path, metavar="FILE",
                        help="parameters file (default: ./params.yaml, else the defaults shipped "
                             "in the package)")
    parser.add_argument("--overrides", dest="overrides_files", action="append", default=[], type=Path,
                        metavar="FILE",
                        help="a stage's output whose `overrides` mapping (dotted key: value) replaces "
                             "parameters, e.g. the tuned estimator noise (repeatable; over --friction/"
                             "--motor, under --set)")
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                        help="override a parameter, e.g. --set control.smc.eta=8 (repeatable; wins over every "
                             "other source)")


def file_overrides(path: Path, key: str = "overrides") -> dict[str, Any]:
    """The ``overrides`` mapping (dotted key: typed value) of a stage's YAML or JSON output."""
    data = read_yaml(path)
    over = data.get(key)
    if key == "overrides" and not isinstance(over, dict):
        over = data.get("values")        # an older `rwp tune` output: its tuned values only
    if not isinstance(over, dict) or not over:
        raise UserError(f"{path}: no `overrides` mapping of dotted parameter keys")
    return dict(over)


PRECEDENCE = ("package defaults", "params file", "identified (--friction, --motor)",
              "override files (--overrides, --gains)", "command-line options", "--set")
"""The order parameters are composed in, every command alike: each later source wins."""


@dataclass(frozen=True)
class Composed:
    """Parameters composed from their sources, and the record of which ones were applied."""

    params: Params
    provenance: dict[str, Any]
    identified: dict[str, Any] | None = None    # the identification's values, files and uncertainty


def compose_params(params_file: Path | str | None = None, friction: Path | None = None,
                   motor: Path | None = None, override_files: tuple | list = (),
                   sets: tuple | list = (), options: dict[str, Any] | None = None) -> Composed:
    """The parameters of one run: package defaults < ``params_file`` < identified values
    (``friction``, ``motor``: the fits' JSON) < ``override_files`` (their ``overrides``
    mapping, in order) < ``options`` (a command's own flags, dotted key -> value) < ``sets``
    (``--set key=value``, each value parsed once by YAML 1.2). Every value stays typed;
    each layer is checked by the schema and an error names the source and the key.
    The provenance lists the library versions (:func:`pipeline.atomic_files.library_versions`), the sources
    applied and every ``--set`` key with its value, and which earlier sources it won over.
    """
    path = Path(params_file) if params_file is not None else default_params_file()
    params = params_from_dict(read_yaml(path), str(path))
    applied: list[dict[str, Any]] = [{"source": "params file", "file": str(path)}]
    keys_from: dict[str, list[str]] = {}

    def layer(values: dict[str, Any], where: str, entry: dict[str, Any]) -> None:
        nonlocal params
        params = with_values(params, values, where)
        for k in values:
            keys_from.setdefault(str(k), []).append(where)
        applied.append({**entry, "keys": sorted(map(str, values))})

    identified = None
    if friction is not None or motor is not None:
        from pipeline.model.fit_overrides import identified_overrides, read_fit

        fr, mo = read_fit(friction), read_fit(motor)
        values = identified_overrides(params, fr, mo)
        files = {"friction": str(friction) if friction else None, "motor": str(motor) if motor else None}
        layer(values, " + ".join(f for f in files.values() if f), {"source": "identified", "files": files})
        identified = {"values": values, "files": files, "friction": fr, "motor": mo}
    for f in override_files:
        layer(file_overrides(Path(f)), str(f), {"source": "override file", "file": str(f)})
    if options:
        layer(dict(options), "command-line option", {"source": "command-line options"})
    set_values = parse_sets(list(sets))
    if set_values:
        layer(set_values, "--set", {"source": "--set"})
    from pipeline.atomic_files import library_versions

    provenance = {
        "libraries": library_versions(),
        "precedence": " < ".join(PRECEDENCE),
        "applied": applied,
        "set": {k: {"value": v, "won": True, "over": [w for w in keys_from.get(k, []) if w != "--set"]}
                for k, v in set_values.items()},
    }
    return Composed(params, provenance, identified)


def compose(args: argparse.Namespace, options: dict[str, Any] | None = None, *, identified: bool = True,
            override_files: list | None = None, extra_files: tuple | list = ()) -> Composed:
    """:func:`compose_params` from a sub-command's arguments (``--params``, ``--friction``,
    ``--motor``, ``--overrides``, ``--set``); ``identified=False`` leaves the fits out."""
    files = list(getattr(args, "overrides_files", []) if override_files is None else override_files)
    return compose_params(args.params or default_params_file(),
                          getattr(args, "friction", None) if identified else None,
                          getattr(args, "motor", None) if identified else None,
                          files + list(extra_files), getattr(args, "sets", []), options)


def load_raw(args: argparse.Namespace, extra: list[str] | None = None) -> dict[str, Any]:
    """The composed parameters as a plain mapping (every section, checked by the schema)."""
    return load(args, extra).to_file_dict()


def load(args: argparse.Namespace, extra: list[str] | None = None) -> Params:
    """:class:`Params` from ``--params``, ``--overrides`` and ``--set`` (and ``extra`` items before --set)."""
    return compose(args, parse_sets(list(extra or [])) or None, identified=False).params


# destinations every sub-command may take, checked before any work starts
OUTPUT_FILE_ARGS = ("out", "header")
OUTPUT_DIR_ARGS = ("out_dir", "figures", "processed_dir", "raw_dir", "out_root", "processed_root")
DIR_OUT_COMMANDS = ("report",)    # whose --out is a folder


def check_outputs(args: argparse.Namespace) -> None:
    """One-line :class:`UserError` for a destination that cannot be written (a folder given for
    a file, a file for a folder, a parent that is a file, no permission), before anything runs."""
    from pipeline.atomic_files import check_output, check_output_dir

    dirs = OUTPUT_DIR_ARGS + (("out",) if getattr(args, "command", None) in DIR_OUT_COMMANDS else ())
    for name in OUTPUT_FILE_ARGS + OUTPUT_DIR_ARGS + ("out",):
        value = getattr(args, name, None)
        if not isinstance(value, (str, Path)):
            continue
        if name in dirs:
            check_output_dir(value)
        else:
            check_output(value)
