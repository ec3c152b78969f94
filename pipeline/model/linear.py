"""The plant linearised about upright: ``x' = A x + B v``, ``y = C x + D v`` (docs/model.md section 12).

State ``x = (theta, thd, ad, bd)`` [rad, rad/s, rad/s, rad/s] as the simulator's
(:mod:`pipeline.model.plant`), inputs the two motor voltages ``v = (v_alpha, v_beta)`` [V],
output the rod angle [rad]. The operating point is upright and at rest: ``x = 0``, ``v = 0``.

From the right-hand side of docs/model.md section 2.3 with the motor of section 4.1,
``T_i = (Kt/Ra) v_i - (Kt Kv/Ra + b) w_i = km v_i - be w_i``:

    I_rod thdd = G theta - Cv thd - k1 T1 - k2 T2
    add = T1 / J1 - thdd,   bdd = T2 / J2 - thdd

What the linearisation leaves out, by construction: Coulomb friction (``Cc sgn(thd)`` has no
slope at rest; about upright the rod sticks while ``|G sin(theta)| <= Cc``), the quadratic drag
(zero slope at rest), ``sin(theta) - theta`` (``theta^3 / 6``), the voltage clamp and the PWM's
whole counts. An unpowered motor (``driven`` 0, a single-wheel allocation) is an open circuit:
its wheel keeps only the bearing drag ``b``, and its voltage column is zero.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.model.params import Params

STATES = (("theta", "rad", "rod angle from upright, counter-clockwise"),
          ("theta_dot", "rad/s", "rod rate"),
          ("alpha_dot", "rad/s", "wheel 1 speed relative to the rod (its motor shaft)"),
          ("beta_dot", "rad/s", "wheel 2 speed relative to the rod (its motor shaft)"))
INPUTS = (("v_alpha", "V", "motor 1 voltage (the PWM's mean)"),
          ("v_beta", "V", "motor 2 voltage (the PWM's mean)"))
OUTPUTS = (("theta", "rad", "rod angle from upright (what the pot measures)"),)
NEGLECTED = (
    "Coulomb friction Cc sgn(theta_dot): no slope at rest; about upright the rod sticks while "
    "|G sin(theta)| <= Cc",
    "quadratic drag Cq theta_dot |theta_dot|: zero slope at rest",
    "sin(theta) - theta: relative error theta^2 / 6",
    "the voltage clamp (v_max) and the PWM's whole counts",
)


@dataclass(frozen=True)
class Linearisation:
    """``(A, B, C, D)`` about upright, with what it was made from."""

    A: np.ndarray                   # (4, 4) [1/s, 1/s^2 ...]: d x' / d x
    B: np.ndarray                   # (4, 2): d x' / d v [rad/(s^2 V)]
    C: np.ndarray                   # (1, 4)
    D: np.ndarray                   # (1, 2)
    model: str                      # lagrange | paper (docs/model.md section 2)
    driven: tuple[float, float]     # 1: the motor is driven, 0: an open circuit
    constants: dict[str, float] = field(default_factory=dict)   # the physical constants used

    @property
    def poles(self) -> np.ndarray:
        """Open-loop eigenvalues of ``A`` [1/s] (one positive: upright is unstable)."""
        return np.linalg.eigvals(self.A)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready mapping: the matrices, names and units, operating point and what is left out."""
        poles = sorted(self.poles, key=lambda z: (z.real, z.imag))
        return {
            "A": self.A.tolist(), "B": self.B.tolist(), "C": self.C.tolist(), "D": self.D.tolist(),
            "states": [{"name": n, "unit": u, "meaning": m} for n, u, m in STATES],
            "inputs": [{"name": n, "unit": u, "meaning": m} for n, u, m in INPUTS],
            "outputs": [{"name": n, "unit": u, "meaning": m} for n, u, m in OUTPUTS],
            "operating_point": {"x": [0.0] * 4, "v": [0.0, 0.0],
                                "meaning": "upright, at rest, wheels still, motors at 0 V"},
            "open_loop_poles": [{"re": float(z.real), "im": float(z.imag)} for z in poles],
            "model": self.model, "driven": list(self.driven), "constants": dict(self.constants),
            "neglected": list(NEGLECTED),
        }


def rod_constants(params: Params, model: str | None = None) -> tuple[float, float, float]:
    """``(I_rod, k1, k2)`` of docs/model.md section 2.3 for ``model`` (default ``sim.model``)."""
    return params.plant.rod_constants(model or params.sim.model)


