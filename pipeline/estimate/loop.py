"""The estimator the firmware runs: steady-state gains at the controller rate.

With constant ``F``, ``Q``, ``R`` the Kalman gain converges to the solution of
the discrete algebraic Riccati equation, so the firmware needs no covariance
arithmetic, only the fixed-gain recursion (what
:func:`pipeline.control.controller.controller_update` does every period)::

    x_pred = F x + B w;    x = x_pred + K (z - x_pred[0])

:func:`fixed_gains` gives ``F``, ``B``, ``K`` for the estimator that
``control.estimator`` names (``kalman``: kinematic; ``kalman_model``:
model-aided), with the noise intensities of ``params.estimate``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg
from numba import njit

from pipeline.errors import UserError
from pipeline.estimate.models import H, StateSpace, from_params
from pipeline.model.params import Params

ESTIMATOR_KINDS = {"kalman": "kinematic", "kalman_model": "model"}


def steady_state(model: StateSpace) -> dict[str, np.ndarray]:
    """Steady-state Kalman gain and covariances (discrete Riccati equation).

    Returns ``K`` (3,), ``P_pred`` and ``P_filt`` (3, 3): the covariance before
    and after a measurement update.
    """
    Hm = H.reshape(1, 3)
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


def fixed_gains(params: Params, kind: str | None = None) -> dict[str, Any]:
    """Fixed-gain estimator at the controller rate ``control.rate_hz``.

    Parameters
    ----------
    params : Params
        ``estimate`` (noise intensities), ``sensor`` (ADC step), ``control.rate_hz``.
    kind : {"kinematic", "model"}, optional
        Default: the one ``control.estimator`` selects.

    Returns
    -------
    dict with ``F`` (3x3 nested list), ``B``, ``K`` (lists of 3 floats), ``ts`` [s],
    ``kind``, the noise intensities, ``R`` [rad^2] and the steady-state standard
    deviations ``std_filt`` of ``(theta, thd, a)`` [rad, rad/s, rad/s^2].
    """
    kind = kind_of(params) if kind is None else kind
    model = from_params(params, kind)
    ss = steady_state(model)
    est = params.estimate
    noise = ({"jerk_psd": est.jerk_psd} if kind == "kinematic"
             else {"bias_psd": est.bias_psd, "accel_psd": est.accel_psd})
    return {
        "kind": kind,
        "ts": model.ts,
        "rate_hz": params.control.rate_hz,
        "F": model.F.tolist(),
        "B": model.B.tolist(),
        "K": ss["K"].tolist(),
        "R": model.R,
        **noise,
        "std_filt": np.sqrt(np.diag(ss["P_filt"])).tolist(),
    }


@njit(cache=True)
def _fixed_gain(F, B, K, z, w, x0, out):
    x = x0.copy()
    for k in range(z.shape[0]):
        xp = F @ x + (B * w[k - 1] if k > 0 else np.zeros(3))
        x = xp + K * (z[k] - xp[0])
        out[k] = x


def fixed_gain_filter(gains: dict[str, Any], z: np.ndarray, *, w: np.ndarray | None = None,
                      x0: np.ndarray | None = None) -> np.ndarray:
    """Run the fixed-gain recursion over measured angles ``z`` [rad] (no missing samples).

    ``w[k]`` is the known input applied over ``[t_k, t_{k+1}]``; ``x0`` defaults
    to the first angle, at rest (as :func:`~pipeline.control.controller.controller_reset`).
    Returns ``(n, 3)`` estimates.
    """
    z = np.ascontiguousarray(z, dtype=float)
    if not np.all(np.isfinite(z)):
        raise UserError("the fixed-gain recursion needs every sample (the firmware reads its own ADC)")
    w = np.zeros_like(z) if w is None else np.ascontiguousarray(w, dtype=float)
    x0 = np.array([z[0], 0.0, 0.0]) if x0 is None else np.asarray(x0, float)
    out = np.empty((z.size, 3))
    _fixed_gain(np.asarray(gains["F"], float), np.asarray(gains["B"], float),
                np.asarray(gains["K"], float), z, w, x0, out)
    return out
