"""Region of attraction: the largest initial angle a law recovers from (docs/model.md section 4).

From rest at ``theta0`` the motors must overcome gravity and Coulomb friction
with both stall torques, ``G sin(theta0) + Cc < 2 Kt V_max / Ra``, which
bounds any controller at about 42 deg for the paper's rig.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.model.params import Params
from pipeline.model.plant import plant_vector
from pipeline.sim import core
from pipeline.sim.runner import run_vector, simulate_batch


def physical_bound_deg(params: Params) -> float:
    """``asin((2 Kt V_max / Ra - Cc) / G)`` [deg]; 90 if the motors beat gravity outright."""
    stall = 2 * params.motor.stall_torque
    x = (stall - params.friction.Cc) / params.plant.G
    return 90.0 if x >= 1 else math.degrees(math.asin(max(x, 0.0)))


def region_of_attraction(params: Params, c_row: np.ndarray, *, step_deg: float = 0.25,
                         max_deg: float = 60.0, band_deg: float = 1.0) -> dict:
    """Largest ``a`` such that every start ``|theta0| <= a`` (both signs) recovers.

    A start recovers when the rod does not fall and ends within ``band_deg``
    of upright. Starts are simulated on the grid ``step_deg`` in one batch.
    """
    angles = np.arange(step_deg, max_deg + step_deg / 2, step_deg)
    starts = np.concatenate([angles, -angles])
    n = starts.size
    P = np.repeat(plant_vector(params)[None, :], n, axis=0)
    C = np.repeat(c_row[None, :], n, axis=0)
    S = np.stack([run_vector(params, math.radians(a)) for a in starts])
    M = simulate_batch(P, C, S)
    ok = (M[:, core.FELL] == 0) & (np.abs(M[:, core.FINAL_ERR]) <= band_deg)
    ok_both = ok[: angles.size] & ok[angles.size:]
    failed = np.flatnonzero(~ok_both)
    largest = float(angles[failed[0] - 1]) if failed.size and failed[0] > 0 else (
        0.0 if failed.size else float(angles[-1]))
    return {"roa_deg": largest, "grid_step_deg": step_deg, "searched_to_deg": max_deg, "starts": int(n),
            "physical_bound_deg": physical_bound_deg(params)}
