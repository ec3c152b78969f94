"""The two-reaction-wheel pendulum as a python-control system (written by ``rwp export``).

A self-contained module: it needs numpy and the ``control`` package (python-control), not
the pipeline. ``rwp export`` writes a copy of it with the identified values filled in below
(``PARAMS``, ``LINEAR``, ``PROVENANCE``); in the package itself they are empty.

    import control as ct
    import rwp_plant                          # the exported copy
    plant = rwp_plant.plant()                 # ct.nlsys: states theta, theta_dot, alpha_dot, beta_dot
    lin = rwp_plant.linear()                  # ct.ss about upright (A, B, C, D)
    resp = ct.input_output_response(plant, T, U, X0)

Physics (the project's docs/model.md, sections 2-4): the rod, pivoted at its centre, with a
reaction wheel at each end turned by a DC motor fixed to the rod;

    I_rod thdd = G sin(theta) - T_fr(thd) - k1 T1 - k2 T2
    T_fr = sgn(thd) (Cv |thd| + Cc) + Cq thd |thd|
    J1 (thdd + add) = T1,   J2 (thdd + bdd) = T2
    T_i = (Kt / Ra) (v_i - Kv w_i) - b w_i            (w_1 = ad, w_2 = bd)

``theta`` [rad] is zero upright (wheel 1 up), positive counter-clockwise; the wheel speeds
[rad/s] are relative to the rod; the inputs are the motor voltages [V], clamped to
``+-v_max`` (the supply). ``(I_rod, k1, k2)`` is ``(I_arm, 1, 1)`` in the ``lagrange``
reading; the ``paper`` reading (the paper's eq. 1 as printed) has other values.

Coulomb friction is a plain sign, as the paper's eq. 8: an adaptive integrator takes short
steps where the rod stops, and the project's fixed-step stick zone is not reproduced.
``ct.linearize`` differentiates numerically, and ``Cc sgn(thd)`` has no slope at rest: pass
``params={"Cc": 0.0}`` to it, or use :func:`linear` (the exported analytic linearisation).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

STATES = ("theta", "theta_dot", "alpha_dot", "beta_dot")
INPUTS = ("v_alpha", "v_beta")
OUTPUTS = ("theta",)

# ---- filled in by `rwp export` (one line each: values only, never code) ----
PARAMS: dict[str, float] = {'I_rod': 0.024789233, 'k1': 1.0, 'k2': 1.0, 'G': 0.1962, 'J1': 0.0012705, 'J2': 0.00065, 'Cv': 0.00431948, 'Cc': 0.00853544, 'Cq': 0.0, 'Kt': 0.0062962395, 'Kv': 0.0062962395, 'Ra': 1.0589008, 'b': 7.006341e-05, 'v_max': 12.0}
LINEAR: dict[str, Any] = {'A': [[0.0, 1.0, 0.0, 0.0], [7.9147265, -0.17424823, 0.0043365981, 0.0043365981], [-7.9147265, 0.17424823, -0.088949696, -0.0043365981], [-7.9147265, 0.17424823, -0.0043365981, -0.16972266]], 'B': [[0.0, 0.0], [-0.23986279, -0.23986279], [4.9199214, 0.23986279], [0.23986279, 9.3875774]], 'C': [[1.0, 0.0, 0.0, 0.0]], 'D': [[0.0, 0.0]]}
PROVENANCE: dict[str, Any] = {'made_by': 'rwp export', 'data_source': 'virtual_rig', 'model': 'lagrange', 'params_file': 'params.yaml', 'params_sha256': '1fb0b7951db8d0fc087e386b8e32d1986204d1b0b298434d8c79651ca5b52e34', 'fits': {'friction': {'file': 'data/processed/friction.json', 'sha256': 'fa9c6b328f54ac4f1d82c0f8608a71ad09bd53d76320923e770d6b1349d4ac00'}, 'motor': {'file': 'data/processed/motor.json', 'sha256': '6693934398e6477ca03c8399c3b073c1246811424f4c5bdd102d06c95d841a2c'}}}
# ---- end of the exported values ----


def update(t: float, x: NDArray[np.float64], u: NDArray[np.float64],
           params: Mapping[str, float]) -> NDArray[np.float64]:
    """``dx/dt`` at state ``x`` = (theta, thd, ad, bd) under motor voltages ``u`` [V]."""
    p = params
    theta, thd, ad, bd = x[0], x[1], x[2], x[3]
    v1 = min(max(u[0], -p["v_max"]), p["v_max"])
    v2 = min(max(u[1], -p["v_max"]), p["v_max"])
    km = p["Kt"] / p["Ra"]
    t1 = km * (v1 - p["Kv"] * ad) - p["b"] * ad
    t2 = km * (v2 - p["Kv"] * bd) - p["b"] * bd
    sign = 1.0 if thd > 0.0 else (-1.0 if thd < 0.0 else 0.0)
    friction = sign * (p["Cv"] * abs(thd) + p["Cc"]) + p["Cq"] * thd * abs(thd)
    thdd = (p["G"] * math.sin(theta) - friction - p["k1"] * t1 - p["k2"] * t2) / p["I_rod"]
    return np.array([thd, thdd, t1 / p["J1"] - thdd, t2 / p["J2"] - thdd])


def output(t: float, x: NDArray[np.float64], u: NDArray[np.float64],
           params: Mapping[str, float]) -> NDArray[np.float64]:
    """The rod angle [rad]: what the rig's pot measures."""
    return np.array([x[0]])


def plant(params: Mapping[str, float] | None = None, name: str = "rwp") -> Any:
    """The nonlinear plant as a ``control.nlsys``; ``params`` overrides entries of :data:`PARAMS`."""
    import control as ct

    values = dict(PARAMS)
    values.update(params or {})
    return ct.nlsys(update, output, states=list(STATES), inputs=list(INPUTS), outputs=list(OUTPUTS),
                    params=values, name=name)


def linear(name: str = "rwp_linear") -> Any:
    """The linearisation about upright at rest (:data:`LINEAR`) as a ``control.ss``."""
    import control as ct

    return ct.ss(np.array(LINEAR["A"]), np.array(LINEAR["B"]), np.array(LINEAR["C"]),
                 np.array(LINEAR["D"]), states=list(STATES), inputs=list(INPUTS), outputs=list(OUTPUTS),
                 name=name)
