"""Kalman filter and Rauch-Tung-Striebel smoother for the 3-state angle models.

The recursions are filterpy's (``KalmanFilter.predict``/``update`` and
``rts_smoother``), compiled with numba because filterpy's Python loop costs
tens of microseconds a step (benchmarks/bench_estimate.py); ``tests/estimate/test_kalman.py`` checks them against
filterpy on the same data. Missing samples (frames lost on the link) are
predicted through, never filled in: their innovation is not formed and they
add nothing to the likelihood.

Conventions: sample ``k`` is predicted from ``k - 1`` with the input
``w[k - 1]`` (the acceleration applied over ``[t_{k-1}, t_k]``, zero-order
hold; less the friction estimate at the rate estimate of ``k - 1`` if the
model carries one), then updated with ``z[k]``; sample 0 is updated from the prior.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import llvmlite.ir as ir
import numpy as np
from numba import njit, types
from numba.extending import intrinsic

from pipeline.estimate.models import StateSpace


@dataclass(frozen=True)
class Estimates:
    """State estimates on the sample grid; ``x[:, i]`` is ``(theta, thd, a)[i]``."""

    x: np.ndarray          # (n, 3) filtered (causal) or smoothed means
    P: np.ndarray          # (n, 3, 3) their covariances
    log_likelihood: float  # sum over scored samples of log N(innovation; 0, S)
    n_scored: int
    w: np.ndarray          # (n,) input applied over [t_k, t_k+1] [rad/s^2] (friction included)

    @property
    def std(self) -> np.ndarray:
        """``(n, 3)`` standard deviations."""
        return np.sqrt(np.maximum(np.diagonal(self.P, axis1=1, axis2=2), 0.0))


@intrinsic
def _fma(typingctx, a, b, c):
    """``a * b + c`` rounded once (LLVM's ``llvm.fma``: one instruction where the CPU has it)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
        return builder.call(fn, args)

    return sig, codegen


# The filter's 3 x 3 products, written out. numba hands ``A @ B`` on arrays to BLAS, whose call
# costs more than the nine fused multiply-adds it does: the filter spent a microsecond and a half a
# sample in the calls. These give what the BLAS gave, bit for bit (tests/estimate/test_kalman.py
# checks them against numba's ``@`` on this machine): a matrix product's element is the fused
# multiply-adds over k in order from +0 (``dgemm``), a matrix-vector product's
# ``fma(a2, x2, fma(a0, x0, a1 x1))`` (``dgemv``), and either result is added to the +0 the
# BLAS clears its output to (a zero comes out +0).
@njit(inline="always")
def _gemm_element(a0, a1, a2, b0, b1, b2):
    return _fma(a2, b2, _fma(a1, b1, _fma(a0, b0, 0.0))) + 0.0


@njit(inline="always")
def _gemv_element(a0, a1, a2, x0, x1, x2):
    return _fma(a2, x2, _fma(a0, x0, a1 * x1)) + 0.0


@njit(inline="always")
def _matmul(A, B, out):
    """``out = A @ B`` (3 x 3)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = _gemm_element(A[i, 0], A[i, 1], A[i, 2], B[0, j], B[1, j], B[2, j])


@njit(inline="always")
def _matmul_t_plus(A, B, C, out):
    """``out = A @ B.T + C`` (3 x 3)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = _gemm_element(A[i, 0], A[i, 1], A[i, 2], B[j, 0], B[j, 1], B[j, 2]) + C[i, j]


@njit(cache=True)
def _filter(F, B, Q, R, z, measured, scored, w, fr, x0, P0, xf, Pf, xp, Pp, w_used):
    n = z.shape[0]
    x = x0.copy()
    P = P0.copy()
    ll = 0.0
    xn = np.empty(3)
    K = np.empty(3)
    T = np.empty((3, 3))
    IKH = np.eye(3)
    KRK = np.empty((3, 3))
    for k in range(n):
        if k > 0:
            # predict: x = F x + B w[k-1]; P = F P F' + Q
            u = w_used[k - 1]
            for i in range(3):
                xn[i] = _gemv_element(F[i, 0], F[i, 1], F[i, 2], x[0], x[1], x[2]) + B[i] * u
            x[:] = xn
            _matmul(F, P, T)
            _matmul_t_plus(T, F, Q, P)
        xp[k] = x
        Pp[k] = P
        if measured[k]:
            S = P[0, 0] + R
            y = z[k] - x[0]
            for i in range(3):
                K[i] = P[i, 0] / S
                x[i] = x[i] + K[i] * y
            # Joseph form, as filterpy's update: (I - K H) P (I - K H)' + K R K'
            IKH[0, 0] = 1.0 - K[0]
            IKH[1, 0] = 0.0 - K[1]
            IKH[2, 0] = 0.0 - K[2]
            for i in range(3):
                for j in range(3):
                    KRK[i, j] = R * (K[i] * K[j])
            _matmul(IKH, P, T)
            _matmul_t_plus(T, IKH, KRK, P)
            if scored[k]:
                ll += -0.5 * (math.log(2.0 * math.pi * S) + y * y / S)
        xf[k] = x
        Pf[k] = P
        # input over [t_k, t_k+1]: the known acceleration less the friction estimate
        # -(sgn(thd) (Cv |thd| + Cc) + Cq thd |thd|) / I_rod at the current rate estimate
        # (paper eq. 8 plus the quadratic drag; fr[2] = 0 gives eq. 8 bit for bit)
        thd = x[1]
        f = 0.0
        if thd > 0.0:
            f = (fr[0] + fr[2] * thd) * thd + fr[1]
        elif thd < 0.0:
            f = (fr[0] - fr[2] * thd) * thd - fr[1]
        w_used[k] = w[k] - f
    return ll


@njit(cache=True)
def _smooth(F, xf, Pf, xp, Pp, xs, Ps):
    n = xf.shape[0]
    xs[n - 1] = xf[n - 1]
    Ps[n - 1] = Pf[n - 1]
    for k in range(n - 2, -1, -1):
        C = Pf[k] @ F.T @ np.linalg.inv(Pp[k + 1])
        xs[k] = xf[k] + C @ (xs[k + 1] - xp[k + 1])
        Ps[k] = Pf[k] + C @ (Ps[k + 1] - Pp[k + 1]) @ C.T


def _inputs(model: StateSpace, z: np.ndarray, measured: np.ndarray | None, w: np.ndarray | None,
            x0: np.ndarray | None, P0: np.ndarray | None):
    # writable as well as contiguous: numba compiles a read-only array (a pandas column's, say) as
    # another type, a second specialisation of the filter (seconds of compilation per process)
    z = np.require(z, dtype=float, requirements=["C", "W"])
    n = z.shape[0]
    measured = np.isfinite(z) if measured is None else np.asarray(measured, bool) & np.isfinite(z)
    w = np.zeros(n) if w is None else np.require(w, dtype=float, requirements=["C", "W"])
    if w.shape != (n,) or measured.shape != (n,):
        raise ValueError("z, measured and w must have the same length")
    if x0 is None:
        first = np.flatnonzero(measured)
        x0 = np.array([z[first[0]] if first.size else 0.0, 0.0, 0.0])
    if P0 is None:
        P0 = default_prior(model)
    return (z, np.ascontiguousarray(measured), w, np.asarray(x0, float).copy(),
            np.require(P0, dtype=float, requirements=["C", "W"]))


def default_prior(model: StateSpace) -> np.ndarray:
    """Prior covariance of a record that starts with the rod held (docs/model.md sections 3-4).

    Angle: the ADC's noise; rate: 1 rad/s; third state: 20 rad/s^2 for the
    kinematic filter (gravity, ``G / I_arm = 8``, plus both motors' stall torque,
    5.8) and 2 rad/s^2 for the model-aided disturbance (Coulomb friction
    ``Cc / I_arm = 0.45`` with a margin), all 1 sigma.
    """
    a_std = 20.0 if model.kind == "kinematic" else 2.0
    return np.diag([model.R, 1.0, a_std**2])


def _run(model, z, measured, w, x0, P0, scored=None):
    z, measured, w, x0, P0 = _inputs(model, z, measured, w, x0, P0)
    scored = measured if scored is None else np.ascontiguousarray(scored, bool) & measured
    n = z.shape[0]
    xf, xp = np.empty((n, 3)), np.empty((n, 3))
    Pf, Pp = np.empty((n, 3, 3)), np.empty((n, 3, 3))
    w_used = np.empty(n)
    fr = np.zeros(3)
    fr[:len(model.friction)] = model.friction
    ll = _filter(model.F, model.B, model.Q, model.R, z, measured, scored, w, fr, x0, P0,
                 xf, Pf, xp, Pp, w_used)
    return xf, Pf, xp, Pp, ll, int(scored.sum()), w_used


def kalman_filter(model: StateSpace, z: np.ndarray, *, measured: np.ndarray | None = None,
                  w: np.ndarray | None = None, x0: np.ndarray | None = None,
                  P0: np.ndarray | None = None) -> Estimates:
    """Causal estimates (what firmware can compute) of ``(theta, thd, a)``.

    Parameters
    ----------
    model : StateSpace
    z : (n,) measured angle [rad] on a regular grid of period ``model.ts``; NaN = missing
    measured : (n,) bool, optional
        False marks a missing sample (also implied by NaN in ``z``).
    w : (n,) known input acceleration [rad/s^2] (model-aided filter); default zero.
        The model's friction estimate at the current rate estimate is subtracted.
    x0, P0 : prior mean and covariance; default the first measured angle, at rest,
        with :func:`default_prior`.
    """
    xf, Pf, _, _, ll, nm, wu = _run(model, z, measured, w, x0, P0)
    return Estimates(xf, Pf, ll, nm, wu)


def rts_smoother(model: StateSpace, z: np.ndarray, *, measured: np.ndarray | None = None,
                 w: np.ndarray | None = None, x0: np.ndarray | None = None,
                 P0: np.ndarray | None = None) -> tuple[Estimates, Estimates]:
    """Causal and smoothed (Rauch-Tung-Striebel) estimates; arguments as :func:`kalman_filter`.

    The smoother uses the input sequence the causal pass applied.
    """
    xf, Pf, xp, Pp, ll, nm, wu = _run(model, z, measured, w, x0, P0)
    xs, Ps = np.empty_like(xf), np.empty_like(Pf)
    if xf.shape[0]:
        _smooth(model.F, xf, Pf, xp, Pp, xs, Ps)
    return Estimates(xf, Pf, ll, nm, wu), Estimates(xs, Ps, ll, nm, wu)


def log_likelihood(model: StateSpace, z: np.ndarray, *, measured: np.ndarray | None = None,
                   w: np.ndarray | None = None, scored: np.ndarray | None = None) -> float:
    """Innovation log-likelihood of the recording under ``model`` (for tuning).

    ``scored`` (bool) limits the sum to some samples; all measured ones by default.
    """
    return _run(model, z, measured, w, None, None, scored)[4]
