"""The estimator the firmware runs: steady-state gains at the controller rate.

With constant ``F``, ``Q``, ``R`` the Kalman gain converges to the solution of
the discrete algebraic Riccati equation, so the firmware needs no covariance
arithmetic, only the fixed-gain recursion (what
:func:`pipeline.control.controller.controller_update` does every period)::

    x_pred = F x + B w - friction;    r = z - x_pred[0];    x = x_pred + K dz(r)

The ADC code says only that the angle lies inside its cell, ``|theta - z| <= q/2``.
A linear update (``dz(r) = r``) pulls the estimate to the cell's centre at
every sample, which is wrong whenever the rod moves slowly or rests inside a
cell (the quantisation error is then a constant, not white noise). With
``estimate.deadzone`` the update corrects only by how far the prediction lies
outside the cell, ``dz(r) = r -+ q/2`` beyond the edges and 0 inside, so the
model-aided prediction carries the angle between code changes and the law
can see it finer than one code (``estimate.law_uses_estimate``). Between
code changes the prediction is all there is, so for the model-aided filter it
includes the pivot's Karnopp friction (paper eq. 8 with the stick zone of
docs/model.md section 3, ``estimate.friction_in_prediction``): without it the
estimate glides on to zero while the real rod sticks a few tenths of a degree
short, and the law, seeing zero, stops pushing.

:func:`fixed_gains` gives ``F``, ``B``, ``K`` for the estimator that
``control.estimator`` names (``kalman``: kinematic; ``kalman_model``:
model-aided), with the noise intensities of ``params.estimate``.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import scipy.linalg
from numba import njit
from threadpoolctl import ThreadpoolController

from pipeline.control.controller import KF_B, KF_CC, KF_CQ, KF_CV, KF_DZ, KF_F, KF_K, NC, TS, kf_predict
from pipeline.errors import UserError
from pipeline.estimate.gains import EstimatorGains
from pipeline.estimate.models import H, StateSpace, friction_on_rod, from_params
from pipeline.model.params import Params

ESTIMATOR_KINDS = {"kalman": "kinematic", "kalman_model": "model"}


@functools.cache
def _blas() -> ThreadpoolController:
    """This process's BLAS libraries, found once (finding them costs milliseconds, a limit on them nothing)."""
    return ThreadpoolController()


def steady_state(model: StateSpace) -> dict[str, np.ndarray]:
    """Steady-state Kalman gain and covariances (discrete Riccati equation).

    Returns ``K`` (3,), ``P_pred`` and ``P_filt`` (3, 3): the covariance before
    and after a measurement update.
    """
    Hm = H.reshape(1, 3)
    # A 3-state Riccati solve is microseconds of arithmetic on one BLAS thread; handed to a pool of
    # them on a shared machine it costs tens of milliseconds of CPU waiting for the others.
    with _blas().limit(limits=1, user_api="blas"):
        P = scipy.linalg.solve_discrete_are(model.F.T, Hm.T, model.Q, np.array([[model.R]]))
    P = (P + P.T) / 2
    S = P[0, 0] + model.R
    K = P[:, 0] / S
    IKH = np.eye(3) - np.outer(K, H)
    return {"K": K, "P_pred": P, "P_filt": IKH @ P}


def kind_of(params: Params, estimator: str | None = None) -> str:
    """Model kind of ``estimator`` (default ``control.estimator``; ``fd`` means kinematic)."""
    estimator = params.control.estimator if estimator is None else estimator
    if estimator == "fd":
        return "kinematic"
    if estimator not in ESTIMATOR_KINDS:
        raise UserError(f"estimator {estimator!r}: must be one of fd, {', '.join(ESTIMATOR_KINDS)}")
    return ESTIMATOR_KINDS[estimator]