def linearise(params: Params, *, model: str | None = None,
              driven: tuple[float, float] = (1.0, 1.0)) -> Linearisation:
    """The Jacobian of the plant about upright at rest (module docstring), analytically.

    Parameters
    ----------
    params : Params
        Plant, friction and motor (identified values composed in, as every stage does).
    model : {"lagrange", "paper"}, optional
        Reading of the equations of motion; default ``params.sim.model``.
    driven : (float, float)
        1 for a driven motor, 0 for an open circuit (no current, no back-EMF braking).
    """
    pl, fr, mo = params.plant, params.friction, params.motor
    model = model or params.sim.model
    i_rod, k1, k2 = rod_constants(params, model)
    km = mo.Kt / mo.Ra                                   # torque per volt at standstill [N m/V]
    be = mo.Kt * mo.Kv / mo.Ra                           # back-EMF damping [N m s/rad]
    d = np.asarray(driven, float)
    damp = d * be + mo.b                                 # each wheel's speed damping [N m s/rad]
    j = np.array([pl.J1, pl.J2])
    k = np.array([k1, k2])
    # d thdd / d(theta, thd, ad, bd) and d thdd / d(v1, v2)
    rod_x = np.array([pl.G, -fr.Cv, k[0] * damp[0], k[1] * damp[1]]) / i_rod
    rod_v = -k * d * km / i_rod
    A = np.zeros((4, 4))
    B = np.zeros((4, 2))
    A[0, 1] = 1.0
    A[1], B[1] = rod_x, rod_v
    for w in range(2):                                   # wheel w: add = T_w / J_w - thdd
        row = 2 + w
        A[row] = -rod_x
        A[row, row] -= damp[w] / j[w]
        B[row] = -rod_v
        B[row, w] += d[w] * km / j[w]
    C = np.array([[1.0, 0.0, 0.0, 0.0]])
    D = np.zeros((1, 2))
    constants = {"I_rod": i_rod, "k1": k1, "k2": k2, "G": pl.G, "Cv": fr.Cv, "J1": pl.J1, "J2": pl.J2,
                 "I_eq": pl.I_eq, "Kt_over_Ra": km, "Kt_Kv_over_Ra": be, "b": mo.b}
    return Linearisation(A, B, C, D, model, (float(d[0]), float(d[1])), constants)


def zoh(A: np.ndarray, B: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation ``(Ad, Bd)`` over ``ts`` [s] (the exact one, by the matrix exponential)."""
    from scipy.linalg import expm

    n, m = B.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = A * ts, B * ts
    e = expm(big)
    return e[:n, :n], e[:n, n:]


# --------------------------------------------------------------------------- the exported module

# the lines `rwp export` fills in
IOSYS_VALUES = ("PARAMS: dict[str, float] = {}", "LINEAR: dict[str, Any] = {}", "PROVENANCE: dict[str, Any] = {}")


def iosys_params(params: Params, model: str | None = None) -> dict[str, float]:
    """The constants :func:`pipeline.model.iosys.update` reads, from ``params`` (docs/model.md sections 1-4)."""
    pl, fr, mo = params.plant, params.friction, params.motor
    i_rod, k1, k2 = rod_constants(params, model)
    return {"I_rod": i_rod, "k1": k1, "k2": k2, "G": pl.G, "J1": pl.J1, "J2": pl.J2,
            "Cv": fr.Cv, "Cc": fr.Cc, "Cq": fr.Cq, "Kt": mo.Kt, "Kv": mo.Kv, "Ra": mo.Ra, "b": mo.b,
            "v_max": mo.v_max}


def iosys_source(values: dict[str, float], linear: dict[str, Any], provenance: dict[str, Any]) -> str:
    """The text of :mod:`pipeline.model.iosys` with its three value lines filled in.

    Each value is written as a Python literal (``repr`` of JSON-plain data, read back by
    ``ast.literal_eval`` to check it): text from a file (a path, a note) stays a string
    and is never code.
    """
    import ast
    import json
    from pathlib import Path

    from pipeline.atomic_files import dumps_json

    src = (Path(__file__).with_name("iosys.py")).read_text()
    for line, obj in zip(IOSYS_VALUES, (values, linear, provenance)):
        name = line.split(" = ")[0]
        data = json.loads(dumps_json(obj))     # plain data: dict, list, str, number, bool, None (NaN: None)
        literal = repr(data)
        if ast.literal_eval(literal) != data:
            raise ValueError(f"{name}: does not round-trip as a Python literal")
        if src.count(f"\n{line}\n") != 1:
            raise ValueError(f"pipeline/model/iosys.py: the line {line!r} must occur once")
        src = src.replace(f"\n{line}\n", f"\n{name} = {literal}\n")
    return src
