"""The drop test's free response, sampled on a recording's time grid.

With the motors open-circuited the rod obeys (docs/model.md section 3, paper eq. 9
with the wheels' reactions absent)

    I thdd = G sin(theta) - sgn(thd) (Cv |thd| + Cq thd^2 + Cc)

which depends only on ``G/I``, ``Cv/I``, ``Cc/I`` and ``Cq/I``. The fit integrates it
with the project's compiled plant (:func:`pipeline.model.plant.step`, RK4 with
the Karnopp stick zone) on a plant vector whose rod inertia is 1 and whose
``G``, ``Cv``, ``Cc``, ``Cq`` slots hold those ratios: the same arithmetic as the
simulator, scaled. The wheels are decoupled (``K1 = K2 = 0``), which is both
hypotheses of section 3 once ``I`` is free.

Steps end just before each reversal of the rate (see :func:`free_response`)
so that the response is smooth in the parameters. The
model starts at ``t0`` (the window's first sample: a release from rest or a
swing under way) from a fitted angle and rate, and is sampled at ``t - t0`` by
cubic Hermite interpolation between steps, using the angle and rate at both
ends (any time stamps: irregular sampling needs nothing else).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pipeline.model import plant
from pipeline.model.plant import CC, CQ, CV, G, step



def scaled_plant(g_over_i: float, cv_over_i: float, cc_over_i: float, cq_over_i: float = 0.0) -> np.ndarray:
    """Plant vector with unit rod inertia and decoupled wheels (see module docstring)."""
    p = np.zeros(plant.NP)
    p[plant.I_ROD] = 1.0
    p[plant.J1] = p[plant.J2] = 1.0        # dummies: the wheels act on nothing (K1 = K2 = 0)
    p[plant.RA1] = p[plant.RA2] = 1.0      # avoid 0/0 in the open-circuit wheel torque
    p[plant.G], p[plant.CV], p[plant.CC], p[plant.CQ] = g_over_i, cv_over_i, cc_over_i, cq_over_i
    return p


@njit(cache=True)
def set_ratios(p, a, c, d, e):
    """Write ``G/I``, ``Cv/I``, ``Cc/I``, ``Cq/I`` into the scaled plant ``p``."""
    p[G] = a
    p[CV] = c
    p[CC] = d
    p[CQ] = e


@njit(cache=True)
def _step_to_rate(x, p, w_target, h_guess, xs):
    """Step ``x`` by the ``h`` at which the rate reaches ``w_target`` (two secant iterations).

    Returns ``(h, stuck)``; ``xs`` is scratch space holding the start state.
    """
    xs[:] = x
    w0 = x[1]
    h_a, w_a = 0.0, w0
    h = h_guess
    stuck = 0
    for _ in range(3):
        x[:] = xs
        stuck = step(x, 0.0, 0.0, 0.0, 0.0, p, h)
        if stuck == 1:
            return h, 1
        w_b = x[1]
        if w_b == w_a:
            break
        h_new = h_a + (h - h_a) * (w_target - w_a) / (w_b - w_a)
        h_a, w_a = h, w_b
        h = max(h_new, 1e-9)
    x[:] = xs
    stuck = step(x, 0.0, 0.0, 0.0, 0.0, p, h)
    return h, stuck


@njit(cache=True)
def free_response(p, theta0, omega0, tau, dt, theta_out, omega_out):
    """Free response from ``theta0`` [rad], ``omega0`` [rad/s] sampled at times ``tau`` [s] after the start.

    ``tau`` must be ascending; samples with ``tau <= 0`` hold ``theta0``. Once
    the rod sticks it stays (no other torque changes in a free response), so
    integration stops there. Fills ``theta_out`` [rad] and ``omega_out`` [rad/s].

    Steps are ``dt`` except at turning points. :func:`~pipeline.model.plant.step`
    integrates a step in which the rate changes sign with the friction's sign
    switching inside an RK4 stage: an error of up to ``2 Cc dt / (6 I)`` in
    rate at each turning point, which jumps as the parameters move the
    reversal across a stage and makes the fit's cost rough on the scale of its
    standard errors. So a step that would reach a reversal is shortened to end
    just before it (rate ``1e-2 dt |thdd|``), and a step of a hundredth of
    ``dt`` crosses it; the error shrinks a hundredfold and the response is
    smooth in the parameters.
    """
    n = tau.size
    x = np.zeros(4)
    xs = np.zeros(4)
    x[0] = theta0
    x[1] = omega0
    j = 0
    while j < n and tau[j] <= 0.0:
        theta_out[j] = theta0
        omega_out[j] = omega0
        j += 1
    t_a = 0.0
    th0 = x[0]
    om0 = x[1]
    acc = 0.0
    while j < n:
        w = x[1]
        h = dt
        stuck = 0
        if w * acc < 0.0 and -w / acc < 1.5 * dt:
            margin = 1e-2 * dt * abs(acc)
            target = margin if w > 0.0 else -margin
            h, stuck = _step_to_rate(x, p, target, (target - w) / acc, xs)
            if stuck == 0 and x[1] * w > 0.0:
                xs[:] = x
                stuck = step(x, 0.0, 0.0, 0.0, 0.0, p, 1e-2 * dt)
                h += 1e-2 * dt
        else:
            stuck = step(x, 0.0, 0.0, 0.0, 0.0, p, dt)
        t_b = t_a + h
        th1 = x[0]
        om1 = x[1]
        acc = (om1 - om0) / h
        while j < n and tau[j] <= t_b:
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
                omega_out[j] = 0.0
                j += 1
        th0 = th1
        om0 = om1
        t_a = t_b
