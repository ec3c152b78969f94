"""Python entry points to the compiled simulator: one trajectory, a drop test, a batch.

Every result carries its provenance (``config``): simulation, which model
reading, sensing, estimator, allocation, gains and the full parameter set.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from pipeline.control.controller import LoopGains, control_vector, named_gains
from pipeline.model.params import CONTROLLERS, Params
from pipeline.model.plant import plant_vector
from pipeline.sim import core


@dataclass(frozen=True)
class Metrics:
    """Performance of one run (docs/model.md section 8); angles in degrees, times in seconds."""

    iae: float                 # int |e| dt [deg s]
    itae: float                # int t |e| dt [deg s^2]
    rms_v_alpha: float         # RMS of wheel 1's applied voltage [V]
    rms_v_beta: float          # RMS of wheel 2's applied voltage [V]
    settle_time: float         # [s], NaN if never settled in the band
    overshoot_deg: float       # beyond zero, opposite the initial angle [deg]
    final_error_deg: float     # theta at the end [deg]
    peak_wheel_speed: float    # max |wheel speed relative to rod| [rad/s]
    fell: bool                 # |theta| passed sim.fall_limit_deg
    t_fall: float              # when it fell [s], NaN if it did not
    sat_frac: float            # fraction of control periods with a motor at the voltage limit
    max_abs_theta_deg: float   # [deg]
    relay_switches_per_s: float   # direction-relay sign changes, both motors, per s, from sim.recovery_s
    rms_v_after_recovery: float   # sqrt(mean((V1^2 + V2^2) / 2)) from sim.recovery_s [V]
    upright_code_frac: float      # share of control periods measuring the upright code, from sim.recovery_s
    iae_2s: float                 # IAE over the first 2 s: the recovery [deg s]

    @classmethod
    def from_vector(cls, m: np.ndarray) -> "Metrics":
        values = dict(zip(core.METRIC_NAMES, (float(v) for v in m)))
        values["fell"] = bool(values["fell"])
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class SimResult:
    """A recorded simulation: every channel sampled on the ``dt`` grid."""

    t: np.ndarray              # [s]
    theta: np.ndarray          # true rod angle [rad]
    theta_dot: np.ndarray      # [rad/s]
    alpha_dot: np.ndarray      # wheel 1 speed relative to the rod [rad/s]
    beta_dot: np.ndarray       # wheel 2 speed relative to the rod [rad/s]
    v_alpha: np.ndarray        # applied voltage, wheel 1 [V]
    v_beta: np.ndarray         # applied voltage, wheel 2 [V]
    pwm_alpha: np.ndarray      # signed PWM count, wheel 1
    pwm_beta: np.ndarray       # signed PWM count, wheel 2
    sigma: np.ndarray          # SMC sliding function [rad/s] (0 for other laws)
    theta_meas: np.ndarray     # what the controller saw [rad]
    theta_dot_hat: np.ndarray  # the controller's rate estimate [rad/s]
    theta_ddot_hat: np.ndarray # the thdd_hat it used [rad/s^2]
    u: np.ndarray              # wheel demand [N m]
    metrics: Metrics
    config: dict[str, Any]

    @property
    def states(self) -> np.ndarray:
        """``(n, 4)`` array of ``(theta, thd, ad, bd)``."""
        return np.column_stack([self.theta, self.theta_dot, self.alpha_dot, self.beta_dot])

    def to_frame(self) -> pd.DataFrame:
        """The recording in the recording schema (:mod:`pipeline.recording`; what ``--out`` writes)."""
        return pd.DataFrame({
            "t_s": self.t, "theta_rad": self.theta, "theta_dot_rad_s": self.theta_dot,
            "alpha_dot_rad_s": self.alpha_dot, "beta_dot_rad_s": self.beta_dot,
            "v_alpha_V": self.v_alpha, "v_beta_V": self.v_beta,
            "pwm_alpha": self.pwm_alpha, "pwm_beta": self.pwm_beta,
            "sigma_rad_s": self.sigma, "theta_meas_rad": self.theta_meas,
            "theta_dot_hat_rad_s": self.theta_dot_hat, "theta_ddot_hat_rad_s2": self.theta_ddot_hat,
            "u_Nm": self.u,
        })


def run_vector(params: Params, theta0_rad: float, *, thd0: float = 0.0, seed: int | None = None,
               duration: float | None = None) -> np.ndarray:
    """Pack the run settings (step, length, initial state, band, seed)."""
    sim = params.sim
    s = np.zeros(core.NS)
    s[core.DT] = sim.dt
    s[core.N_STEPS] = round((duration if duration is not None else sim.duration) / sim.dt)
    s[core.THETA0], s[core.THD0] = theta0_rad, thd0
    s[core.BAND] = math.radians(sim.settle_band_deg)
    s[core.FALL] = math.radians(sim.fall_limit_deg)
    s[core.SEED] = sim.seed if seed is None else seed
    s[core.T_REC] = sim.recovery_s
    return s


def estimator_gains(params: Params) -> LoopGains | None:
    """The fixed-gain estimator a run of ``params`` needs (:func:`pipeline.estimate.loop.fixed_gains`),
    or None: raw finite differences (``control.estimator = fd``) or ideal sensing."""
    if params.control.estimator == "fd" or params.sim.sensing != "adc":
        return None
    from pipeline.estimate.loop import fixed_gains  # supplied by the estimation stage

    return fixed_gains(params)


def _kalman_for(params: Params, kalman: LoopGains | None) -> LoopGains | None:
    return kalman if kalman is not None else estimator_gains(params)


def provenance(params: Params, law: str | None, **extra: Any) -> dict[str, Any]:
    """What a result was made from: source, model reading, sensing, allocation, gains, params."""
    co = params.control
    cfg: dict[str, Any] = {
        "source": "simulation",
        "model": params.sim.model,
        "controller": law,
        "sensing": params.sim.sensing,
        "thdd": co.thdd,
        "estimator": co.estimator if params.sim.sensing == "adc" else "ideal",
        "allocation": co.allocation,
        "voltage_law": co.voltage_law,
        "rate_hz": co.rate_hz,
        "dt": params.sim.dt,
        "duration": params.sim.duration,
        "theta0_deg": params.sim.theta0_deg,
    }
    if law is not None:
        cfg["gains"] = named_gains(params, law)
    if law == "lqr":   # ours: the design the gains come from (weights, K, closed-loop poles)
        from pipeline.control.lqr import design

        cfg["lqr"] = design(params).to_dict()
    if params.sim.model == "paper":
        cfg["note"] = ("paper reading of eq. 1 (erratum: violates angular momentum); "
                       "meaningful only with thdd from the model")
    cfg.update(extra)
    cfg["params"] = params.to_dict()
    # a run reads its own law's gains and no other's: the others are left out of its record, so a
    # change of the smc gains in params.yaml reaches no result of a tuned pd (dvc.yaml's params:)
    for other in CONTROLLERS:
        if other != law:
            cfg["params"]["control"].pop(other, None)
    return cfg




def _result(rec: np.ndarray, n_valid: int, dt: float, m: np.ndarray, cfg: dict) -> SimResult:
    cols = {name: rec[i, :n_valid] for i, name in enumerate(core.RECORD_NAMES)}  # contiguous rows
    return SimResult(t=np.arange(n_valid) * dt, metrics=Metrics.from_vector(m), config=cfg, **cols)


def simulate(params: Params, law: str, *, theta0_deg: float | None = None,
             plant: np.ndarray | None = None, kalman: LoopGains | None = None,
             seed: int | None = None) -> SimResult:
    """Simulate one closed-loop run of ``law`` (``pd``, ``smc`` or ``pid``).

    Parameters
    ----------
    params : Params
        Design model, controller and run settings (and the plant, unless ``plant`` is given).
    law : str
    theta0_deg : float, optional
        Initial angle [deg]; default ``params.sim.theta0_deg``. The rod starts at rest.
    plant : ndarray, optional
        A plant vector (:func:`~pipeline.model.plant.plant_vector`) differing from the design model.
    kalman : dict, optional
        Fixed-gain estimator for ``control.estimator = kalman``.
    """
    if law not in CONTROLLERS:
        raise ValueError(f"unknown controller {law!r}")
    th0 = params.sim.theta0_deg if theta0_deg is None else theta0_deg
    p = plant_vector(params) if plant is None else plant
    c = control_vector(params, law, kalman=_kalman_for(params, kalman))
    s = run_vector(params, math.radians(th0), seed=seed)
    rec = np.empty((core.NR, int(s[core.N_STEPS]) + 1))
    m, n_valid = core.run(p, c, s, rec, True)
    return _result(rec, n_valid, params.sim.dt, m, provenance(params, law, theta0_deg=th0))


def drop(params: Params, theta0_deg: float = 90.0, *, duration: float | None = None,
         wheels: str = "free", thd0: float = 0.0, seed: int | None = None) -> SimResult:
    """Free response with the motors open-circuited: the drop test of docs/model.md section 3.

    ``theta`` here is measured from upright as everywhere; the rod comes to
    rest near ``pi``. ``wheels`` is ``free`` or ``locked``.
    """
    p = plant_vector(params, wheels=wheels)
    c = control_vector(params, None)
    s = run_vector(params, math.radians(theta0_deg), thd0=thd0, seed=seed, duration=duration)
    s[core.FALL] = math.inf
    rec = np.empty((core.NR, int(s[core.N_STEPS]) + 1))
    m, n_valid = core.run(p, c, s, rec, True)
    cfg = provenance(params, None, experiment="drop", wheels=wheels, theta0_deg=theta0_deg,
                     duration=float(s[core.N_STEPS] * params.sim.dt))
    return _result(rec, n_valid, params.sim.dt, m, cfg)


def simulate_batch(P: np.ndarray, C: np.ndarray, S: np.ndarray) -> np.ndarray:
    """Metrics of ``N`` runs at once (rows of ``P``, ``C``, ``S``); columns as ``core.METRIC_NAMES``.

    Build rows with :func:`~pipeline.model.plant.plant_vector`,
    :func:`~pipeline.control.controller.control_vector` and :func:`run_vector`.
    All runs must share ``dt``; lengths may differ.
    """
    P, C, S = (np.ascontiguousarray(np.atleast_2d(a), dtype=float) for a in (P, C, S))
    if not (P.shape[0] == C.shape[0] == S.shape[0]):
        raise ValueError(f"batch rows differ: P {P.shape[0]}, C {C.shape[0]}, S {S.shape[0]}")
    return core.run_batch(P, C, S)


def metrics_frame(M: np.ndarray) -> pd.DataFrame:
    """Batch metrics as a DataFrame with named columns."""
    return pd.DataFrame(np.atleast_2d(M), columns=list(core.METRIC_NAMES))
