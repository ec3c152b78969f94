"""The report's statistics: differences of means, sign counts, rankings, settling.

Everything here works on numbers the stages already wrote (summaries with
``mean``, ``std`` and ``n``) or on recordings read from disk; nothing is
simulated.

* A difference of two means has the standard error
  ``sqrt(s_a^2 / n_a + s_b^2 / n_b)`` (Welch), not the spread of one run.
* A set of differences that share a sign more often than chance allows
  (two-sided sign test) is a systematic bias, whatever each z says.
* Two laws are ranked when their means differ by more than ``RESOLVE_Z``
  standard errors; otherwise the ranking is not resolved, and
  ``repeats_to_resolve`` says how many repeats per law would resolve the
  observed difference at the observed spread.
* Settling is judged in a band no narrower than one ADC code plus the noise:
  a quantised angle cannot settle inside its own code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np

RESOLVE_Z = 2.0          # a difference is resolved beyond 2 standard errors (about 95 %)
BIAS_P = 0.05            # the sign test flags a bias below this two-sided p
NOISE_SIGMAS = 2.0       # the settling band adds this many noise sigmas to one ADC code


@dataclass(frozen=True)
class Difference:
    """``b - a`` of two means with its standard error."""

    diff: float
    se: float
    n_a: int
    n_b: int

    @property
    def z(self) -> float:
        if self.se > 0:
            return self.diff / self.se
        return 0.0 if self.diff == 0 else math.copysign(math.inf, self.diff)

    @property
    def resolved(self) -> bool:
        return abs(self.z) > RESOLVE_Z


def difference(mean_a: float, std_a: float, n_a: int, mean_b: float, std_b: float, n_b: int) -> Difference:
    """``mean_b - mean_a`` and its standard error ``sqrt(s_a^2/n_a + s_b^2/n_b)``."""
    if n_a < 1 or n_b < 1:
        raise ValueError("a mean needs at least one sample")
    return Difference(mean_b - mean_a, math.sqrt(std_a ** 2 / n_a + std_b ** 2 / n_b), int(n_a), int(n_b))


def sign_test(diffs: Iterable[float]) -> dict[str, float]:
    """Positive and negative counts of ``diffs`` (zeros dropped) and the two-sided sign-test p."""
    d = [x for x in diffs if x != 0 and math.isfinite(x)]
    pos = sum(x > 0 for x in d)
    n = len(d)
    if n == 0:
        return {"positive": 0, "negative": 0, "n": 0, "p": 1.0, "biased": False}
    from scipy.stats import binomtest

    p = float(binomtest(pos, n, 0.5).pvalue)
    return {"positive": pos, "negative": n - pos, "n": n, "p": p, "biased": bool(p < BIAS_P)}


def repeats_to_resolve(diff: float, std_a: float, std_b: float, z: float = RESOLVE_Z) -> int | None:
    """Repeats per law (equal for both) that put ``diff`` beyond ``z`` standard errors.

    From ``|diff| > z sqrt((s_a^2 + s_b^2) / n)``: ``n > z^2 (s_a^2 + s_b^2) / diff^2``.
    ``None`` when the difference is zero (no number of repeats resolves it).
    """
    if diff == 0:
        return None
    return max(2, math.floor(z ** 2 * (std_a ** 2 + std_b ** 2) / diff ** 2) + 1)


def ranking(means: Mapping[str, Mapping[str, float]], key: str) -> dict:
    """Laws ordered by ``key`` (lowest first) and, per neighbouring pair, whether the order is resolved.

    ``means`` maps a law to ``{key: mean, key_std: std, "n" or "repeats": n}``.
    """
    laws = sorted((law for law, m in means.items() if key in m), key=lambda law: means[law][key])
    pairs = []
    for a, b in zip(laws, laws[1:]):
        ma, mb = means[a], means[b]
        na, nb = int(ma.get("repeats", ma.get("n", 1))), int(mb.get("repeats", mb.get("n", 1)))
        sa, sb = ma.get(f"{key}_std", 0.0), mb.get(f"{key}_std", 0.0)
        d = difference(ma[key], sa, na, mb[key], sb, nb)
        pairs.append({"lower": a, "higher": b, "diff": d.diff, "se": d.se, "z": d.z, "resolved": d.resolved,
                      "repeats_needed": None if d.resolved else repeats_to_resolve(d.diff, sa, sb),
                      "repeats": min(na, nb)})
    return {"order": laws, "pairs": pairs, "resolved": all(p["resolved"] for p in pairs)}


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
