"""The report's statistics: paired differences, exact small-sample tests, power, the comparison
at the same start, settling.

Everything here works on numbers the stages already wrote or on recordings read from disk;
nothing is simulated.

* The trials and the simulated trials pair (same seed and start for every law and set): two laws
  or sets are compared by the paired differences (:func:`paired`), their t interval with
  ``n - 1`` degrees of freedom, the paired t test and the exact sign-flip permutation test, never
  by two means as if independent. With ``n`` pairs the exact test cannot go below ``2 / 2^n``.
* The pairs a test needs for a stated effect come from the noncentral t (:func:`paired_n_for_power`)
  at a spread measured on enough pairs, not on three.
* Simulation against trials is compared at the same start (:func:`start_adjusted`), one metric
  per group, Holm-adjusted (:func:`holm`) within a family.
* Settling is judged in a band no narrower than one ADC code plus the noise:
  a quantised angle cannot settle inside its own code.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

NOISE_SIGMAS = 2.0       # the settling band adds this many noise sigmas to one ADC code


def settle_band_deg(quantum_deg: float, noise_counts: float, floor_deg: float = 0.0) -> float:
    """The settling band [deg]: one ADC code plus ``NOISE_SIGMAS`` noise sigmas, at least ``floor_deg``."""
    return max(floor_deg, quantum_deg * (1.0 + NOISE_SIGMAS * max(noise_counts, 0.0)))


def settling_time(t_s: np.ndarray, theta_deg: np.ndarray, band_deg: float) -> float:
    """Time after which ``|theta|`` stays within ``band_deg`` [s]; the record's end if it never does.

    A recording that ends outside the band has not settled: its end time is
    returned (a lower bound), as the trials' own metric does.
    """
    t = np.asarray(t_s, dtype=float)
    outside = np.abs(np.asarray(theta_deg, dtype=float)) > band_deg
    if not outside.any():
        return float(t[0])
    last = int(np.flatnonzero(outside)[-1])
    return float(t[min(last + 1, t.size - 1)])


def overshoot_deg(theta_deg: np.ndarray) -> float:
    """Largest excursion past upright on the side opposite the start [deg] (0 when none)."""
    th = np.asarray(theta_deg, dtype=float)
    start = np.sign(th[np.flatnonzero(th != 0)[0]]) if (th != 0).any() else 1.0
    return float(max(0.0, np.max(-start * th)))


def mean_std(values: Sequence[float]) -> tuple[float, float]:
    """Mean and sample standard deviation (0 for one value)."""
    v = np.asarray(values, dtype=float)
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0


# ---- paired designs ------------------------------------------------------------------------
# The trials run every law with the same seeds and held start codes, and the simulated trials
# every law and set with the same seeds and start angles: run i of one law is run i of another
# but for the law. Their differences are paired: the spread the laws share cancels.

CONFIDENCE = 0.95        # two-sided t intervals
ALPHA = 0.05             # the tests' level (two-sided)
POWER = 0.8              # the power a sample size is computed for
EXACT_MAX_N = 16         # sign-flip p enumerated over all 2^n patterns up to this n
SIGN_FLIP_DRAWS = 65536  # beyond it, this many seeded random sign patterns (a Monte Carlo p)


@dataclass(frozen=True)
class Paired:
    """Paired differences ``b_i - a_i`` summarised: mean, t interval, paired t and sign-flip tests.

    Attributes
    ----------
    n, df : int
        Pairs and the t statistic's degrees of freedom (``n - 1``).
    mean, sd, se : float
        Mean difference, its sample standard deviation and standard error ``sd / sqrt(n)``.
    ci_low, ci_high : float
        The :data:`CONFIDENCE` t interval of the mean difference.
    t, p_t : float
        Paired t statistic and its two-sided p (``df`` degrees of freedom).
    p_flip : float
        Two-sided sign-flip permutation p of the mean difference: exact over all ``2^n``
        sign patterns for ``n <= EXACT_MAX_N``, else Monte Carlo (``flip_method`` says which).
    p_floor : float
        The smallest two-sided p the exact test can give with ``n`` pairs, ``2 / 2^n``.
    positive : int
        Pairs with ``b > a``.
    """

    n: int
    df: int
    mean: float
    sd: float
    se: float
    ci_low: float
    ci_high: float
    t: float
    p_t: float
    p_flip: float
    flip_method: str
    p_floor: float
    positive: int

    @property
    def resolved(self) -> bool:
        """Both the t test and the sign-flip test reject equality at :data:`ALPHA`."""
        return self.p_t < ALPHA and self.p_flip < ALPHA

    def as_dict(self) -> dict[str, float | int | str | bool]:
        return {**self.__dict__, "resolved": self.resolved}


def sign_flip_p(d: Sequence[float], seed: int = 0) -> tuple[float, str]:
    """Two-sided sign-flip permutation p of ``mean(d)`` and how it was computed.

    Under the null hypothesis of no difference each pair's sign is as likely either way;
    p is the share of sign patterns whose ``|mean|`` is at least the observed one
    (ties counted, so the exact p is never below ``2 / 2^n``).
    """
    x = np.asarray(d, dtype=float)
    n = x.size
    if n == 0:
        return 1.0, "none"
    obs = abs(x.mean()) * (1 - 1e-12)        # the observed pattern counts itself despite rounding
    if n <= EXACT_MAX_N:
        return float(np.mean(np.abs(_sign_patterns(n, None) @ x) / n >= obs)), f"exact, all {2 ** n} sign patterns"
    hits = int(np.sum(np.abs(_sign_patterns(n, seed) @ x) / n >= obs))
    return (hits + 1) / (SIGN_FLIP_DRAWS + 1), f"Monte Carlo, {SIGN_FLIP_DRAWS} random sign patterns (seed {seed})"


@functools.lru_cache(maxsize=8)
def _sign_patterns(n: int, seed: int | None) -> np.ndarray:
    """The sign patterns :func:`sign_flip_p` sums over for ``n`` pairs (read-only, as float).

    ``seed`` None: all ``2^n``, row ``k`` the bits of ``k`` (1 -> -1); else
    :data:`SIGN_FLIP_DRAWS` rows drawn from that seed. The report tests every index of every pair
    of laws on the same ``n`` runs (the same seed), so each matrix is built once, not per test.
    """
    if seed is None:
        signs = (1 - 2 * ((np.arange(2 ** n)[:, None] >> np.arange(n)) & 1)).astype(float)
    else:
        signs = np.random.default_rng(seed).choice((-1.0, 1.0), size=(SIGN_FLIP_DRAWS, n))
    signs.flags.writeable = False
    return signs


def paired(a: Sequence[float], b: Sequence[float]) -> Paired:
    """The paired differences ``b - a`` of two equally long sequences (pair ``i`` = run ``i`` of each)."""
    from scipy import stats as st

    xa, xb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if xa.shape != xb.shape or xa.ndim != 1 or xa.size < 2:
        raise ValueError(f"paired differences need two equal sequences of at least 2 ({xa.shape}, {xb.shape})")
    d = xb - xa
    n = d.size
    mean, sd = float(d.mean()), float(d.std(ddof=1))
    se = sd / math.sqrt(n)
    q = float(st.t.ppf(0.5 + CONFIDENCE / 2, n - 1))
    if se > 0:
        t = mean / se
        p_t = float(2 * st.t.sf(abs(t), n - 1))
    else:
        t = 0.0 if mean == 0 else math.copysign(math.inf, mean)
        p_t = 1.0 if mean == 0 else 0.0
    p_flip, how = sign_flip_p(d)
    return Paired(n=n, df=n - 1, mean=mean, sd=sd, se=se, ci_low=mean - q * se, ci_high=mean + q * se, t=t,
                  p_t=p_t, p_flip=p_flip, flip_method=how, p_floor=min(1.0, 2.0 / 2 ** n),
                  positive=int(np.sum(d > 0)))


def pairs_for_exact(alpha: float = ALPHA) -> int:
    """The fewest pairs whose exact two-sided sign-flip test can reach p < ``alpha`` (``2 / 2^n < alpha``)."""
    return int(math.floor(math.log2(2.0 / alpha))) + 1


def paired_n_for_power(effect: float, sd: float, alpha: float = ALPHA, power: float = POWER,
                       n_max: int = 100000) -> int | None:
    """Pairs a two-sided paired t test at ``alpha`` needs to detect a mean difference ``effect``
    with probability ``power``, when the differences scatter with standard deviation ``sd``.

    Exact (noncentral t with ``n - 1`` degrees of freedom, noncentrality ``effect sqrt(n) / sd``),
    never fewer than :func:`pairs_for_exact`'s count would be needed for an exact test beside it.
    ``None`` if ``effect`` is 0 or more than ``n_max`` pairs would be needed.
    """
    from scipy import stats as st

    if effect == 0 or not math.isfinite(effect) or not sd > 0:
        return None if effect == 0 or not math.isfinite(effect) else 2

    def achieved(n: int) -> float:
        df, nc = n - 1, abs(effect) * math.sqrt(n) / sd
        q = st.t.ppf(1 - alpha / 2, df)
        return float(st.nct.sf(q, df, nc) + st.nct.cdf(-q, df, nc))

    lo, hi = 2, 2
    while achieved(hi) < power:
        lo, hi = hi, hi * 2
        if hi > n_max:
            return None
    while lo < hi:                         # power rises with n: the first n that reaches it
        mid = (lo + hi) // 2
        lo, hi = (mid + 1, hi) if achieved(mid) < power else (lo, mid)
    return lo


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (family-wise error over the family given)."""
    p = np.asarray(pvalues, dtype=float)
    order = np.argsort(p)
    m = p.size
    adj = np.empty(m)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        adj[i] = running
    return adj.tolist()


