"""The drop test's free response, sampled on a recording's time grid, and its exact derivatives.

With the motors open-circuited the rod obeys (docs/model.md section 3, paper eq. 9
with the wheels' reactions absent)

    I thdd = G sin(theta) - sgn(thd) (Cv |thd| + Cq thd^2 + Cc)

which depends only on ``G/I``, ``Cv/I``, ``Cc/I`` and ``Cq/I``. The fit integrates it
with the project's plant arithmetic: :func:`rod_step` is
:func:`pipeline.model.plant.step` (RK4 with the Karnopp stick zone) for a rod of unit
inertia whose wheels act on nothing (``K1 = K2 = 0``, both hypotheses of section 3
once ``I`` is free), written once for real and complex numbers (a test holds the two
to the same numbers). Every branch (the friction's sign, the stick test) is decided
on the real part, so a complex perturbation ``x + i h`` of any parameter carries the
derivative of the very arithmetic that gives the response: ``d theta / d x =
Im(theta(x + i h)) / h`` to machine precision for any tiny ``h`` (complex-step
differentiation; no step to tune, no cancellation), which a finite difference across
the Karnopp model's kinks cannot give (docs/model.md section 3.3).

Steps end just before each reversal of the rate (see :func:`free_response`)
so that the response is smooth in the parameters. The model starts at ``t0`` (the
window's first sample: a release from rest or a swing under way) from a fitted angle
and rate, and is sampled at ``t - t0`` by cubic Hermite interpolation between steps,
using the angle and rate at both ends (any time stamps: irregular sampling needs
nothing else).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pipeline.model import plant
from pipeline.model.plant import CC, CQ, CV, G

CS_STEP = 1e-30    # complex step: far below any parameter's rounding, far above underflow


def scaled_plant(g_over_i: float, cv_over_i: float, cc_over_i: float, cq_over_i: float = 0.0) -> np.ndarray:
    """Plant vector with unit rod inertia and decoupled wheels (see module docstring)."""
    p = np.zeros(plant.NP)
    p[plant.I_ROD] = 1.0
    p[plant.J1] = p[plant.J2] = 1.0        # dummies: the wheels act on nothing (K1 = K2 = 0)
    p[plant.RA1] = p[plant.RA2] = 1.0      # avoid 0/0 in the open-circuit wheel torque
    p[plant.G], p[plant.CV], p[plant.CC], p[plant.CQ] = g_over_i, cv_over_i, cc_over_i, cq_over_i
    return p


@njit(cache=True)
def _absr(v: complex) -> complex:
    """``|v|`` by the sign of the real part (analytic in ``v``, unlike the complex modulus)."""
    return v if v.real >= 0.0 else -v


@njit(cache=True)
def _sgnr(v: complex) -> float:
    r = v.real
    return 1.0 if r > 0.0 else (-1.0 if r < 0.0 else 0.0)


@njit(cache=True)
def _rate(th: complex, w: complex, a: complex, c: complex, d: complex, e: complex,
          stuck: bool) -> tuple[complex, complex]:
    """``(thd, thdd)`` of the unit-inertia rod (:func:`pipeline.model.plant.rhs` with ``K1 = K2 = 0``)."""
    if stuck:
        return 0.0 * w, 0.0 * w
    r = w.real
    if r > 0.0:
        fr = (c + e * w) * w + d
    elif r < 0.0:
        fr = (c - e * w) * w - d
    else:
        fr = 0.0 * w
    return w, a * np.sin(th) - fr


@njit(cache=True)
def rod_step(x: np.ndarray, a: complex, c: complex, d: complex, e: complex, dt: complex) -> int:
    """Advance ``x = (theta, thd)`` (in place) by one RK4 step of ``dt``; 1 if the rod is stuck after it.

    :func:`pipeline.model.plant.step` for the rod alone: it sticks when its speed is below
    one step's velocity change ``(Cc + |G sin theta|) dt`` or its rate changes sign within
    the step (at any RK4 stage), provided gravity's torque is at most ``Cc``. Real or
    complex; every test on the real part.
    """
    th, w = x[0], x[1]
    other = a * np.sin(th)
    stick_now = _absr(w).real < ((d + _absr(other)) * dt).real and _absr(other).real <= d.real
    h = 0.5 * dt
    a1, a2 = _rate(th, w, a, c, d, e, stick_now)
    b1, b2 = _rate(th + h * a1, w + h * a2, a, c, d, e, stick_now)
    c1, c2 = _rate(th + h * b1, w + h * b2, a, c, d, e, stick_now)
    e1, e2 = _rate(th + dt * c1, w + dt * c2, a, c, d, e, stick_now)
    if stick_now:
        x[1] = 0.0 * w
        return 1
    k = dt / 6.0
    x[0] = th + k * (a1 + 2.0 * b1 + 2.0 * c1 + e1)
    x[1] = w + k * (a2 + 2.0 * b2 + 2.0 * c2 + e2)
    s0 = _sgnr(w)
    if s0 != 0.0 and (_sgnr(b1) == -s0 or _sgnr(c1) == -s0 or _sgnr(e1) == -s0 or _sgnr(x[1]) == -s0):
        if _absr(a * np.sin(x[0])).real <= d.real:
            x[1] = 0.0 * w
            return 1
    return 0


@njit(cache=True)
def _step_to_rate(x: np.ndarray, a: complex, c: complex, d: complex, e: complex, w_target: complex,
                  h_guess: complex, xs: np.ndarray) -> tuple[complex, int]:
    """Step ``x`` by the ``h`` at which the rate reaches ``w_target`` (two secant iterations).

    Returns ``(h, stuck)``; ``xs`` is scratch space holding the start state.
    """
    xs[:] = x
    w0 = x[1]
    h_a, w_a = 0.0 * w0, w0
    h = h_guess
    stuck = 0
    for _ in range(3):
        x[:] = xs
        stuck = rod_step(x, a, c, d, e, h)
        if stuck == 1:
            return h, 1
        w_b = x[1]
        if w_b.real == w_a.real:
            break
        h_new = h_a + (h - h_a) * (w_target - w_a) / (w_b - w_a)
        h_a, w_a = h, w_b
        h = h_new if h_new.real > 1e-9 else 1e-9 + 0.0 * h_new
    x[:] = xs
    stuck = rod_step(x, a, c, d, e, h)
    return h, stuck


@njit(cache=True)
def free_response_ratios(a: complex, c: complex, d: complex, e: complex, theta0: complex, omega0: complex,
                         tau: np.ndarray, dt: float, theta_out: np.ndarray, omega_out: np.ndarray) -> None:
    """Free response of ``G/I = a``, ``Cv/I = c``, ``Cc/I = d``, ``Cq/I = e`` (real or complex).

    From ``theta0`` [rad], ``omega0`` [rad/s], sampled at times ``tau`` [s] after the
    start (ascending; samples with ``tau <= 0`` hold ``theta0``). Once the rod sticks it
    stays (no other torque changes in a free response), so integration stops there.
    Fills ``theta_out`` [rad] and ``omega_out`` [rad/s]; all arrays and scalars of one
    type (float64, or complex128 for a complex step).

    Steps are ``dt`` except at turning points. :func:`rod_step` integrates a step in
    which the rate changes sign with the friction's sign switching inside an RK4 stage:
    an error of up to ``2 Cc dt / (6 I)`` in rate at each turning point, which jumps as
    the parameters move the reversal across a stage and makes the fit's cost rough on
    the scale of its standard errors. So a step that would reach a reversal is
    shortened to end just before it (rate ``1e-2 dt |thdd|``), and a step of a
    hundredth of ``dt`` crosses it; the error shrinks a hundredfold and the response is
    smooth in the parameters.
    """
    n = tau.size
    x = np.zeros(2, dtype=theta_out.dtype)
    xs = np.zeros(2, dtype=theta_out.dtype)
    x[0] = theta0
    x[1] = omega0
    j = 0
    while j < n and tau[j].real <= 0.0:
        theta_out[j] = theta0
        omega_out[j] = omega0
        j += 1
    t_a = 0.0 * theta0
    th0 = x[0]
    om0 = x[1]
    acc = 0.0 * omega0
    while j < n:
        w = x[1]
        h = dt + 0.0 * w
        stuck = 0
        if (w * acc).real < 0.0 and (-w / acc).real < 1.5 * dt:
            margin = 1e-2 * dt * _absr(acc)
            target = margin if w.real > 0.0 else -margin
            h, stuck = _step_to_rate(x, a, c, d, e, target, (target - w) / acc, xs)
            if stuck == 0 and (x[1] * w).real > 0.0:
                xs[:] = x
                stuck = rod_step(x, a, c, d, e, 1e-2 * dt)
                h = h + 1e-2 * dt
        else:
            stuck = rod_step(x, a, c, d, e, dt)
        t_b = t_a + h
        th1 = x[0]
        om1 = x[1]
        acc = (om1 - om0) / h
        while j < n and tau[j].real <= t_b.real:
            s = (tau[j] - t_a) / h
            s2 = s * s
            s3 = s2 * s
            theta_out[j] = ((2.0 * s3 - 3.0 * s2 + 1.0) * th0 + (s3 - 2.0 * s2 + s) * h * om0
                            + (3.0 * s2 - 2.0 * s3) * th1 + (s3 - s2) * h * om1)
            omega_out[j] = (1.0 - s) * om0 + s * om1
            j += 1
        if stuck == 1:
            while j < n:
                theta_out[j] = th1
                omega_out[j] = 0.0 * om1
                j += 1
        th0 = th1
        om0 = om1
        t_a = t_b


def free_response(p: np.ndarray, theta0: float, omega0: float, tau: np.ndarray, dt: float,
                  theta_out: np.ndarray, omega_out: np.ndarray) -> None:
    """:func:`free_response_ratios` with the ratios read from a scaled plant vector ``p``."""
    free_response_ratios(float(p[G]), float(p[CV]), float(p[CC]), float(p[CQ]), float(theta0), float(omega0),
                         np.ascontiguousarray(tau, dtype=float), float(dt), theta_out, omega_out)


def response(ratios: np.ndarray, theta0: float, omega0: float, tau: np.ndarray,
             dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(theta, omega)`` of the free response for ``ratios = (G/I, Cv/I, Cc/I, Cq/I)``."""
    theta = np.empty(tau.size)
    omega = np.empty(tau.size)
    a, c, d, e = (float(v) for v in ratios)
    free_response_ratios(a, c, d, e, float(theta0), float(omega0), tau, float(dt), theta, omega)
    return theta, omega


def response_derivative(ratios: np.ndarray, theta0: float, omega0: float, tau: np.ndarray, dt: float,
                        direction: np.ndarray) -> np.ndarray:
    """``d theta / d s`` along ``direction`` in ``(G/I, Cv/I, Cc/I, Cq/I, theta0, omega0, t0)`` (complex step).

    ``t0`` is the model's start: the response is sampled at ``tau = t - t0``.
    """
    h = CS_STEP
    z = np.asarray(ratios, dtype=complex)[:4] + 1j * h * direction[:4]
    tz = tau - 1j * h * direction[6]
    theta = np.empty(tau.size, dtype=complex)
    omega = np.empty(tau.size, dtype=complex)
    free_response_ratios(z[0], z[1], z[2], z[3], complex(theta0, h * direction[4]),
                         complex(omega0, h * direction[5]), tz, float(dt), theta, omega)
    derivative: np.ndarray = theta.imag / h
    return derivative
