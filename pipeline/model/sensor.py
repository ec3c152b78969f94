"""The angle sensor: a multi-turn potentiometer on the ADC (docs/model.md section 7).

The ADC code is ``floor(theta / q + c0 + 0.5 + noise)``, clipped to the ADC's
range, where ``q`` is the rod angle per count and ``c0`` the (real-valued) ADC
reading at upright: ``c0 = 512.0`` puts upright at the centre of code 512,
``512.5`` on the edge between 512 and 513. The firmware converts back with
its calibration, ``theta_meas = (code - c0_cal) q``.

Noise is drawn from a counter-based generator (splitmix64 + Box-Muller) with
its state passed in, so a batch of trajectories is repeatable whatever the
thread schedule.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pipeline._jitcache import kernel
from pipeline.model.plant import ADC_C0, ADC_NCODES, ADC_NOISE, ADC_Q


@kernel
def rng_next(state: NDArray[np.uint64]) -> np.uint64:
    """splitmix64: advance ``state`` (a 1-element uint64 array) and return 64 random bits."""
    state[0] += np.uint64(0x9E3779B97F4A7C15)
    z = state[0]
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    bits: np.uint64 = z ^ (z >> np.uint64(31))
    return bits


@kernel
def rng_normal(state: NDArray[np.uint64]) -> float:
    """A standard normal deviate (Box-Muller on two 53-bit uniforms in (0, 1))."""
    u1 = (float(rng_next(state) >> np.uint64(11)) + 0.5) * 2.0**-53
    u2 = (float(rng_next(state) >> np.uint64(11)) + 0.5) * 2.0**-53
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@kernel
def adc_input(theta: float, p: NDArray[np.float64], state: NDArray[np.uint64]) -> float:
    """What the ADC converts, in counts before its floor: ``theta / q + c0 + 0.5 + noise``."""
    x: float = theta / p[ADC_Q] + p[ADC_C0] + 0.5
    if p[ADC_NOISE] > 0.0:
        x += p[ADC_NOISE] * rng_normal(state)
    return x


@kernel
def adc_code(theta: float, p: NDArray[np.float64], state: NDArray[np.uint64]) -> float:
    """The ADC's reading of rod angle ``theta`` [rad] (an integer-valued float)."""
    code = math.floor(adc_input(theta, p, state))
    top: float = p[ADC_NCODES] - 1.0
    return 0.0 if code < 0.0 else (top if code > top else code)


def quantise(theta: ArrayLike, rad_per_count: float, upright_counts: float) -> NDArray[np.float64]:
    """Noise-free ADC codes of an array of angles (for recordings and tests)."""
    codes: NDArray[np.float64] = np.floor(np.asarray(theta) / rad_per_count + upright_counts + 0.5)
    return codes
