"""The fault tests of a free swing (pipeline/identify/drop_faults.py): what stands out, the swing's asymmetry.

End to end (a known truth with each fault injected, through the friction fit) in
``test_friction_faults.py``; here the pieces on swings whose asymmetry is known exactly.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from pipeline.identify.drop_faults import MATERIAL, Z_FAULT, _stands_out, asymmetry

CENTRE = math.pi          # hanging


def _swing(bend_positive: float = 1.0) -> SimpleNamespace:
    """A 4-s decaying swing about hanging at 1 kHz, its positive side read ``bend_positive`` times too large."""
    t = np.arange(4000) * 1e-3
    dev = 0.3 * np.exp(-0.2 * t) * np.cos(2 * math.pi * 1.3 * t + 0.2)
    dev = np.where(dev > 0, bend_positive * dev, dev)
    return SimpleNamespace(t_s=t, theta_rad=CENTRE + dev)


def test_a_linear_sensor_swings_symmetrically():
    a = asymmetry(_swing(), CENTRE)
    # an exponential decay divides out exactly (geometric mean of the neighbours); what remains is the
    # 1-ms sampling of each extreme and of each crossing (1 ms of a 385-ms half period: 0.3%)
    assert a["amplitude_ratio"] == pytest.approx(1.0, abs=1e-3)
    assert a["half_period_ratio"] == pytest.approx(1.0, abs=6e-3)
    assert a["swings"] >= 4


def test_a_sensor_bent_on_one_side_shows_its_bend_in_the_amplitude_ratio():
    a = asymmetry(_swing(1.1), CENTRE)
    assert a["amplitude_ratio"] == pytest.approx(1.1, abs=1.1e-3)
    assert a["half_period_ratio"] == pytest.approx(1.0, abs=6e-3)     # the timing is the clock's, unbent


def test_too_few_crossings_give_no_asymmetry():
    w = _swing()
    short = SimpleNamespace(t_s=w.t_s[:1000], theta_rad=w.theta_rad[:1000])   # 1 s: under 5 crossings
    assert asymmetry(short, CENTRE) is None


def test_a_fault_stands_out_only_when_it_is_both_significant_and_material():
    rms = 1.0
    below = (1.0 - MATERIAL) * rms * 0.99
    assert _stands_out(Z_FAULT * 1.01, below, rms, Z_FAULT)
    assert not _stands_out(Z_FAULT * 0.99, below, rms, Z_FAULT)          # not significant
    assert not _stands_out(Z_FAULT * 10, (1.0 - MATERIAL) * rms * 1.01, rms, Z_FAULT)   # removes too little
    assert _stands_out(-Z_FAULT * 1.01, below, rms, Z_FAULT)             # either sign