def fixed_gains(params: Params, kind: str | None = None, *, loop_only: bool = False) -> EstimatorGains:
    """Fixed-gain estimator at the controller rate ``control.rate_hz``.

    The gain ``K`` is the steady-state Kalman gain of the model with the
    measurement variance the loop's update assumes: ``q^2/12`` (plus measured
    noise) for the linear update, times ``estimate.edge_var_ratio`` with the
    dead-zone update (the code's cell edge is known better than a white-noise
    reading of the cell's centre). ``K_linear`` is always the plain Kalman gain.

    Parameters
    ----------
    params : Params
        ``estimate`` (noise intensities, update rule), ``sensor`` (ADC step),
        ``control.rate_hz``.
    kind : {"kinematic", "model"}, optional
        Default: the one ``control.estimator`` selects.
    loop_only : bool
        Only what the loop runs on (``F``, ``B``, ``K``, dead zone, friction): one
        Riccati solve, not two; ``K_linear`` and ``std_filt`` are left out (the tuner's
        candidates).

    Returns
    -------
    EstimatorGains
        ``F``, ``B``, ``K``; the dead zone (half an ADC step, or 0), whether the law reads the
        estimate, the friction in the prediction, ``ts``, the variances and noise intensities;
        ``K_linear`` and ``std_filt`` unless ``loop_only``.
    """
    kind = kind_of(params) if kind is None else kind
    model = from_params(params, kind)
    est = params.estimate
    r_update = model.R * est.edge_var_ratio if est.deadzone else model.R
    loop = steady_state(dataclasses.replace(model, R=r_update))
    linear = None if loop_only else (steady_state(model) if est.deadzone else loop)
    noise = ({"jerk_psd": est.jerk_psd} if kind == "kinematic"
             else {"bias_psd": est.bias_psd, "accel_psd": est.accel_psd})
    linear_out = {} if linear is None else {
        "K_linear": _vector(linear["K"]), "std_filt": _vector(np.sqrt(np.diag(linear["P_filt"])))}
    friction = (_vector(friction_on_rod(params)) if kind == "model" and est.friction_in_prediction
                else (0.0, 0.0, 0.0))
    return EstimatorGains(
        kind=kind, ts=float(model.ts), rate_hz=float(params.control.rate_hz),
        F=tuple(_vector(row) for row in model.F),  # type: ignore[arg-type]
        B=_vector(model.B), K=_vector(loop["K"]),
        deadzone_rad=params.sensor.rad_per_count / 2 if est.deadzone else 0.0,
        law_uses_estimate=bool(est.law_uses_estimate), friction=friction,
        R=float(model.R), R_update=float(r_update), **noise, **linear_out)


def _vector(values) -> tuple[float, float, float]:
    a, b, c = (float(v) for v in values)
    return a, b, c


@njit(cache=True)
def _fixed_gain(c, z, w, x0, out):
    x = x0.copy()
    dz = c[KF_DZ]
    for k in range(z.shape[0]):
        if k == 0:
            # the first period predicts from the held start with no input, as the loop does
            p0, p1, p2 = kf_predict(c, x[0], x[1], x[2], 0.0)
        else:
            p0, p1, p2 = kf_predict(c, x[0], x[1], x[2], w[k - 1])
        r = z[k] - p0
        if dz > 0.0:
            r = r - dz if r > dz else (r + dz if r < -dz else 0.0)
        x[0] = p0 + c[KF_K] * r
        x[1] = p1 + c[KF_K + 1] * r
        x[2] = p2 + c[KF_K + 2] * r
        out[k] = x


def gain_vector(gains: EstimatorGains, *, linear: bool = False) -> np.ndarray:
    """The estimator slots of a controller vector (what the loop reads) filled from ``gains``."""
    if linear and gains.K_linear is None:
        raise ValueError("gains computed loop_only have no K_linear")
    c = np.zeros(NC)
    c[KF_F:KF_F + 9] = np.asarray(gains.F, float).ravel()
    c[KF_B:KF_B + 3] = np.asarray(gains.B, float)
    c[KF_K:KF_K + 3] = np.asarray(gains.K_linear if linear else gains.K, float)
    c[TS] = gains.ts
    if not linear:
        c[KF_DZ] = gains.deadzone_rad
        c[KF_CV], c[KF_CC], c[KF_CQ] = gains.friction
    return c


def fixed_gain_filter(gains: EstimatorGains, z: np.ndarray, *, w: np.ndarray | None = None,
                      x0: np.ndarray | None = None, linear: bool = False) -> np.ndarray:
    """Run the loop's recursion over measured angles ``z`` [rad] (no missing samples).

    ``w[k]`` is the known input applied over ``[t_k, t_{k+1}]``; ``x0`` defaults
    to the first angle, at rest (as :func:`~pipeline.control.controller.controller_reset`).
    ``linear`` uses ``K_linear`` without the dead zone or friction (the plain
    steady-state Kalman filter). Returns ``(n, 3)`` estimates.
    """
    z = np.ascontiguousarray(z, dtype=float)
    if not np.all(np.isfinite(z)):
        raise UserError("the fixed-gain recursion needs every sample (the firmware reads its own ADC)")
    w = np.zeros_like(z) if w is None else np.ascontiguousarray(w, dtype=float)
    x0 = np.array([z[0], 0.0, 0.0]) if x0 is None else np.asarray(x0, float)
    out = np.empty((z.size, 3))
    _fixed_gain(gain_vector(gains, linear=linear), z, w, x0, out)
    return out
