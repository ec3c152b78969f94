"""Candidate step responses of a clamped-rod wheel, and how a speed sensor reads them.

Each model gives the wheel speed ``w(u)`` after a voltage step (``u`` the time
since the voltage reached the motor, ``w0`` the speed before, ``A = K V - w0``
the change, ``w_inf = w0 + A``) and the integral of its approach
``D(u) = int_0^u (w - w_inf) ds`` (for ``u < 0`` the wheel holds ``w0``, so
``D = -A u``). All three share the steady state ``K V``:

``first``
    the mechanical lag alone, ``J w' = (Kt/Ra)(V - Kv w) - b w``:
    ``w = w0 + A (1 - exp(-u/tau))``.
``electrical``
    with the armature's electrical time constant ``tau_e = La/Ra = r tau``
    (``0 <= r < 1``): two real poles,
    ``w = w0 + A (1 - (tau e^{-u/tau} - tau_e e^{-u/tau_e}) / (tau - tau_e))``.
``current_limit``
    the driver (or the supply) limits the current, so the acceleration is
    at most ``a = 1/g``: a ramp at ``a`` until the first-order slope
    ``(K V - w)/tau`` falls below ``a``, then the first-order tail.
    ``g = 0`` is no limit.

A pulse tachometer (a slotted disc, hall pulses) reports at each new pulse the
mean speed over the interval since the last one, ``step_rad / T``, and holds
it until the next pulse; at low speed that interval is long and the reading
lags the wheel by about one interval. :func:`predict` reads a model through
that sensor when ``step_rad`` is known: the mean of ``w`` over the interval
``T = step_rad / reading`` that ends at the pulse,
``w_inf + (D(u_e) - D(u_e - T)) / T``. ``D`` is kept in two parts, a constant of
the regime and a decaying remainder, so that the difference over a short interval late
in the step is taken between small numbers: the integral of the speed itself
(thousands of radians) would lose eight digits to cancellation there.

Every branch is decided on the real part of its operands, so the fit differentiates
these closed forms exactly by a complex step (:mod:`pipeline.identify.motor_solve`).
"""

from __future__ import annotations

import numpy as np

MODELS = ("first", "electrical", "current_limit")
EXTRA = {"first": None, "electrical": "tau_e_ratio", "current_limit": "inv_accel"}
DESCRIBE = {
    "first": "first order (mechanical time constant only)",
    "electrical": "second order: mechanical and electrical time constants (tau_e = La/Ra)",
    "current_limit": "first order with a current limit (the rise is a ramp at the limit's acceleration)",
}


def _pos(u: np.ndarray) -> np.ndarray:
    """``max(u, 0)`` decided on the real part (so a complex step passes through it)."""
    return np.where(np.real(u) > 0.0, u, 0.0 * u)


