"""Rigid-body dynamics of the 2-RWP with DC motors and Karnopp friction.

State ``x = (theta, thd, ad, bd)``: rod angle from upright [rad], its rate
[rad/s], and the two wheels' speeds *relative to the rod* [rad/s] (what a
motor shaft turns at). Both readings of docs/model.md section 2 share one
right-hand side,

    I_rod thdd = G sin(theta) - T_fr(thd) - k1 T1 - k2 T2
    T_fr = sgn(thd) (Cv |thd| + Cq thd^2 + Cc)        (docs/model.md section 3)
    J1 (thdd + add) = T1,   J2 (thdd + bdd) = T2       (paper eqs. 2-3)

with ``(I_rod, k1, k2) = (I_arm, 1, 1)`` for ``lagrange`` and
``(m_p l^2/12, I^O_zw1/J1, I^O_zw2/J2)`` for ``paper`` (its eq. 1 solved
with eqs. 2-3; the erratum). ``T1``, ``T2`` are the net torques motor and
bearing put on each wheel (paper eqs. 4-5 plus drag ``b``).

The numeric parameters travel as one float array (indices below) so that the
same compiled code runs one trajectory or a batch; :func:`plant_vector`
builds it from :class:`~pipeline.model.params.Params`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pipeline._jitcache import kernel
from pipeline.model.params import Params

# Plant parameter vector layout.
I_ROD, K1, K2, G, CV, CC, J1, J2 = 0, 1, 2, 3, 4, 5, 6, 7
KT1, KV1, RA1, B1, KT2, KV2, RA2, B2 = 8, 9, 10, 11, 12, 13, 14, 15
ADC_Q, ADC_C0, ADC_NCODES, ADC_NOISE = 16, 17, 18, 19
CQ = 20               # quadratic (aerodynamic) drag [N m s^2/rad^2], torque Cq thd |thd|
NP = 21


def plant_vector(params: Params, model: str | None = None, wheels: str = "free") -> NDArray[np.float64]:
    """Pack the plant (truth) parameters into the simulator's float array.

    Parameters
    ----------
    params : Params
    model : {"lagrange", "paper"}, optional
        Reading of the equations of motion; default ``params.sim.model``.
    wheels : {"free", "locked"}
        ``locked`` makes the wheels turn with the rod (a drop-test hypothesis,
        docs/model.md section 3): the rod's inertia is then ``I_eq`` and the motors
        act on nothing.
    """
    pl, fr, mo, se = params.plant, params.friction, params.motor, params.sensor
    model = model or params.sim.model
    p = np.zeros(NP)
    if wheels == "locked":
        p[I_ROD], p[K1], p[K2] = pl.I_eq, 0.0, 0.0
    else:
        p[I_ROD], p[K1], p[K2] = pl.rod_constants(model)
    p[G], p[CV], p[CC], p[J1], p[J2] = pl.G, fr.Cv, fr.Cc, pl.J1, pl.J2
    p[KT1], p[KV1], p[RA1], p[B1] = mo.Kt, mo.Kv, mo.Ra, mo.b
    p[KT2], p[KV2], p[RA2], p[B2] = mo.Kt, mo.Kv, mo.Ra, mo.b
    p[ADC_Q], p[ADC_C0] = se.rad_per_count, se.upright_counts
    p[ADC_NCODES], p[ADC_NOISE] = 2.0**se.adc_bits, se.noise_counts
    p[CQ] = fr.Cq
    return p


@kernel
def wheel_torques(ad: float, bd: float, v1: float, v2: float, d1: float, d2: float,
                  p: NDArray[np.float64]) -> tuple[float, float]:
    """Net torques on the wheels [N m] (paper eqs. 4-5 plus drag ``b``).

    ``d1``, ``d2`` are 1 for a driven motor, 0 for an open circuit (no
    current: only bearing drag couples wheel and rod).
    """
    t1 = d1 * (p[KT1] / p[RA1]) * (v1 - p[KV1] * ad) - p[B1] * ad
    t2 = d2 * (p[KT2] / p[RA2]) * (v2 - p[KV2] * bd) - p[B2] * bd
    return t1, t2


@kernel
def other_torque(theta: float, t1: float, t2: float, p: NDArray[np.float64]) -> float:
    """Torque on the rod from gravity and the motors' reactions, friction excluded [N m]."""
    torque: float = p[G] * math.sin(theta) - p[K1] * t1 - p[K2] * t2
    return torque


