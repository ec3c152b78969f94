"""Splitting the wheel demand ``u = c1 add_d + c2 bdd_d`` between the wheels (docs/model.md section 6).

``(c1, c2) = (J1, J2)`` in the lagrange model, ``(I^O_zw1, I^O_zw2)`` in the
paper's reading. Single-wheel allocations leave the idle motor unpowered.
"""

from __future__ import annotations

from pipeline._jitcache import kernel
from pipeline.model.params import ALLOCATIONS

EQUAL_TORQUE, EQUAL_ACCEL, WEIGHTED, WHEEL1, WHEEL2 = range(5)
CODES = {name: i for i, name in enumerate(ALLOCATIONS)}


@kernel
def allocate(u: float, c1: float, c2: float, mode: int, w: float) -> tuple[float, float, float, float]:
    """Desired wheel accelerations and which motors are driven.

    Returns ``(add_d, bdd_d, driven1, driven2)``; ``c1 add_d + c2 bdd_d == u``.
    """
    if mode == EQUAL_TORQUE:
        return 0.5 * u / c1, 0.5 * u / c2, 1.0, 1.0
    if mode == EQUAL_ACCEL:
        a = u / (c1 + c2)
        return a, a, 1.0, 1.0
    if mode == WEIGHTED:
        return w * u / c1, (1.0 - w) * u / c2, 1.0, 1.0
    if mode == WHEEL1:
        return u / c1, 0.0, 1.0, 0.0
    return 0.0, u / c2, 0.0, 1.0
