"""Start a virtual bench: the Python firmware model or the compiled firmware, on a socket or a pty.

:func:`start_bench` is what a command calls for ``--port sim``: it builds the
bench from the typed parameters (truth, operator, seed, tachometer from
``virtual_rig``), starts its server on a transport (:mod:`pipeline.vrig.transport`:
a loopback TCP socket by default, on any OS; a pseudo-terminal on POSIX) and
returns it; the host then opens ``server.path`` (``socket://127.0.0.1:PORT``, or
``/dev/pts/N``) like any serial port (:func:`pipeline.rig.capture.open_port`) and
records ``server.source`` as the capture's provenance.

Both engines run a trial with the same design model, or the firmware engine
refuses: the compiled firmware has its design model (friction, motor, plant,
calibration) built in from ``params.yaml`` (``firmware/rwp/generated_params.h``);
only the law's gains, allocation, weight and estimator settings travel in the
TRIAL frame (``firmware/PROTOCOL.md``). A design model that differs in anything
else (an identified friction or motor, an override file's plant values) would
be silently ignored, so :func:`firmware_ignores` names it and
:func:`start_bench` stops.
"""

from __future__ import annotations

from typing import Any, Mapping

from pipeline.errors import UserError
from pipeline.model.params import ENGINES, Params
from pipeline.vrig.transport import DEFAULT_TRANSPORT

# Design-model keys the host sends in every TRIAL (PROTOCOL.md): the firmware follows them
# whatever it was built with. Prefixes of dotted keys. The LQR's weights travel as the gain the
# host designs from them.
SENT_IN_TRIAL = ("control.pd.", "control.smc.", "control.pid.", "control.lqr.", "control.allocation",
                 "control.weight", "control.estimator", "control.thdd", "control.rest.enabled",
                 "control.fd_cutoff_hz", "estimate.")


def _leaves(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_leaves(value, name + "."))
        else:
            out[name] = value
    return out


def firmware_ignores(params: Params, design: Params | None) -> list[str]:
    """The design-model keys in which ``design`` differs from ``params`` and that no TRIAL carries.

    ``params`` is what the firmware was built from (params.yaml and ``--set``);
    ``design`` what the trial is meant to run with. Empty: the compiled
    firmware runs the same design model as the Python one would.
    """
    if design is None:
        return []
    built, wanted = _leaves(params.to_file_dict()), _leaves(design.to_file_dict())
    return sorted(k for k in set(built) | set(wanted)
                  if built.get(k) != wanted.get(k) and not k.startswith(SENT_IN_TRIAL)
                  and not k.startswith(("rig.", "virtual_rig.")))


def start_bench(params: Params, *, engine: str | None = None, speed: float = 1.0,
                seed: int | None = None, design: Params | None = None,
                elf: Any = None, transport: Any = DEFAULT_TRANSPORT) -> Any:
    """Build and start the virtual bench for ``params``; returns the started server.

    ``engine``: ``python`` (the firmware model of :mod:`pipeline.vrig.python_firmware`)
    or ``firmware`` (``firmware/build/rwp.elf`` in simavr); default ``rig.engine``.
    ``design``: the design model the bench's firmware runs a trial with (default
    ``params``); the firmware engine refuses one it would ignore (:func:`firmware_ignores`).
    ``transport``: ``socket`` (default) or ``pty``, or a transport object (a fixed TCP port).
    The server has ``path`` (open it as a serial port), ``source`` (provenance) and
    ``rig_id``; the caller closes it (or uses it as a context manager).
    """
    engine = engine or params.rig.engine
    if engine not in ENGINES:
        raise UserError(f"--engine {engine!r}: must be one of {', '.join(ENGINES)}")
    if engine == "firmware":
        ignored = firmware_ignores(params, design)
        if ignored:
            shown = ", ".join(ignored[:6]) + (f" and {len(ignored) - 6} more" if len(ignored) > 6 else "")
            raise UserError(f"rig.engine=firmware runs the design model compiled into firmware/build/rwp.elf "
                            f"(generated from params.yaml); {shown} of this trial's design model would be "
                            f"ignored: put them in params.yaml and rebuild (make -C firmware sim), "
                            f"or use rig.engine=python")
        from pipeline.vrig.simavr_firmware import serve_firmware

        return serve_firmware(params, speed=speed, seed=seed, elf=elf, transport=transport)
    from pipeline.vrig.bench import serve_python

    return serve_python(params, speed=speed, seed=seed, design=design, transport=transport)
