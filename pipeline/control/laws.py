"""The three control laws as pure scalar functions (docs/model.md section 5).

Each returns the total wheel demand ``u = c1 add_d + c2 bdd_d`` [N m] such
that, on the design model, ``I_eq thdd = G sin(theta) - T_fr - u``. Regulation
to upright: ``theta_d = thd_d = thdd_d = 0``, so ``e = theta``, ``ed = thd``.
The firmware implements the same formulas (parity-tested).
"""

from __future__ import annotations

import math

from pipeline._jitcache import kernel


@kernel
def friction_hat(thd: float, cv: float, cc: float, cq: float = 0.0) -> float:
    """Friction estimate ``sgn(thd) (Cv |thd| + Cc) + Cq thd |thd|`` (docs/model.md section 3), zero at rest.

    Paper eq. 8 plus the quadratic drag, in the plant's arithmetic (``pipeline.model.plant.rhs``):
    with ``cq = 0`` the result is bit for bit eq. 8's (``cv +- 0 thd`` is ``cv``).
    """
    if thd > 0.0:
        return (cv + cq * thd) * thd + cc
    if thd < 0.0:
        return (cv - cq * thd) * thd - cc
    return 0.0


@kernel
def sat(x: float) -> float:
    """Saturation to [-1, 1] (paper eq. 31 with ``k = 1``)."""
    return 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)


@kernel
def pd_law(theta: float, thd: float, kp: float, kd: float, g_hat: float, cv: float, cc: float,
           cq: float = 0.0) -> float:
    """Nonlinear PD (paper eq. 15): ``u = G sin - T_fr_hat + kp e + kd ed``."""
    return g_hat * math.sin(theta) - friction_hat(thd, cv, cc, cq) + kp * theta + kd * thd


@kernel
def smc_sigma(theta: float, thd: float, gamma: float) -> float:
    """Sliding function ``sigma = ed + gamma e`` (paper eq. 21) [rad/s]."""
    return thd + gamma * theta


@kernel
def smc_law(theta: float, thd: float, eta: float, gamma: float, delta: float, g_hat: float, i_eq: float,
            cv: float, cc: float, cq: float = 0.0) -> float:
    """Sliding mode with boundary layer (paper eqs. 32-35, signs corrected).

    ``u = G sin - T_fr_hat + I_eq (gamma ed + eta sat(sigma / delta))`` gives
    ``sigma' = -eta sat(sigma / delta)`` on the model.
    """
    s = smc_sigma(theta, thd, gamma)
    return (g_hat * math.sin(theta) - friction_hat(thd, cv, cc, cq)
            + i_eq * (gamma * thd + eta * sat(s / delta)))


@kernel
def pid_integrate(integ: float, theta: float, ts: float, integ_max: float) -> float:
    """Forward-Euler integral of ``e`` over one period, clamped to ``+-integ_max`` [rad s]."""
    integ += theta * ts
    return integ_max if integ > integ_max else (-integ_max if integ < -integ_max else integ)


@kernel
def pid_law(theta: float, thd: float, integ: float, kp: float, ki: float, kd: float, ff: float, g_hat: float,
            cv: float, cc: float, cq: float = 0.0) -> float:
    """PID ``u = kp e + ki int(e) + kd ed`` plus ``ff (G sin - T_fr_hat)`` (ref. [13])."""
    u = kp * theta + ki * integ + kd * thd
    if ff != 0.0:
        u += g_hat * math.sin(theta) - friction_hat(thd, cv, cc, cq)
    return u


@kernel
def lqr_law(theta: float, thd: float, k_theta: float, k_theta_dot: float) -> float:
    """LQR state feedback ``u = -K (e, ed) = k_theta e + k_theta_dot ed`` (docs/model.md section 12).

    ``(k_theta, k_theta_dot) = -K`` from :func:`pipeline.control.lqr.design`: linear, with no
    gravity or friction compensation (the design model's ``G theta`` is in ``K``).
    """
    return k_theta * theta + k_theta_dot * thd