def _before(u: np.ndarray, A: float, c: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``D = -A u`` before the step (``u <= 0``), as the constant part."""
    early = np.real(u) <= 0.0
    return np.where(early, -A * u, c), np.where(early, 0.0 * d, d)


def _first(u: np.ndarray, w0: float, A: float, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    e = np.exp(-_pos(u) / tau)
    w = w0 + A * (1.0 - e)
    c, d = _before(u, A, -A * tau + 0.0 * u, A * tau * e)
    return w, c, d


def _electrical(u: np.ndarray, w0: float, A: float, tau: float, r: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if np.real(r) <= 1e-9:
        return _first(u, w0, A, tau)
    t1, t2 = tau, r * tau
    up = _pos(u)
    e1, e2 = np.exp(-up / t1), np.exp(-up / t2)
    w = w0 + A * (1.0 - (t1 * e1 - t2 * e2) / (t1 - t2))
    c, d = _before(u, A, -A * (t1 + t2) + 0.0 * u, A * (t1 * t1 * e1 - t2 * t2 * e2) / (t1 - t2))
    return w, c, d


def _current_limit(u: np.ndarray, w0: float, A: float, tau: float, g: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s = 1.0 if np.real(A) > 0 else -1.0
    if np.real(g) <= 0.0 or np.real(g * s * A) <= np.real(tau):   # the limit never binds: first order throughout
        return _first(u, w0, A, tau)
    a = 1.0 / g
    uc = (s * A - a * tau) / a                 # end of the ramp
    up = _pos(u)
    ramp = np.real(up) <= np.real(uc)
    v = _pos(up - uc)
    e = np.exp(-v / tau)
    w_inf = w0 + A
    w = np.where(ramp, w0 + s * a * up, w_inf - s * a * tau * e)
    d_ramp = -A * up + s * a * up * up / 2     # int_0^u (w0 + s a s' - w_inf) ds'
    d_c = -A * uc + s * a * uc * uc / 2 - s * a * tau * tau
    c = np.where(ramp, d_ramp, d_c + 0.0 * u)
    d = np.where(ramp, 0.0 * u, s * a * tau * tau * e)
    c, d = _before(u, A, c, d)
    return w, c, d


def _parts(model: str, u: np.ndarray, w0: float, A: float, tau: float, extra: float
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if model == "first":
        return _first(u, w0, A, tau)
    if model == "electrical":
        return _electrical(u, w0, A, tau, extra)
    if model == "current_limit":
        return _current_limit(u, w0, A, tau, extra)
    raise ValueError(model)


def response(model: str, u: np.ndarray, w0: float, A: float, tau: float, extra: float = 0.0
             ) -> tuple[np.ndarray, np.ndarray]:
    """``(w(u), D(u))`` of ``model``; ``extra`` is ``tau_e/tau`` or ``1/a`` (see module doc)."""
    w, c, d = _parts(model, u, w0, A, tau, extra)
    return w, c + d


def predict(model: str, u: np.ndarray, w0: float, A: float, tau: float, extra: float,
            interval: np.ndarray | None) -> np.ndarray:
    """What the sensor reads at times ``u``: ``w(u)``, or with a pulse tachometer the mean of
    ``w`` over the pulse ``interval`` [s] that ends at ``u`` (``interval`` 0 = an ideal reading)."""
    w, c, d = _parts(model, u, w0, A, tau, extra)
    if interval is None:
        return w
    long = interval > 0
    if not np.any(long):
        return w
    _, c_a, d_a = _parts(model, u - interval, w0, A, tau, extra)
    out = w.copy()
    T = interval[long]
    out[long] = (w0 + A) + ((c[long] - c_a[long]) + (d[long] - d_a[long])) / T
    same, mean = _mean_within_regime(model, u[long], T, w0, A, tau, extra)
    out[long] = np.where(same, mean, out[long])
    return out


def _mean_within_regime(model: str, u: np.ndarray, T: np.ndarray, w0: float, A: float, tau: float,
                        extra: float) -> tuple[np.ndarray, np.ndarray]:
    """The mean of ``w`` over ``(u - T, u)`` where the whole interval lies in one regime, in closed
    form (``expm1``: no difference of large numbers); ``(mask, mean)``.

    A pulse interval is milliseconds where the approach's integral is ``A tau`` (thousands of
    radians): the plain difference of ``D`` loses ``1e-13`` of that, ``1e-10`` rad/s once
    divided by the interval, which is the cost's rounding noise the solver must beat.
    """
    w_inf = w0 + A
    if model == "current_limit":
        s = 1.0 if np.real(A) > 0 else -1.0
        g = extra
        if not (np.real(g) <= 0.0 or np.real(g * s * A) <= np.real(tau)):
            a = 1.0 / g
            uc = (s * A - a * tau) / a
            start = np.real(u - T)
            ramp = (start > 0.0) & (np.real(u) <= np.real(uc))
            tail = start > np.real(uc)
            mean_tail = w_inf + s * a * tau * tau * np.exp(-(u - uc) / tau) * -np.expm1(T / tau) / T
            return ramp | tail, np.where(ramp, w0 + s * a * (u - T / 2), mean_tail)
    inside = np.real(u - T) > 0.0
    if model == "electrical" and np.real(extra) > 1e-9:
        t1, t2 = tau, extra * tau
        drop = (t1 * t1 * np.exp(-u / t1) * np.expm1(T / t1) - t2 * t2 * np.exp(-u / t2) * np.expm1(T / t2)) / (t1 - t2)
        return inside, w_inf - A * drop / T
    return inside, w_inf - A * tau * np.exp(-u / tau) * np.expm1(T / tau) / T
