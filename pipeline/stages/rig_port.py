"""Open the rig's port for a command: a device or URL as it is, ``sim`` behind a virtual bench.

Every command that talks to a rig (``rwp capture``, ``rwp trial``, ``rwp rig calibrate|check``)
opens it here, with the typed parameters the bench is built from.
"""

from __future__ import annotations

import functools
from contextlib import contextmanager
from typing import Any, Iterator

from pipeline.model.params import Params


@contextmanager
def open_rig(port: str, params: Params | None = None, *, speed: float = 1.0,
             seed: int | None = None, timeout_s: float = 0.05,
             design: Params | None = None,
             engine: str | None = None, transport: str = "socket") -> Iterator[tuple[Any, dict[str, Any], Any]]:
    """Open ``port``; ``sim`` starts a virtual bench first. Yields ``(serial, source, server)``.

    The host side only opens ports (:func:`pipeline.rig.capture.open_port`: a device or a
    pyserial URL); this command layer decides whether there is a bench to start
    (:func:`pipeline.vrig.serve.start_bench` from ``params``, default the package's;
    ``engine``, default ``rig.engine``; ``design``, the design model the bench's firmware
    runs a trial with;
    ``transport``, ``socket`` on any OS or ``pty`` on POSIX, the same bytes either way). The
    bench ends when the block ends. ``server`` is None for a real port.
    """
    from pipeline.rig.capture import open_port

    if port != "sim":
        with open_port(port, timeout_s=timeout_s) as ser:
            yield ser, {"kind": "hardware", "port": port}, None
        return
    from pipeline.vrig.serve import start_bench

    with start_bench(Params() if params is None else params, engine=engine, speed=speed, seed=seed, design=design,
                     transport=transport) as server:
        with open_port(server.path, timeout_s=timeout_s, name=port) as ser:
            yield ser, server.source, server


def rig_watch(server: Any, speed: float) -> dict[str, Any]:
    """The capture's pace (rig seconds per wall second) and, on the virtual rig, its engine's health.

    A real rig runs in real time; a virtual one at ``speed`` (0: as fast as the host reads). The
    bench's server records the error that stopped its engine (a simavr that died, a Python
    exception): the capture ends on it at once instead of waiting for silence.
    """
    if server is None:
        return {"pace": 1.0}
    # getattr itself, not a lambda of this layer: nothing of it runs inside the capture's loop
    return {"pace": speed, "rig_error": functools.partial(getattr, server, "error")}
