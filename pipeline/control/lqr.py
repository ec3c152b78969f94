"""An LQR law designed on the identified linearisation (docs/model.md section 12).

The rig has no wheel encoders: the law can feed back only the estimator's ``theta`` and
``thd``. It is designed on the *reduced* model: the linearisation about upright
(:func:`pipeline.model.linear.linearise`, inputs the motor voltages) seen through the
firmware's own torque chain (allocation, paper eqs. 2-3 with ``thdd_hat``, eqs. 36-37:
:func:`torque_chain`), with the wheel-speed states dropped. The wheel speeds reach the rod
only through back-EMF and bearing drag, ``k_i (Kt Kv/Ra + b) w_i``; the reduced model treats
them as a disturbance, as the paper's laws do (the firmware cannot add ``Kv w``). With
``thdd_hat`` from the design model the reduced model is the paper's laws' design model
linearised, ``I_eq thdd = G theta - Cv thd - u`` (docs/model.md section 5).

The law is ``u = -K x_r`` with ``x_r = (theta, thd)``, ``K`` minimising
``int (q_theta theta^2 + q_theta_dot thd^2 + r u^2) dt`` (``control.lqr``). Its gains travel
as the TRIAL's first two slots, ``(k_theta, k_theta_dot) = -K``. The design reports the
closed-loop poles on the reduced model, on the full linearisation (the neglected wheel-speed
coupling included) and of the sampled law at ``control.rate_hz``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from pipeline.errors import UserError
from pipeline.model.linear import Linearisation, linearise, zoh
from pipeline.model.params import Params


@dataclass(frozen=True)
class LqrDesign:
    """The design: weights, reduced model, gain, Riccati solution and closed-loop poles."""

    q_theta: float            # [1/rad^2]
    q_theta_dot: float        # [s^2/rad^2]
    r: float                  # [1/(N m)^2]
    A_r: np.ndarray           # (2, 2) reduced model [1/s^2 ...]
    B_r: np.ndarray           # (2, 1) [rad/(s^2 N m)]
    K: np.ndarray             # (1, 2): u = -K x_r [N m/rad, N m s/rad]
    P: np.ndarray             # (2, 2) Riccati solution
    poles: np.ndarray         # eigenvalues of A_r - B_r K [1/s]
    poles_full: np.ndarray    # the law on the full linearisation (wheel speeds not fed back) [1/s]
    radius_sampled: float     # spectral radius of the sampled law on the reduced model (< 1: stable)
    poles_sampled_full: np.ndarray   # the sampled law on the full linearisation, as ln(z) / Ts [1/s]
    stick_band_rad: float     # at rest, Coulomb friction holds the rod anywhere within +- this [rad]
    rate_hz: float
    thdd: str                 # the thdd_hat source the chain assumed
    allocation: str

    def slow_mode_note(self) -> str:
        """What the wheel speeds, fed back by nothing, leave on the full linearisation."""
        fast = min(abs(self.poles.real))
        slow = [z for z in self.poles_full if abs(z.real) < 0.1 * fast]
        if not slow:
            return "no slow mode"
        z = max(slow, key=lambda v: v.real)
        kind = "unstable" if z.real > 0 else "stable"
        return (f"the wheel speeds leave a slow {kind} mode at {z.real:+.3g} 1/s (time constant "
                f"{1 / abs(z.real):.3g} s), against {fast:.3g} 1/s of the rod's poles: without wheel encoders "
                "no law holds the wheels' speed")

    @property
    def gains(self) -> tuple[float, float]:
        """``(k_theta, k_theta_dot) = -K``: the law ``u = k_theta e + k_theta_dot ed`` [N m/rad, N m s/rad]."""
        return float(-self.K[0, 0]), float(-self.K[0, 1])

    def to_dict(self) -> dict[str, Any]:
        def cplx(z: Iterable[complex]) -> list[dict[str, float]]:
            return [{"re": float(v.real), "im": float(v.imag)} for v in sorted(z, key=lambda v: (v.real, v.imag))]

        return {
            "weights": {"q_theta": self.q_theta, "q_theta_dot": self.q_theta_dot, "r": self.r,
                        "units": {"q_theta": "1/rad^2", "q_theta_dot": "s^2/rad^2", "r": "1/(N m)^2"}},
            "design_model": {"A": self.A_r.tolist(), "B": self.B_r.tolist(), "states": ["theta", "theta_dot"],
                             "input": "u, the total wheel demand [N m] (docs/model.md section 5)",
                             "thdd": self.thdd, "allocation": self.allocation},
            "K": self.K.tolist(), "K_units": ["N m/rad", "N m s/rad"], "law": "u = -K (theta, theta_dot)",
            "gains": dict(zip(("k_theta", "k_theta_dot"), self.gains)),
            "P": self.P.tolist(),
            "closed_loop_poles": cplx(self.poles),
            "closed_loop_poles_full": cplx(self.poles_full),
            "sampled": {"rate_hz": self.rate_hz, "spectral_radius": self.radius_sampled,
                        "stable": bool(self.radius_sampled < 1.0),
                        "poles_full_equivalent": cplx(self.poles_sampled_full),
                        "note": "the demand held for one period: the reduced model's spectral radius, and the "
                                "full linearisation's poles as ln(z) / Ts"},
            "slow_mode": self.slow_mode_note(),
            "stick_band_deg": float(np.degrees(self.stick_band_rad)),
            "stick_band_note": "at rest the law's restoring torque is below Coulomb friction within +- this angle: "
                               "the linear law has no friction term, so the rod may park anywhere inside it",
            "feedback": "the estimator's theta and theta_dot; the wheel speeds (no encoders) are not fed back: "
                        "their back-EMF and drag torque on the rod is a disturbance",
        }


def torque_chain(params: Params, lin: Linearisation) -> tuple[np.ndarray, np.ndarray]:
    """The firmware's voltages as a linear map of the state and the demand: ``v = Mx x + Mu u``.

    One control period of :func:`pipeline.control.controller.controller_update` about upright:
    ``thdd_hat`` (the design model's ``(G theta - Cv thd - u) / I_eq`` for ``control.thdd``
    ``model`` or ``estimate``, 0 for ``zero``), the allocation's ``(add_d, bdd_d)``, eqs. 2-3
    and ``V = T Ra/Kt`` (plus ``Kv w`` with ``control.voltage_law: full``).
    """
    from pipeline.control.allocation import CODES, allocate

    pl, mo, co = params.plant, params.motor, params.control
    c1, c2 = pl.wheel_inertias(lin.model)
    add, bdd, d1, d2 = allocate(1.0, c1, c2, CODES[co.allocation], co.weight)   # per unit of u
    thdd_x = np.zeros(4)
    thdd_u = 0.0
    if co.thdd != "zero":
        thdd_x[:2] = np.array([pl.G, -params.friction.Cv]) / pl.I_eq
        thdd_u = -1.0 / pl.I_eq
    ra_kt = mo.Ra / mo.Kt
    Mx = np.zeros((2, 4))
    Mu = np.zeros((2, 1))
    for i, (j, a, d) in enumerate(((pl.J1, add, d1), (pl.J2, bdd, d2))):
        Mx[i] = d * ra_kt * j * thdd_x
        Mu[i, 0] = d * ra_kt * j * (thdd_u + a)
        if co.voltage_law == "full":
            Mx[i, 2 + i] += d * mo.Kv
    return Mx, Mu


def design(params: Params) -> LqrDesign:
    """The LQR of ``control.lqr`` on the reduced model of the linearisation (module docstring)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):   # 2x2 to 6x6 matrices: threads only wait
        return _design(params)


