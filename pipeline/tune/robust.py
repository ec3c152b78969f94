"""The robust cost: one candidate controller over a Monte Carlo of plants, grids and starts.

A *draw* is one plausible rig and one trial: friction, rod inertia and motor
constants drawn from the identification's uncertainty, where upright falls on
the ADC grid, the initial angle (2-10 deg, both signs), the ADC's noise level
and its noise seed. The draws are fixed for a tuning run (common random
numbers), so the cost is a deterministic function of the candidate and every
candidate is compared with every other on the same rigs and trials.

The draws are *quasi-random*: a scrambled Sobol' sequence over the
start angle's size and sign, the grid offset, the noise level and the plant's
normal deviates (inverse normal CDF), so each of them is stratified: 64 draws
put exactly 32 starts on each side and fill ``|theta0|`` and the grid offset
evenly. Those are what the cost varies with most; the identified uncertainty is
tiny beside them. Only the sensor noise's realisation (its seed) is plain random.
``replicates`` independent scrambles of ``n / replicates`` points each give the
randomised-QMC standard error of any cost (:func:`standard_error`).

Cost of a candidate over the draws (weights in ``params.yaml`` ``tune.weights``):

    J = w_mean mean(ITAE) + w_tail CVaR_10%(ITAE) + w_v mean(RMS V)
        + w_fall (fraction fallen) + w_chatter mean(max(0, sat_frac - sat_tol))
        + w_quiet mean(RMS V after recovery) + w_relay mean(relay switches/s after recovery)
        + w_upright mean(1 - share of the upright code after recovery)
        + w_recovery mean(IAE over the first 2 s)

``CVaR_10%`` is the mean of the worst 10 % of the draws' ITAE (the
Rockafellar-Uryasev form, so a fraction of a draw counts pro rata). It replaces
the single worst draw: a maximum is one draw's noise, its Monte Carlo error does
not shrink with more draws, and a search fitted to it learns that one draw; the
tail mean still charges the bad starts and shrinks as ``1/sqrt(n)``. The largest
ITAE is still reported (``itae_worst``), not weighted.

Three terms are what the hardware feels once the rod is up (heat, relay wear,
noise; ``pipeline.sim.core``), averaged over the draws that did not fall; the
last keeps the recovery quick, which ITAE (weighting late errors) would trade
away for a quiet end. A fallen draw's ITAE is replaced by ``fall_itae`` so the
mean and the tail see it.

Every term is a mean over the draws of a per-draw *influence* (its
linearisation; exact for the means, the Rockafellar-Uryasev form at the
sample's quantile for the tail, ratio-linearised for the means over standing
draws), so the cost's Monte Carlo standard error, and that of the difference
of two candidates on the same draws, come from the same per-draw numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.special import ndtri

from pipeline.model import plant as pl
from pipeline.model.params import Params
from pipeline.model.params import TuneWeights as Weights  # the cost's weights: params.yaml tune.weights
from pipeline.sim import core
from pipeline.sim.runner import run_vector, simulate_batch

TAIL = 0.10   # the tail's share of the draws: CVaR over the worst 10 %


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
    """Fixed Monte Carlo draws: plant rows ``P``, run-settings rows ``S``, each draw's replicate."""

    P: np.ndarray
    S: np.ndarray
    theta0_deg: np.ndarray
    grid_offset: np.ndarray
    replicate: np.ndarray
    info: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.P.shape[0]

    def first_replicates(self, r: int) -> "Draws":
        """The draws of the first ``r`` replicates (each a scrambled sequence, balanced in itself)."""
        keep = self.replicate < r
        return Draws(P=self.P[keep], S=self.S[keep], theta0_deg=self.theta0_deg[keep],
                     grid_offset=self.grid_offset[keep], replicate=self.replicate[keep],
                     info={**self.info, "n": int(keep.sum()), "replicates": r})


# the Sobol' coordinates of one draw
_ABS_THETA0, _SIGN, _OFFSET, _NOISE, _Z_CV, _Z_CC, _Z_I, _Z_KT1, _Z_KT2 = range(9)
_DIMS = 9