@dataclass(frozen=True)
class Adjusted:
    """The trials' mean against the simulation's regression on the start angle, at the trials' starts.

    ``diff = mean(y_trial) - (a + b mean(x_trial))``, the line fitted to the simulated runs; its
    standard error assumes the trials scatter about the line as the simulated runs do:
    ``s sqrt(1/n_trial + 1/n_sim + (mean(x_trial) - mean(x_sim))^2 / Sxx)``, t with ``n_sim - 2`` df.
    """

    diff: float
    se: float
    df: int
    t: float
    p: float
    slope: float
    n_sim: int
    n_trial: int
    x_sim_mean: float
    x_trial_mean: float
    unadjusted: float


def start_adjusted(x_sim: Sequence[float], y_sim: Sequence[float], x_trial: Sequence[float],
                   y_trial: Sequence[float]) -> Adjusted:
    """Trial minus simulation at the same start (:class:`Adjusted`), from a straight line y(x) on the simulation."""
    from scipy import stats as st

    xs, ys = np.asarray(x_sim, dtype=float), np.asarray(y_sim, dtype=float)
    xt, yt = np.asarray(x_trial, dtype=float), np.asarray(y_trial, dtype=float)
    if xs.size < 3 or xt.size < 1:
        raise ValueError("a regression on the start needs at least 3 simulated runs and 1 trial")
    sxx = float(np.sum((xs - xs.mean()) ** 2))
    slope = float(np.sum((xs - xs.mean()) * (ys - ys.mean())) / sxx) if sxx > 0 else 0.0
    icpt = ys.mean() - slope * xs.mean()
    resid = ys - (icpt + slope * xs)
    df = xs.size - (2 if sxx > 0 else 1)
    s = math.sqrt(float(np.sum(resid ** 2)) / df)
    lever = (xt.mean() - xs.mean()) ** 2 / sxx if sxx > 0 else 0.0
    se = s * math.sqrt(1 / xt.size + 1 / xs.size + lever)
    diff = float(yt.mean() - (icpt + slope * xt.mean()))
    t = diff / se if se > 0 else (0.0 if diff == 0 else math.copysign(math.inf, diff))
    return Adjusted(diff=diff, se=se, df=df, t=t, p=float(2 * st.t.sf(abs(t), df)), slope=slope,
                    n_sim=int(xs.size), n_trial=int(xt.size), x_sim_mean=float(xs.mean()),
                    x_trial_mean=float(xt.mean()), unadjusted=float(yt.mean() - ys.mean()))
