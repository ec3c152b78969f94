"""Forward sensitivities of the free response: every Jacobian column in one pass.

The same arithmetic as :func:`pipeline.identify.drop_model.free_response_ratios` (the
plant's RK4 with the Karnopp stick zone, steps shortened at each reversal, cubic
Hermite sampling), carrying beside each number its derivatives along ``k`` directions
in ``(G/I, Cv/I, Cc/I, Cq/I, theta0, omega0, t0)``: forward-mode differentiation of the
discrete scheme, branch for branch (each branch decided on the values, as the complex
step decides it on the real part). It gives the complex step's numbers (a test holds
them together to rounding) at the cost of about two plain responses instead of one
complex response per column, which is what makes an exact Jacobian cheaper than the
finite differences it replaces.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from numba import njit

Vec = NDArray[np.float64]   # the states, gradients and scratch rows: float64 arrays


@njit(cache=True)
def _acc(th: float, w: float, gth: Vec, gw: Vec, a: float, c: float, d: float, e: float, P: Vec,
         stuck: bool, gacc: Vec) -> float:
    """Acceleration of the unit-inertia rod at ``(th, w)``; its gradient into ``gacc``."""
    k = gacc.size
    if stuck:
        for j in range(k):
            gacc[j] = 0.0
        return 0.0
    s, co = math.sin(th), math.cos(th)
    if w > 0.0:
        fr = (c + e * w) * w + d
        dfdw = c + 2.0 * e * w
        for j in range(k):
            gacc[j] = P[0, j] * s + a * co * gth[j] - (P[1, j] * w + P[3, j] * w * w + dfdw * gw[j] + P[2, j])
    elif w < 0.0:
        fr = (c - e * w) * w - d
        dfdw = c - 2.0 * e * w
        for j in range(k):
            gacc[j] = P[0, j] * s + a * co * gth[j] - (P[1, j] * w - P[3, j] * w * w + dfdw * gw[j] - P[2, j])
    else:
        fr = 0.0
        for j in range(k):
            gacc[j] = P[0, j] * s + a * co * gth[j]
    return a * s - fr


@njit(cache=True)
def _stage(th: float, w: float, gth: Vec, gw: Vec, cf: float, dt: float, gdt: Vec, r_prev: float,
           q_prev: float, gr_prev: Vec, gq_prev: Vec, g_th_s: Vec, g_w_s: Vec, a: float, c: float,
           d: float, e: float, P: Vec, stuck: bool, gr: Vec, gq: Vec) -> tuple[float, float]:
    """One RK4 stage from the step's start, moved ``cf dt`` along the previous stage's (rate, acceleration):
    its (rate, acceleration), their gradients into ``gr``, ``gq`` (``g_th_s``, ``g_w_s``: scratch)."""
    h = cf * dt
    th_s, w_s = th + h * r_prev, w + h * q_prev
    for j in range(gdt.size):
        g_th_s[j] = gth[j] + cf * gdt[j] * r_prev + h * gr_prev[j]
        g_w_s[j] = gw[j] + cf * gdt[j] * q_prev + h * gq_prev[j]
        gr[j] = 0.0 if stuck else g_w_s[j]
    return (0.0 if stuck else w_s), _acc(th_s, w_s, g_th_s, g_w_s, a, c, d, e, P, stuck, gq)


@njit(cache=True)
def rod_step_grad(x: Vec, gx: Vec, a: float, c: float, d: float, e: float, P: Vec, dt: float, gdt: Vec,
                  W: Vec) -> int:
    """:func:`pipeline.identify.drop_model.rod_step` with gradients.

    ``gx`` (2, k): the state's gradient, updated in place; ``P`` (4, k): the ratios'
    gradients; ``gdt`` (k,): the step's; ``W`` (12, k) scratch. Returns 1 if stuck.
    """
    k = gdt.size
    th, w = x[0], x[1]
    other = a * math.sin(th)
    stick_now = abs(w) < (d + abs(other)) * dt and abs(other) <= d
    gth, gw = gx[0], gx[1]
    # W rows: 0-1 stage state (th, w) gradient; 2,3 / 4,5 / 6,7 / 8,9 the stages' (rate, acc) gradients
    r1 = 0.0 if stick_now else w
    for j in range(k):
        W[2, j] = 0.0 if stick_now else gw[j]
    q1 = _acc(th, w, gth, gw, a, c, d, e, P, stick_now, W[3])
    r2, q2 = _stage(th, w, gth, gw, 0.5, dt, gdt, r1, q1, W[2], W[3], W[0], W[1], a, c, d, e, P, stick_now,
                    W[4], W[5])
    r3, q3 = _stage(th, w, gth, gw, 0.5, dt, gdt, r2, q2, W[4], W[5], W[0], W[1], a, c, d, e, P, stick_now,
                    W[6], W[7])
    r4, q4 = _stage(th, w, gth, gw, 1.0, dt, gdt, r3, q3, W[6], W[7], W[0], W[1], a, c, d, e, P, stick_now,
                    W[8], W[9])
    if stick_now:
        x[1] = 0.0
        for j in range(k):
            gw[j] = 0.0
        return 1
    kk = dt / 6.0
    sr = r1 + 2.0 * r2 + 2.0 * r3 + r4
    sq = q1 + 2.0 * q2 + 2.0 * q3 + q4
    x[0] = th + kk * sr
    x[1] = w + kk * sq
    for j in range(k):
        gth[j] = gth[j] + gdt[j] / 6.0 * sr + kk * (W[2, j] + 2.0 * W[4, j] + 2.0 * W[6, j] + W[8, j])
        gw[j] = gw[j] + gdt[j] / 6.0 * sq + kk * (W[3, j] + 2.0 * W[5, j] + 2.0 * W[7, j] + W[9, j])
    s0 = 1.0 if w > 0.0 else (-1.0 if w < 0.0 else 0.0)
    if s0 != 0.0:
        flips = (r2 * s0 < 0.0 or r3 * s0 < 0.0 or r4 * s0 < 0.0 or x[1] * s0 < 0.0)
        if flips and abs(a * math.sin(x[0])) <= d:
            x[1] = 0.0
            for j in range(k):
                gw[j] = 0.0
            return 1
    return 0


@njit(cache=True)
def _step_to_rate_grad(x: Vec, gx: Vec, a: float, c: float, d: float, e: float, P: Vec, w_target: float,
                       gw_target: Vec, h_guess: float, gh: Vec, xs: Vec, gxs: Vec, W: Vec,
                       tmp: Vec) -> tuple[float, int]:
    """``_step_to_rate`` with gradients: ``gh`` holds the step's gradient (in: the guess's; out: the step's)."""
    k = gh.size
    xs[:] = x
    gxs[:, :] = gx
    h_a = 0.0
    w_a = x[1]
    gh_a = tmp[0]
    gw_a = tmp[1]
    for j in range(k):
        gh_a[j] = 0.0
        gw_a[j] = gx[1, j]
    h = h_guess
    stuck = 0
    for _ in range(3):
        x[:] = xs
        gx[:, :] = gxs
        stuck = rod_step_grad(x, gx, a, c, d, e, P, h, gh, W)
        if stuck == 1:
            return h, 1
        w_b = x[1]
        if w_b == w_a:
            break
        den = w_b - w_a
        ratio = (w_target - w_a) / den
        h_new = h_a + (h - h_a) * ratio
        for j in range(k):
            g_ratio = ((gw_target[j] - gw_a[j]) * den - (w_target - w_a) * (gx[1, j] - gw_a[j])) / (den * den)
            g_new = gh_a[j] + (gh[j] - gh_a[j]) * ratio + (h - h_a) * g_ratio
            gh_a[j] = gh[j]
            gw_a[j] = gx[1, j]
            gh[j] = g_new if h_new > 1e-9 else 0.0
        h_a, w_a = h, w_b
        h = h_new if h_new > 1e-9 else 1e-9
    x[:] = xs
    gx[:, :] = gxs
    stuck = rod_step_grad(x, gx, a, c, d, e, P, h, gh, W)
    return h, stuck


