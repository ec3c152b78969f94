"""The solver's stop is the optimum: the test on the cost, the polishing, the bounds.

A known problem, an exponential decay ``y = a exp(-b t) + c`` with seeded noise: its
optimum is where the gradient vanishes, and a stop there must say so (``gap`` below
``GAP_TOL``) while a point one standard error away must not (its gap is about 1: the
squared distance in standard errors).
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.identify import lsq

T = np.linspace(0, 5, 400)
Y = 2.0 * np.exp(-0.7 * T) + 0.3 + 0.01 * np.random.default_rng(3).standard_normal(T.size)


def fun(x):
    return Y - (x[0] * np.exp(-x[1] * T) + x[2])


def jac(x):
    e = np.exp(-x[1] * T)
    return -np.column_stack([e, -x[0] * T * e, np.ones_like(T)])


LO, HI = np.full(3, -np.inf), np.full(3, np.inf)


def test_the_stop_is_the_optimum_to_machine_precision_from_any_start():
    stops = [lsq.solve(fun, jac, np.array(x0), LO, HI, 200) for x0 in ([1.0, 0.1, 0.0], [5.0, 3.0, 1.0])]
    for s in stops:
        assert s.converged and s.gap < lsq.GAP_TOL
    # Far below the eight significant digits written: the two starts agree to 1e-13 relative.
    assert np.all(np.abs(stops[0].x - stops[1].x) <= 1e-13 * np.abs(stops[0].x))


def test_a_point_one_stderr_off_fails_the_cost_test():
    s = lsq.solve(fun, jac, np.array([1.0, 0.1, 0.0]), LO, HI, 200)
    cov = np.linalg.inv(s.jac.T @ s.jac) * s.cost / (T.size - 3)
    off = s.x + np.array([math.sqrt(cov[0, 0]), 0.0, 0.0])
    gap, step = lsq.gauss_newton_gap(jac(off), fun(off), off, LO, HI)
    # The squared distance in standard errors: cov_00 (cov^-1)_00 for a move along a parameter's own axis
    # (1 if it were uncorrelated, more as the others cannot take up its move); 5% for the curvature.
    want = cov[0, 0] * np.linalg.inv(cov)[0, 0]
    assert abs(gap / want - 1) < 0.05 and gap > lsq.GAP_TOL
    assert np.linalg.norm(off + step - s.x) < 1e-3 * np.linalg.norm(off - s.x)


def test_a_bound_the_step_would_cross_holds_the_parameter():
    """With c held at 0.5 (its lower bound, above the optimum's 0.3) the gap counts only what a bounded
    step can gain: the free parameters' optimum given c, not the unbounded one."""
    lo = np.array([-np.inf, -np.inf, 0.5])
    s = lsq.solve(fun, jac, np.array([1.0, 0.1, 0.6]), lo, HI, 200)
    assert s.active[2] == -1 and s.x[2] == 0.5 and s.converged
    assert lsq.active_bounds(np.array([0.5 + 1e-12, 1.0]), np.array([0.5, 0.0]), np.array([np.inf, np.inf]))[0] == -1
