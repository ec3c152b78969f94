"""The robust cost: one candidate controller over a Monte Carlo of plants, grids and starts.

A *draw* is one plausible rig and one trial: friction, rod inertia and motor
constants drawn from the identification's uncertainty, where upright falls on
the ADC grid, the initial angle (2-10 deg, both signs) and the sensor-noise
seed. The draws are fixed for a tuning run (common random numbers), so the
cost is a deterministic function of the candidate and the optimiser compares
like with like.

Cost of a candidate over the draws (weights in ``params.yaml`` ``tune``):

    J = w_mean mean(ITAE) + w_worst max(ITAE) + w_v mean(RMS V)
        + w_fall (fraction fallen) + w_chatter mean(max(0, sat_frac - sat_tol))
        + w_quiet mean(RMS V after recovery) + w_relay mean(relay switches/s after recovery)
        + w_upright mean(1 - share of the upright code after recovery)
        + w_recovery mean(IAE over the first 2 s)

Three terms are what the hardware feels once the rod is up (heat, relay wear,
noise; ``pipeline.sim.core``), averaged over the draws that did not fall; the
last keeps the recovery quick, which ITAE (weighting late errors) would trade
away for a quiet end.

A fallen draw's ITAE is replaced by ``fall_itae`` so the mean and worst see it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pipeline.model import plant as pl
from pipeline.model.params import Params
from pipeline.model.params import TuneWeights as Weights  # the cost's weights: params.yaml tune.weights
from pipeline.sim import core
from pipeline.sim.runner import run_vector, simulate_batch


@dataclass(frozen=True)
class Uncertainty:
    """1-sigma uncertainties of the identified plant (absolute, SI units).

    ``source`` says where they came from (the identification's JSON files or
    the prior of ``params.yaml``).
    """

    Cv: float
    Cc: float
    inertia_rel: float       # rod inertia (or G/I), relative
    torque_rel: float        # motor torque per volt Kt/Ra, relative, each motor independently
    source: str = "prior"
    corr_cv_cc: float = 0.0  # correlation of the friction estimates


@dataclass(frozen=True)
class Draws:
    """Fixed Monte Carlo draws: plant rows ``P`` and run-settings rows ``S``."""

    P: np.ndarray
    S: np.ndarray
    theta0_deg: np.ndarray
    grid_offset: np.ndarray
    info: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.P.shape[0]


def make_draws(params: Params, unc: Uncertainty, n: int, seed: int,
               theta0_range_deg: tuple[float, float] = (2.0, 10.0),
               noise_counts_range: tuple[float, float] = (0.0, 0.0)) -> Draws:
    """``n`` seeded draws around ``params`` (the identified model).

    ``noise_counts_range``: the ADC's Gaussian noise [counts, 1 sigma] drawn uniformly in it
    (the identification does not measure it; a code flickering at rest needs only a little).
    """
    rng = np.random.default_rng(seed)
    base = pl.plant_vector(params)
    P = np.repeat(base[None, :], n, axis=0)
    # friction, possibly correlated; physical values stay non-negative
    z = rng.standard_normal((n, 2))
    z[:, 1] = unc.corr_cv_cc * z[:, 0] + math.sqrt(max(0.0, 1 - unc.corr_cv_cc**2)) * z[:, 1]
    P[:, pl.CV] = np.clip(base[pl.CV] + unc.Cv * z[:, 0], 0.0, None)
    P[:, pl.CC] = np.clip(base[pl.CC] + unc.Cc * z[:, 1], 0.0, None)
    P[:, pl.I_ROD] = base[pl.I_ROD] * (1 + unc.inertia_rel * rng.standard_normal(n))
    for kt in (pl.KT1, pl.KT2):
        P[:, kt] = base[kt] * (1 + unc.torque_rel * rng.standard_normal(n))
    offset = rng.uniform(-0.5, 0.5, n)
    P[:, pl.ADC_C0] = base[pl.ADC_C0] + offset
    lo, hi = theta0_range_deg
    theta0 = rng.uniform(lo, hi, n) * rng.choice([-1.0, 1.0], n)
    P[:, pl.ADC_NOISE] = np.maximum(base[pl.ADC_NOISE], rng.uniform(*noise_counts_range, n))
    seeds = rng.integers(1, 2**31, n)
    S = np.stack([run_vector(params, math.radians(t), seed=int(s)) for t, s in zip(theta0, seeds)])
    return Draws(P=P, S=S, theta0_deg=theta0, grid_offset=offset,
                 info={"n": n, "seed": seed, "uncertainty": unc.__dict__,
                       "theta0_range_deg": list(theta0_range_deg),
                       "noise_counts_range": list(noise_counts_range)})


def evaluate(C_rows: np.ndarray, draws: Draws) -> np.ndarray:
    """Metrics of every candidate on every draw: shape ``(n_candidates, n_draws, NM)``."""
    m, d = C_rows.shape[0], draws.n
    C = np.repeat(C_rows, d, axis=0)
    P = np.tile(draws.P, (m, 1))
    S = np.tile(draws.S, (m, 1))
    return simulate_batch(P, C, S).reshape(m, d, core.NM)


def cost_breakdown(M: np.ndarray, w: Weights) -> dict[str, np.ndarray]:
    """Cost terms per candidate from metrics ``M`` ``(n_candidates, n_draws, NM)``."""
    fell = M[..., core.FELL] > 0
    itae = np.where(fell, w.fall_itae, M[..., core.ITAE])
    rms = 0.5 * (M[..., core.RMS_V1] + M[..., core.RMS_V2])
    chatter = np.clip(M[..., core.SAT_FRAC] - w.sat_tol, 0.0, None).mean(axis=1)
    parts = {
        "itae_mean": itae.mean(axis=1),
        "itae_worst": itae.max(axis=1),
        "rms_v_mean": rms.mean(axis=1),
        "fell_fraction": fell.mean(axis=1),
        "chatter": chatter,
        "iae_mean": np.where(fell, np.nan, M[..., core.IAE]).mean(axis=1),
    }
    for key, col in (("rms_v_after_recovery", core.RMS_V_REC), ("relay_switches_per_s", core.RELAY_SW),
                     ("upright_code_frac", core.UPRIGHT_FRAC), ("iae_2s_mean", core.IAE_2S)):
        parts[key] = _mean_standing(M[..., col], fell)
    parts["robust_itae"] = w.itae_mean * parts["itae_mean"] + w.itae_worst * parts["itae_worst"]
    parts["cost"] = (parts["robust_itae"] + w.rms_v * parts["rms_v_mean"] + w.fall * parts["fell_fraction"]
                     + w.chatter * parts["chatter"]
                     + w.rms_v_after_recovery * parts["rms_v_after_recovery"]
                     + w.relay_switches_per_s * parts["relay_switches_per_s"]
                     + w.upright_miss * (1.0 - parts["upright_code_frac"])
                     + w.iae_2s * parts["iae_2s_mean"])
    return parts


def _mean_standing(x: np.ndarray, fell: np.ndarray) -> np.ndarray:
    """Mean over the draws that stood (and reached the recovery time); 0 if none did."""
    ok = ~fell & np.isfinite(x)
    n = ok.sum(axis=1)
    return np.where(n > 0, np.where(ok, x, 0.0).sum(axis=1) / np.maximum(n, 1), 0.0)