@kernel
def rhs(theta: float, thd: float, ad: float, bd: float, v1: float, v2: float, d1: float, d2: float,
        p: NDArray[np.float64], stuck: bool) -> tuple[float, float, float, float]:
    """Time derivative of the state; ``stuck`` holds the rod (Karnopp stick zone)."""
    t1, t2 = wheel_torques(ad, bd, v1, v2, d1, d2, p)
    if stuck:
        thd = 0.0
        thdd = 0.0
    else:
        fr = 0.0
        if thd > 0.0:
            fr = (p[CV] + p[CQ] * thd) * thd + p[CC]
        elif thd < 0.0:
            fr = (p[CV] - p[CQ] * thd) * thd - p[CC]
        thdd = (other_torque(theta, t1, t2, p) - fr) / p[I_ROD]
    return thd, thdd, t1 / p[J1] - thdd, t2 / p[J2] - thdd


@kernel
def _sgn(v: float) -> float:
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


@kernel
def step(x: NDArray[np.float64], v1: float, v2: float, d1: float, d2: float, p: NDArray[np.float64], dt: float) -> int:
    """Advance the state ``x`` (modified in place) by one RK4 step of ``dt``.

    Karnopp friction (docs/model.md section 3): the rod sticks when its speed is
    below one step's velocity change ``(Cc + |other|) dt / I_rod`` or crosses
    zero within the step (at any RK4 stage), provided the other torques on it
    are at most ``Cc``. Returns 1 if the rod is stuck after the step.
    """
    th, thd, ad, bd = x[0], x[1], x[2], x[3]
    t1, t2 = wheel_torques(ad, bd, v1, v2, d1, d2, p)
    other = other_torque(th, t1, t2, p)
    cc = p[CC]
    stick_now = abs(thd) < (cc + abs(other)) * dt / p[I_ROD] and abs(other) <= cc
    h = 0.5 * dt
    a1, a2, a3, a4 = rhs(th, thd, ad, bd, v1, v2, d1, d2, p, stick_now)
    b1, b2, b3, b4 = rhs(th + h * a1, thd + h * a2, ad + h * a3, bd + h * a4, v1, v2, d1, d2, p, stick_now)
    c1, c2, c3, c4 = rhs(th + h * b1, thd + h * b2, ad + h * b3, bd + h * b4, v1, v2, d1, d2, p, stick_now)
    e1, e2, e3, e4 = rhs(th + dt * c1, thd + dt * c2, ad + dt * c3, bd + dt * c4, v1, v2, d1, d2, p, stick_now)
    k = dt / 6.0
    x[2] = ad + k * (a3 + 2.0 * b3 + 2.0 * c3 + e3)
    x[3] = bd + k * (a4 + 2.0 * b4 + 2.0 * c4 + e4)
    if stick_now:
        x[1] = 0.0
        return 1
    x[0] = th + k * (a1 + 2.0 * b1 + 2.0 * c1 + e1)
    x[1] = thd + k * (a2 + 2.0 * b2 + 2.0 * c2 + e2)
    s0 = _sgn(thd)
    if s0 != 0.0 and (_sgn(b1) == -s0 or _sgn(c1) == -s0 or _sgn(e1) == -s0 or _sgn(x[1]) == -s0):
        n1, n2 = wheel_torques(x[2], x[3], v1, v2, d1, d2, p)
        if abs(other_torque(x[0], n1, n2, p)) <= cc:
            x[1] = 0.0
            return 1
    return 0


@kernel
def theta_ddot(x: NDArray[np.float64], v1: float, v2: float, d1: float, d2: float, p: NDArray[np.float64]) -> float:
    """The rod's acceleration at state ``x`` under held voltages [rad/s^2]."""
    t1, t2 = wheel_torques(x[2], x[3], v1, v2, d1, d2, p)
    other = other_torque(x[0], t1, t2, p)
    if x[1] == 0.0 and abs(other) <= p[CC]:
        return 0.0
    return rhs(x[0], x[1], x[2], x[3], v1, v2, d1, d2, p, False)[1]


def angular_momentum(x: ArrayLike, params: Params) -> NDArray[np.float64]:
    """Angular momentum about the pivot ``I_eq thd + J1 ad + J2 bd`` [N m s] (lagrange)."""
    pl = params.plant
    x = np.asarray(x)
    momentum: NDArray[np.float64] = pl.I_eq * x[..., 1] + pl.J1 * x[..., 2] + pl.J2 * x[..., 3]
    return momentum


def mechanical_energy(x: ArrayLike, params: Params) -> NDArray[np.float64]:
    """Kinetic plus potential energy of the lagrange model [J] (docs/model.md section 2)."""
    pl = params.plant
    x = np.asarray(x)
    th, thd, ad, bd = x[..., 0], x[..., 1], x[..., 2], x[..., 3]
    energy: NDArray[np.float64] = (0.5 * pl.I_arm * thd**2 + 0.5 * pl.J1 * (thd + ad) ** 2
            + 0.5 * pl.J2 * (thd + bd) ** 2 + pl.G * np.cos(th))
    return energy