def make_draws(params: Params, unc: Uncertainty, n: int, seed: int,
               theta0_range_deg: tuple[float, float] = (2.0, 10.0),
               noise_counts_range: tuple[float, float] = (0.0, 0.0), *, replicates: int = 1) -> Draws:
    """``n`` seeded quasi-random draws around ``params`` (the identified model).

    Parameters
    ----------
    n : int
        Draws in all; ``replicates`` independent scrambles of ``n // replicates`` points
        (``n`` must be a multiple of ``replicates``; powers of two stratify best).
    seed : int
        Seeds the scrambles and the noise seeds: the same seed, the same draws.
    noise_counts_range : (float, float)
        The ADC's Gaussian noise [counts, 1 sigma], drawn uniformly in it (the
        identification does not measure it; a code flickering at rest needs only a little).
    replicates : int
        Independent scrambles, for the randomised-QMC standard error (:func:`standard_error`).
    """
    if replicates < 1 or n % replicates:
        raise ValueError(f"{n} draws do not split into {replicates} replicates")
    m = n // replicates
    ss = np.random.SeedSequence(seed)
    children = ss.spawn(replicates + 1)
    U = np.concatenate([_sobol(m, np.random.default_rng(c)) for c in children[:replicates]])
    rep = np.repeat(np.arange(replicates), m)
    Z = ndtri(np.clip(U[:, _Z_CV:], 1e-12, 1 - 1e-12))      # normal deviates of the plant
    base = pl.plant_vector(params)
    P = np.repeat(base[None, :], n, axis=0)
    # friction, possibly correlated; physical values stay non-negative
    z_cc = unc.corr_cv_cc * Z[:, 0] + math.sqrt(max(0.0, 1 - unc.corr_cv_cc**2)) * Z[:, 1]
    P[:, pl.CV] = np.clip(base[pl.CV] + unc.Cv * Z[:, 0], 0.0, None)
    P[:, pl.CC] = np.clip(base[pl.CC] + unc.Cc * z_cc, 0.0, None)
    P[:, pl.I_ROD] = base[pl.I_ROD] * (1 + unc.inertia_rel * Z[:, 2])
    P[:, pl.KT1] = base[pl.KT1] * (1 + unc.torque_rel * Z[:, 3])
    P[:, pl.KT2] = base[pl.KT2] * (1 + unc.torque_rel * Z[:, 4])
    offset = U[:, _OFFSET] - 0.5
    P[:, pl.ADC_C0] = base[pl.ADC_C0] + offset
    lo, hi = theta0_range_deg
    theta0 = (lo + (hi - lo) * U[:, _ABS_THETA0]) * np.where(U[:, _SIGN] < 0.5, -1.0, 1.0)
    nlo, nhi = noise_counts_range
    P[:, pl.ADC_NOISE] = np.maximum(base[pl.ADC_NOISE], nlo + (nhi - nlo) * U[:, _NOISE])
    seeds = np.random.default_rng(children[-1]).integers(1, 2**31, n)
    S = np.stack([run_vector(params, math.radians(t), seed=int(s)) for t, s in zip(theta0, seeds)])
    return Draws(P=P, S=S, theta0_deg=theta0, grid_offset=offset, replicate=rep,
                 info={"n": n, "seed": seed, "replicates": replicates,
                       "sampling": "scrambled Sobol' (|theta0|, sign, grid offset, noise level, plant)",
                       "uncertainty": unc.__dict__,
                       "theta0_range_deg": list(theta0_range_deg),
                       "noise_counts_range": list(noise_counts_range)})


def _sobol(m: int, rng: np.random.Generator) -> np.ndarray:
    """``m`` points of one scrambled Sobol' sequence (the first ``m``: balanced when a power of 2)."""
    import warnings

    from scipy.stats import qmc      # here: importing scipy.stats costs every process that imports this module ~1 s

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)   # "balance properties ... power of 2": documented
        return qmc.Sobol(d=_DIMS, scramble=True, seed=rng).random(m)


def evaluate(C_rows: np.ndarray, draws: Draws) -> np.ndarray:
    """Metrics of every candidate on every draw: shape ``(n_candidates, n_draws, NM)``."""
    m, d = C_rows.shape[0], draws.n
    C = np.repeat(C_rows, d, axis=0)
    P = np.tile(draws.P, (m, 1))
    S = np.tile(draws.S, (m, 1))
    return simulate_batch(P, C, S).reshape(m, d, core.NM)