def _design(params: Params) -> LqrDesign:
    from scipy.linalg import solve_continuous_are

    co = params.control
    w = co.lqr
    alloc = co.allocation
    driven = (1.0, 0.0) if alloc == "wheel1" else ((0.0, 1.0) if alloc == "wheel2" else (1.0, 1.0))
    lin = linearise(params, driven=driven)
    Mx, Mu = torque_chain(params, lin)
    A_u = lin.A + lin.B @ Mx           # the plant with the chain closed, input u
    B_u = lin.B @ Mu
    A_r, B_r = A_u[:2, :2], B_u[:2, :]
    Q = np.diag([w.q_theta, w.q_theta_dot])
    R = np.array([[w.r]])
    try:
        P = solve_continuous_are(A_r, B_r, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise UserError(f"control.lqr: no stabilising solution for q_theta = {w.q_theta:g}, "
                        f"q_theta_dot = {w.q_theta_dot:g}, r = {w.r:g} ({exc})") from None
    K = (B_r.T @ P) / w.r
    poles = np.linalg.eigvals(A_r - B_r @ K)
    F = np.zeros((1, 4))
    F[0, :2] = -K[0]                   # u = F x: theta and thd only
    poles_full = np.linalg.eigvals(A_u + B_u @ F)
    # the sampled law: volts computed from the sampled state and held for one period Ts
    ts = 1.0 / co.rate_hz
    V = Mx + Mu @ F
    Ad, Bd = zoh(lin.A, lin.B, ts)
    z_full = np.linalg.eigvals(Ad + Bd @ V).astype(complex)
    Ad2, Bd2 = zoh(lin.A[:2, :2], lin.B[:2, :], ts)
    radius = float(max(abs(np.linalg.eigvals(Ad2 + Bd2 @ V[:, :2]))))
    # at rest (thd = 0) the torque on the rod other than friction is I_rod (A_r - B_r K)[1, 0] theta
    stiffness = -lin.constants["I_rod"] * (A_r - B_r @ K)[1, 0]          # [N m/rad]
    stick = params.friction.Cc / stiffness if stiffness > 0 else float("inf")
    return LqrDesign(w.q_theta, w.q_theta_dot, w.r, A_r, B_r, K, P, poles, poles_full, radius,
                     np.log(z_full) / ts, stick, co.rate_hz, co.thdd, alloc)
