"""DC motor and wheel with the rod clamped: the motor step test (docs/model.md section 4).

With the rod held still, wheel speed ``w`` (relative to the rod) obeys

    J w' = (Kt/Ra) (V - Kv w) - b w

a first-order lag ``w(s)/V(s) = K / (tau s + 1)`` with

    K = (Kt/Ra) / (Kt Kv/Ra + b),    tau = J / (Kt Kv/Ra + b).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray


def first_order_constants(J: float, Kt: float, Kv: float, Ra: float, b: float = 0.0) -> tuple[float, float]:
    """``(K, tau)`` of the clamped-rod wheel: ``K`` [rad/(V s)], ``tau`` [s]."""
    damping = Kt * Kv / Ra + b
    return (Kt / Ra) / damping, J / damping


def kv_from_no_load(no_load_rpm: float, v_rated: float) -> float:
    """Back-EMF constant from the rated no-load speed: ``Kv = V / w0`` [V s/rad]."""
    return v_rated / (no_load_rpm * 2 * math.pi / 60)


def step_response(t: ArrayLike, volts: float, K: float, tau: float, dead_time: float = 0.0,
                  t_step: float = 0.0, w0: float = 0.0) -> NDArray[np.float64]:
    """Wheel speed [rad/s] after a voltage step of ``volts`` at ``t_step`` plus ``dead_time``.

    ``w0`` is the speed before the step (the response relaxes from it toward ``K volts``).
    """
    t = np.asarray(t, dtype=float)
    s = np.clip(t - t_step - dead_time, 0.0, None)
    w: NDArray[np.float64] = w0 + (K * volts - w0) * (1.0 - np.exp(-s / tau)) * (t >= t_step + dead_time)
    return w


def wheel_accel(w: float, volts: float, J: float, Kt: float, Kv: float, Ra: float, b: float = 0.0) -> float:
    """``w'`` of the clamped-rod wheel [rad/s^2]; ``volts = nan`` means open circuit."""
    drive = 0.0 if math.isnan(volts) else (Kt / Ra) * (volts - Kv * w)
    return (drive - b * w) / J