def influence(M: np.ndarray, w: Weights) -> dict[str, np.ndarray]:
    """Each cost term's per-draw influence ``(n_candidates, n_draws)``: its mean over the draws is the term.

    The standard error of a term (and of a difference of candidates) is that of
    this mean (:func:`standard_error`).
    """
    fell = M[..., core.FELL] > 0
    itae = np.where(fell, w.fall_itae, M[..., core.ITAE])
    rms = 0.5 * (M[..., core.RMS_V1] + M[..., core.RMS_V2])
    phi = {
        "itae_mean": itae,
        "itae_tail": _cvar_influence(itae, TAIL),
        "rms_v_mean": rms,
        "fell_fraction": fell.astype(float),
        "chatter": np.clip(M[..., core.SAT_FRAC] - w.sat_tol, 0.0, None),
    }
    for key, col in (("rms_v_after_recovery", core.RMS_V_REC), ("relay_switches_per_s", core.RELAY_SW),
                     ("upright_code_frac", core.UPRIGHT_FRAC), ("iae_2s_mean", core.IAE_2S)):
        phi[key] = _standing_influence(M[..., col], fell)
    phi["robust_itae"] = w.itae_mean * phi["itae_mean"] + w.itae_tail * phi["itae_tail"]
    phi["cost"] = (phi["robust_itae"] + w.rms_v * phi["rms_v_mean"] + w.fall * phi["fell_fraction"]
                   + w.chatter * phi["chatter"]
                   + w.rms_v_after_recovery * phi["rms_v_after_recovery"]
                   + w.relay_switches_per_s * phi["relay_switches_per_s"]
                   + w.upright_miss * (1.0 - phi["upright_code_frac"])
                   + w.iae_2s * phi["iae_2s_mean"])
    return phi


def cost_breakdown(M: np.ndarray, w: Weights) -> dict[str, np.ndarray]:
    """Cost terms per candidate from metrics ``M`` ``(n_candidates, n_draws, NM)``."""
    parts = {k: v.mean(axis=1) for k, v in influence(M, w).items()}
    fell = M[..., core.FELL] > 0
    parts["itae_worst"] = np.where(fell, w.fall_itae, M[..., core.ITAE]).max(axis=1)   # reported only
    parts["iae_mean"] = np.where(fell, np.nan, M[..., core.IAE]).mean(axis=1)         # reported only
    return parts


def standard_error(phi: np.ndarray, replicate: np.ndarray) -> np.ndarray:
    """Monte Carlo standard error of ``phi.mean(axis=-1)`` (the cost, or a paired difference).

    With several replicates, the randomised-QMC estimate: the spread of the
    replicates' means over ``sqrt(R)``. With one, the independent-draws formula
    ``sd / sqrt(n)`` (an overestimate for stratified draws).
    """
    phi = np.atleast_2d(phi)
    reps = np.unique(replicate)
    if reps.size > 1:
        means = np.stack([phi[:, replicate == r].mean(axis=1) for r in reps], axis=1)
        return means.std(axis=1, ddof=1) / math.sqrt(reps.size)
    return phi.std(axis=1, ddof=1) / math.sqrt(phi.shape[1])


def _cvar_influence(x: np.ndarray, alpha: float) -> np.ndarray:
    """Per-draw ``q + max(x - q, 0) / alpha`` at the sample's ``1 - alpha`` quantile ``q``.

    Its mean over the draws is the mean of the worst ``alpha n`` draws (a fraction
    of the last one pro rata), the Rockafellar-Uryasev form of CVaR.
    """
    n = x.shape[-1]
    k = alpha * n
    srt = -np.sort(-x, axis=-1)                       # descending
    q = srt[..., max(math.ceil(k) - 1, 0)][..., None]
    if k < 1:                                         # fewer than 1/alpha draws: the worst one
        return np.repeat(srt[..., :1], n, axis=-1)
    return q + np.clip(x - q, 0.0, None) / alpha


def _standing_influence(x: np.ndarray, fell: np.ndarray) -> np.ndarray:
    """Influence of the mean over the draws that stood (and reached the recovery time); 0 if none did.

    ``m + ok (x - m) / p_ok``: its mean over the draws is the mean ``m`` over the ``ok`` draws.
    """
    ok = ~fell & np.isfinite(x)
    cnt = ok.sum(axis=-1, keepdims=True)
    m = np.where(ok, x, 0.0).sum(axis=-1, keepdims=True) / np.maximum(cnt, 1)
    p_ok = cnt / x.shape[-1]
    phi = m + np.where(ok, np.where(ok, x, 0.0) - m, 0.0) / np.maximum(p_ok, 1e-300)
    return np.where(cnt > 0, phi, 0.0)