@njit(cache=True)
def free_response_grad(a: float, c: float, d: float, e: float, theta0: float, omega0: float, tau: Vec,
                       dt: float, D: Vec, theta_out: Vec, omega_out: Vec, dtheta_out: Vec) -> None:
    """Free response (as :func:`~pipeline.identify.drop_model.free_response_ratios`) and ``d theta``.

    ``D`` (7, k): ``k`` directions in ``(G/I, Cv/I, Cc/I, Cq/I, theta0, omega0, t0)``,
    the response sampled at ``tau = t - t0``; ``dtheta_out`` (n, k) receives the
    angle's derivative along each.

    Notes
    -----
    Kept as one function: the compiled RK4 loop of the state and its sensitivities, step by step
    with the Karnopp stick-slip switch between them; the drop fit calls it at every Jacobian, and
    splitting the loop would hand numba arrays across calls at every step.
    """
    n = tau.size
    k = D.shape[1]
    P = D[0:4]
    x = np.zeros(2)
    xs = np.zeros(2)
    gx = np.zeros((2, k))
    gxs = np.zeros((2, k))
    W = np.zeros((12, k))
    tmp = np.zeros((2, k))
    gh = np.zeros(k)
    zero = np.zeros(k)
    g_tau = -D[6]
    x[0] = theta0
    x[1] = omega0
    gx[0, :] = D[4]
    gx[1, :] = D[5]
    i = 0
    while i < n and tau[i] <= 0.0:
        theta_out[i] = theta0
        omega_out[i] = omega0
        dtheta_out[i, :] = D[4]
        i += 1
    t_a = 0.0
    g_ta = np.zeros(k)
    th0 = x[0]
    om0 = x[1]
    g_th0 = gx[0].copy()
    g_om0 = gx[1].copy()
    acc = 0.0
    g_acc = np.zeros(k)
    g_tgt = np.zeros(k)
    while i < n:
        w = x[1]
        h = dt
        stuck = 0
        if w * acc < 0.0 and -w / acc < 1.5 * dt:
            margin = 1e-2 * dt * abs(acc)
            sa = 1.0 if acc > 0.0 else -1.0
            target = margin if w > 0.0 else -margin
            st = 1.0 if w > 0.0 else -1.0
            for j in range(k):
                g_tgt[j] = st * 1e-2 * dt * sa * g_acc[j]
            h_guess = (target - w) / acc
            for j in range(k):
                gh[j] = ((g_tgt[j] - gx[1, j]) * acc - (target - w) * g_acc[j]) / (acc * acc)
            h, stuck = _step_to_rate_grad(x, gx, a, c, d, e, P, target, g_tgt, h_guess, gh, xs, gxs, W, tmp)
            if stuck == 0 and x[1] * w > 0.0:
                stuck = rod_step_grad(x, gx, a, c, d, e, P, 1e-2 * dt, zero, W)
                h = h + 1e-2 * dt
        else:
            for j in range(k):
                gh[j] = 0.0
            stuck = rod_step_grad(x, gx, a, c, d, e, P, dt, zero, W)
        t_b = t_a + h
        th1 = x[0]
        om1 = x[1]
        acc = (om1 - om0) / h
        for j in range(k):
            g_acc[j] = ((gx[1, j] - g_om0[j]) * h - (om1 - om0) * gh[j]) / (h * h)
        while i < n and tau[i] <= t_b:
            s = (tau[i] - t_a) / h
            s2 = s * s
            s3 = s2 * s
            h00, h10, h01, h11 = 2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s, 3.0 * s2 - 2.0 * s3, s3 - s2
            theta_out[i] = h00 * th0 + h10 * h * om0 + h01 * th1 + h11 * h * om1
            omega_out[i] = (1.0 - s) * om0 + s * om1
            dth_ds = ((6.0 * s2 - 6.0 * s) * th0 + (3.0 * s2 - 4.0 * s + 1.0) * h * om0
                      + (6.0 * s - 6.0 * s2) * th1 + (3.0 * s2 - 2.0 * s) * h * om1)
            for j in range(k):
                g_s = ((g_tau[j] - g_ta[j]) * h - (tau[i] - t_a) * gh[j]) / (h * h)
                dtheta_out[i, j] = (h00 * g_th0[j] + h10 * (gh[j] * om0 + h * g_om0[j]) + h01 * gx[0, j]
                                    + h11 * (gh[j] * om1 + h * gx[1, j]) + dth_ds * g_s)
            i += 1
        if stuck == 1:
            while i < n:
                theta_out[i] = th1
                omega_out[i] = 0.0
                dtheta_out[i, :] = gx[0]
                i += 1
        th0 = th1
        om0 = om1
        for j in range(k):
            g_th0[j] = gx[0, j]
            g_om0[j] = gx[1, j]
            g_ta[j] = g_ta[j] + gh[j]
        t_a = t_b
