"""Discrete state-space models of the rod's angle for the estimators (docs/model.md sections 5, 7).

Two models share the state layout ``x = (theta, thd, a)`` [rad, rad/s, rad/s^2]
and the transition of a constant acceleration over one sample period ``T``::

    F = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]]

- ``kinematic``: ``a`` is the rod's acceleration ``thdd``, driven by white jerk
  of power spectral density ``jerk_psd`` [rad^2/s^5]; no input (``B = 0``).
- ``model``: the known input ``w`` (the acceleration that gravity and the
  commanded reaction torques give, :func:`known_acceleration`) acts on the
  rod, and ``a`` is the *disturbance* acceleration (friction, back-EMF the
  firmware cannot see, inertia error): a random walk of PSD ``bias_psd``
  [rad^2/s^5]; white torque noise of PSD ``accel_psd`` [rad^2/s^3] acts on
  ``thd``. ``B = (T^2/2, T, 0)``; ``thdd = w + a``.

The measurement is the angle, ``z = theta + v``, with the ADC's quantisation
noise ``q^2/12`` plus any measured Gaussian noise (``sensor.noise_counts``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pipeline.errors import UserError
from pipeline.model.params import Params

KINDS = ("kinematic", "model")
H = np.array([1.0, 0.0, 0.0])


@dataclass(frozen=True)
class StateSpace:
    """``x_k = F x_{k-1} + B w_{k-1} + noise(Q)``, ``z_k = x_k[0] + noise(R)``."""

    kind: str          # kinematic | model
    ts: float          # sample period [s]
    F: np.ndarray      # (3, 3)
    B: np.ndarray      # (3,)
    Q: np.ndarray      # (3, 3) process covariance per period
    R: float           # measurement variance [rad^2]
    # (Cv, Cc, Cq) / I_rod [1/s, rad/s^2, 1/rad] on the input (Cq may be left out: no drag)
    friction: tuple[float, ...] = (0.0, 0.0, 0.0)


def transition(ts: float) -> np.ndarray:
    """Constant-acceleration transition over ``ts`` [s]."""
    return np.array([[1.0, ts, ts * ts / 2], [0.0, 1.0, ts], [0.0, 0.0, 1.0]])


def q_jerk(ts: float) -> np.ndarray:
    """Covariance per period of unit-PSD white jerk on a constant-acceleration state."""
    t2, t3, t4, t5 = ts**2, ts**3, ts**4, ts**5
    return np.array([[t5 / 20, t4 / 8, t3 / 6], [t4 / 8, t3 / 3, t2 / 2], [t3 / 6, t2 / 2, ts]])


def q_accel(ts: float) -> np.ndarray:
    """Covariance per period of unit-PSD white acceleration acting on ``(theta, thd)``."""
    return np.array([[ts**3 / 3, ts**2 / 2, 0.0], [ts**2 / 2, ts, 0.0], [0.0, 0.0, 0.0]])


def measurement_variance(params: Params) -> float:
    """ADC quantisation ``q^2/12`` plus measured noise ``(noise_counts q)^2`` [rad^2]."""
    q = params.sensor.rad_per_count
    return q * q / 12 + (params.sensor.noise_counts * q) ** 2


def kinematic(ts: float, jerk_psd: float, r: float) -> StateSpace:
    """Constant-acceleration model with white jerk of PSD ``jerk_psd`` [rad^2/s^5]."""
    _check(ts, jerk_psd, 0.0, r)
    return StateSpace("kinematic", ts, transition(ts), np.zeros(3), jerk_psd * q_jerk(ts), r)


def model_aided(ts: float, bias_psd: float, accel_psd: float, r: float,
                friction: tuple[float, ...] = (0.0, 0.0, 0.0)) -> StateSpace:
    """Known-acceleration model with a random-walk disturbance (module docstring).

    ``friction`` = ``(Cv, Cc, Cq) / I_rod`` (``Cq`` optional): the friction estimate
    (paper eq. 8 plus the quadratic drag, docs/model.md section 3) at the current rate
    estimate is taken off the known input.
    """
    _check(ts, bias_psd, accel_psd, r)
    B = np.array([ts * ts / 2, ts, 0.0])
    Q = bias_psd * q_jerk(ts) + accel_psd * q_accel(ts)
    fr = tuple(float(f) for f in friction)
    return StateSpace("model", ts, transition(ts), B, Q, r, fr + (0.0,) * (3 - len(fr)))


def _check(ts: float, a: float, b: float, r: float) -> None:
    if not (ts > 0 and math.isfinite(ts)):
        raise UserError(f"sample period {ts!r} s: must be positive")
    if not (a > 0 and math.isfinite(a)) or not (b >= 0 and math.isfinite(b)):
        raise UserError(f"process-noise intensities ({a!r}, {b!r}): must be positive and finite")
    if not (r > 0 and math.isfinite(r)):
        raise UserError(f"measurement variance {r!r} rad^2: must be positive")


def from_params(params: Params, kind: str, ts: float | None = None) -> StateSpace:
    """The model of ``kind`` with the noise intensities of ``params.estimate``.

    ``ts`` defaults to the controller period ``1 / control.rate_hz``.
    """
    if kind not in KINDS:
        raise UserError(f"estimator model {kind!r}: must be one of {', '.join(KINDS)}")
    ts = 1.0 / params.control.rate_hz if ts is None else ts
    est, r = params.estimate, measurement_variance(params)
    if kind == "kinematic":
        return kinematic(ts, est.jerk_psd, r)
    return model_aided(ts, est.bias_psd, est.accel_psd, r)


def friction_on_rod(params: Params) -> tuple[float, float, float]:
    """``(Cv, Cc, Cq) / I_rod`` [1/s, rad/s^2, 1/rad]: the friction estimate as rod acceleration."""
    i_rod = rod_inertias(params)[2]
    fr = params.friction
    return fr.Cv / i_rod, fr.Cc / i_rod, fr.Cq / i_rod


def rod_inertias(params: Params) -> tuple[float, float, float]:
    """``(c1/J1, c2/J2, I_rod)``: reaction-torque factors and the inertia the motors turn.

    ``I_rod = I_eq - c1 - c2`` (``I_arm`` in the ``lagrange`` model, ``m_p l^2/12``
    in the ``paper`` reading; docs/model.md sections 2 and 5).
    """
    pl = params.plant
    c1, c2 = pl.wheel_inertias(params.sim.model)
    return c1 / pl.J1, c2 / pl.J2, pl.I_eq - c1 - c2


def known_acceleration(params: Params, theta_meas_rad: np.ndarray, v_alpha_V: np.ndarray,
                       v_beta_V: np.ndarray) -> np.ndarray:
    """Rod acceleration [rad/s^2] that gravity and the commanded motor torques give.

    ``w = (G sin(theta) - (c1/J1) T1 - (c2/J2) T2) / I_rod`` with ``T = V Kt / Ra``
    (the firmware's voltage law, paper eqs. 36-37, inverted); friction and the
    back-EMF the firmware cannot see are left to the disturbance state. This
    is the same input the controller computes in the loop
    (:func:`pipeline.control.controller.controller_update`).
    """
    f1, f2, i_rod = rod_inertias(params)
    kt_ra = params.motor.Kt / params.motor.Ra
    t1 = kt_ra * np.asarray(v_alpha_V, float)
    t2 = kt_ra * np.asarray(v_beta_V, float)
    return (params.plant.G * np.sin(theta_meas_rad) - f1 * t1 - f2 * t2) / i_rod
