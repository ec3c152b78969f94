"""Candidate step responses of a clamped-rod wheel, and how a speed sensor reads them.

Each model gives the wheel speed ``w(u)`` after a voltage step (``u`` the time
since the voltage reached the motor, ``w0`` the speed before, ``A = K V - w0``
the change) and its time integral ``Phi(u)`` (for ``u < 0`` the wheel holds
``w0``). All three share the steady state ``K V``:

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
``T = step_rad / reading`` that ends at the pulse, ``(Phi(u_e) - Phi(u_e - T)) / T``, computed piece by piece
(:func:`_interval_mean`).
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


def _first(u: np.ndarray, w0: float, A: float, tau: float) -> tuple[np.ndarray, np.ndarray]:
    up = np.clip(u, 0.0, None)
    e = np.exp(-up / tau)
    w = w0 + A * (1.0 - e)
    phi = w0 * u + A * (up - tau * (1.0 - e))
    return w, phi


def _electrical(u: np.ndarray, w0: float, A: float, tau: float, r: float) -> tuple[np.ndarray, np.ndarray]:
    if r <= 1e-9:
        return _first(u, w0, A, tau)
    t1, t2 = tau, r * tau
    up = np.clip(u, 0.0, None)
    e1, e2 = np.exp(-up / t1), np.exp(-up / t2)
    w = w0 + A * (1.0 - (t1 * e1 - t2 * e2) / (t1 - t2))
    phi = w0 * u + A * (up - (t1 * t1 * (1.0 - e1) - t2 * t2 * (1.0 - e2)) / (t1 - t2))
    return w, phi


def _current_limit(u: np.ndarray, w0: float, A: float, tau: float, g: float) -> tuple[np.ndarray, np.ndarray]:
    if g <= 0.0 or g * abs(A) <= tau:          # the limit never binds: first order from the start
        return _first(u, w0, A, tau)
    a = 1.0 / g
    s = 1.0 if A > 0 else -1.0
    uc = (abs(A) - a * tau) / a                # end of the ramp
    up = np.clip(u, 0.0, None)
    ramp = up <= uc
    v = np.clip(up - uc, 0.0, None)
    e = np.exp(-v / tau)
    w_inf = w0 + A
    w = np.where(ramp, w0 + s * a * up, w_inf - s * a * tau * e)
    phi_c = w0 * uc + s * a * uc * uc / 2
    phi = np.where(u <= 0, w0 * u,
                   np.where(ramp, w0 * up + s * a * up * up / 2,
                            phi_c + w_inf * v - s * a * tau * tau * (1.0 - e)))
    return w, phi


def response(model: str, u: np.ndarray, w0: float, A: float, tau: float, extra: float = 0.0
             ) -> tuple[np.ndarray, np.ndarray]:
    """``(w(u), Phi(u))`` of ``model``; ``extra`` is ``tau_e/tau`` or ``1/a`` (see module doc)."""
    if model == "first":
        return _first(u, w0, A, tau)
    if model == "electrical":
        return _electrical(u, w0, A, tau, extra)
    if model == "current_limit":
        return _current_limit(u, w0, A, tau, extra)
    raise ValueError(model)


def _decay_integral(x1: np.ndarray, length: np.ndarray, tau: float) -> np.ndarray:
    """``int_{x1}^{x1+length} exp(-x/tau) dx``, with no difference of nearly equal numbers."""
    return -tau * np.exp(-x1 / tau) * np.expm1(-length / tau)


def _interval_mean(model: str, u: np.ndarray, T: np.ndarray, w0: float, A: float, tau: float,
                   extra: float) -> np.ndarray:
    """The mean of ``w`` over ``[u - T, u]``, from the lengths inside each piece of the response.

    ``(Phi(u) - Phi(u - T)) / T`` subtracts two integrals of the whole record (``w u``, thousands
    of rad at the end of a step) to get one pulse's worth: its rounding error is that of the
    record's integral over ``T``, a few 1e-10 rad/s, which makes the fit's finite-difference
    Jacobian wrong by percents in the dead time and offset. Here a length that lies wholly after
    the step's onset is ``T`` itself, and each exponential's change is an ``expm1``.
    """
    ua = u - T
    x1 = np.clip(ua, 0.0, None)                             # the part after the onset: [x1, x1 + L]
    L = np.where(ua >= 0.0, T, np.clip(u, 0.0, None))
    if model == "electrical" and extra > 1e-9:
        t1, t2 = tau, extra * tau
        rise = L - (t1 * _decay_integral(x1, L, t1) - t2 * _decay_integral(x1, L, t2)) / (t1 - t2)
    elif model == "current_limit" and extra > 0.0 and extra * abs(A) > tau:
        a, s = 1.0 / extra, (1.0 if A > 0 else -1.0)
        uc = (abs(A) - a * tau) / a                         # end of the ramp
        Lr = np.where(x1 + L <= uc, L, np.clip(uc - x1, 0.0, None))   # L itself when wholly on the ramp
        Lt = L - Lr
        # on the ramp w - w0 = s a x; on the tail A - s a tau exp(-(x - uc)/tau)
        rise_ramp = s * a * Lr * (x1 + Lr / 2.0)
        rise_tail = A * Lt - s * a * tau * _decay_integral(np.maximum(x1, uc) - uc, Lt, tau)
        return w0 + (rise_ramp + rise_tail) / T
    else:
        rise = L - _decay_integral(x1, L, tau)
    return w0 + A * rise / T


def predict(model: str, u: np.ndarray, w0: float, A: float, tau: float, extra: float,
            interval: np.ndarray | None) -> np.ndarray:
    """What the sensor reads at times ``u``: ``w(u)``, or with a pulse tachometer the mean of
    ``w`` over the pulse ``interval`` [s] that ends at ``u`` (``interval`` 0 = an ideal reading)."""
    w = response(model, u, w0, A, tau, extra)[0]
    if interval is None:
        return w
    long = interval > 0
    if not np.any(long):
        return w
    out = w.copy()
    out[long] = _interval_mean(model, u[long], interval[long], w0, A, tau, extra)
    return out
