"""The drop model's exact Jacobian: forward sensitivities against a complex step, the rod step against the plant.

Three implementations of one arithmetic, held together: :func:`pipeline.model.plant.step`
(the simulator's), :func:`pipeline.identify.drop_model.rod_step` (the same for the rod
alone, real or complex) and :mod:`pipeline.identify.drop_sensitivity` (its forward
derivatives). Agreement is to rounding: the complex step is exact to machine precision,
so the two derivatives differ only by the sums' rounding (1e-10 of the largest column
allows for the thousands of steps they accumulate over).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.identify.drop_model import response, response_derivative, rod_step, scaled_plant
from pipeline.identify.drop_sensitivity import free_response_grad
from pipeline.model.plant import step


def test_the_rod_step_is_the_plants_step_bit_for_bit():
    """Random states, rates near the stick threshold included, three step lengths: the same numbers."""
    rng = np.random.default_rng(0)
    a, c, d, e = 20.0, 0.05, 0.5, 0.01
    p = scaled_plant(a, c, d, e)
    for _ in range(3000):
        th = rng.uniform(-4, 4)
        w = rng.choice([rng.uniform(-5, 5), rng.uniform(-1e-3, 1e-3)])
        dt = float(rng.choice([1e-3, 1e-5, 2e-3]))
        x4 = np.array([th, w, 0.0, 0.0])
        x2 = np.array([th, w])
        assert step(x4, 0.0, 0.0, 0.0, 0.0, p, dt) == rod_step(x2, a, c, d, e, dt)
        assert x2[0] == x4[0] and x2[1] == x4[1]


CASES = {
    "decay to rest": (np.array([20.0, 0.05, 0.3, 0.01]), 2.5, 0.0, np.arange(0, 30, 0.002)),
    "irregular times, under way": (np.array([21.4, 0.02, 0.035, 0.012]), math.pi + 1.2, 0.3,
                                   np.sort(np.random.default_rng(1).uniform(-0.1, 30, 15000))),
    "fast rod, truncated": (np.array([114.0, 0.4, 2.0, 0.0]), 1.6, -2.0, np.arange(0, 5, 0.001024)),
}


# 6 s of CPU from an empty numba cache (the 30-s decay at 500 Hz in complex numbers; the complex
# compilation itself stays in the default tier, in test_the_complex_step_is_the_derivative): the slow
# tier, which CI runs
@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_forward_sensitivities_equal_the_complex_step(case):
    ratios, th0, om0, tau = CASES[case]
    D = np.eye(7)
    th, om, dth = np.empty(tau.size), np.empty(tau.size), np.empty((tau.size, 7))
    free_response_grad(*ratios, th0, om0, tau, 1e-3, D, th, om, dth)
    th_ref, om_ref = response(ratios, th0, om0, tau, 1e-3)
    # The same arithmetic for the values (two compiled functions: equal to the last bits' rounding).
    assert np.abs(th - th_ref).max() <= 1e-13 and np.abs(om - om_ref).max() <= 1e-12
    for k in range(7):
        ref = response_derivative(ratios, th0, om0, tau, 1e-3, D[:, k])
        assert np.abs(dth[:, k] - ref).max() <= 1e-10 * max(np.abs(ref).max(), 1e-12), k


def test_the_complex_step_is_the_derivative():
    """Central differences (step 1e-6 relative: truncation and rounding both near 1e-9) agree with
    the complex step to 1e-6 of the column: it is the derivative, not another number."""
    ratios, th0, om0, tau = CASES["decay to rest"]
    for k in range(4):
        d = np.zeros(7)
        d[k] = 1.0
        cs = response_derivative(ratios, th0, om0, tau, 1e-3, d)
        h = 1e-6 * ratios[k]
        up, down = ratios.copy(), ratios.copy()
        up[k] += h
        down[k] -= h
        fd = (response(up, th0, om0, tau, 1e-3)[0] - response(down, th0, om0, tau, 1e-3)[0]) / (2 * h)
        assert np.abs(fd - cs).max() <= 1e-6 * np.abs(cs).max(), k
