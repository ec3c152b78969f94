"""The torque allocation between the wheels (pipeline/control/allocation.py): each sums to the demand."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.control.allocation import CODES, allocate
from pipeline.sim.runner import simulate
from tests.conftest import with_overrides


@pytest.mark.parametrize("name", list(CODES))
def test_each_allocation_sums_to_the_demand(name):
    c1, c2 = 1.2705e-3, 6.5e-4
    for u in (-0.3, -1e-4, 0.0, 0.02, 0.7):
        a, b, d1, d2 = allocate(u, c1, c2, CODES[name], 0.3)
        assert c1 * a + c2 * b == pytest.approx(u, rel=1e-12, abs=1e-15)
        if name == "wheel1":
            assert (d1, d2, b) == (1.0, 0.0, 0.0)
        if name == "wheel2":
            assert (d1, d2, a) == (0.0, 1.0, 0.0)
        if name == "equal_torque":
            assert c1 * a == pytest.approx(c2 * b)
        if name == "equal_accel":
            assert a == pytest.approx(b)


def test_single_wheel_allocation_leaves_the_idle_motor_unpowered():
    res = simulate(with_overrides("control.allocation=wheel1"), "smc")
    assert np.all(res.v_beta == 0.0) and np.abs(res.v_alpha).max() > 0
    assert not res.metrics.fell
