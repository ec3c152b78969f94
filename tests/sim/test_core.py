"""The compiled loop's batch: every row's metrics are its single run's, bit for bit, whatever the
threads or the order; a failure or Ctrl-C in one thread stops the others."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from pipeline.control.controller import NC, control_vector
from pipeline.estimate.loop import fixed_gains
from pipeline.model import plant
from pipeline.sim import core
from pipeline.sim.runner import run_vector, simulate_batch
from tests.conftest import with_overrides

RIG = ("sim.sensing=adc", "control.estimator=kalman_model", "control.rest.enabled=true")


def rig_rows(n: int, seed: int = 4, duration: float = 10.0):
    """Each law on ``n`` seeded draws as the tuner makes them (ADC noise, upright anywhere on its
    code, 2-10 deg of either sign), the model-aided estimator and rest; the last draw of each law
    starts at 80 deg and falls."""
    prm = with_overrides(*RIG)
    kalman = fixed_gains(prm)
    rng = np.random.default_rng(seed)
    P, C, S = [], [], []
    for law in ("pd", "smc", "pid"):
        for i in range(n):
            p = plant.plant_vector(prm)
            p[plant.ADC_C0] += rng.uniform(-0.5, 0.5)
            p[plant.ADC_NOISE] = rng.uniform(0.0, 0.3)
            th = 80.0 if i == n - 1 else rng.uniform(2.0, 10.0) * rng.choice([-1.0, 1.0])
            P.append(p)
            C.append(control_vector(prm, law, kalman=kalman))
            S.append(run_vector(prm, math.radians(th), seed=int(rng.integers(1, 2**31)), duration=duration))
    return np.array(P), np.array(C), np.array(S)


def single_runs(P, C, S):
    rec = np.empty((core.NR, int(S[:, core.N_STEPS].max()) + 1))
    return np.array([core.run(p, c, s, rec, True)[0] for p, c, s in zip(P, C, S)])


def test_batch_rows_are_their_single_runs_bit_for_bit():
    P, C, S = rig_rows(5)
    single = single_runs(P, C, S)
    batch = simulate_batch(P, C, S)
    np.testing.assert_array_equal(batch, single)           # NaN where NaN (fell: no after-recovery)
    fell = batch[:, core.FELL] > 0
    assert fell.sum() == 3 and fell[4::5].all()             # the 80-deg starts, and only they
    assert np.isnan(batch[fell, core.RMS_V_REC]).all() and not np.isnan(batch[~fell, core.RMS_V_REC]).any()


def test_batch_results_do_not_depend_on_the_threads_or_the_row_order():
    P, C, S = rig_rows(3, seed=9, duration=12.0)   # 108 000 steps: threaded (MIN_THREADED_STEPS)
    one = core.run_batch(P, C, S, threads=1)
    order = np.random.default_rng(0).permutation(len(P))
    many = core.run_batch(P[order], C[order], S[order], threads=4)
    np.testing.assert_array_equal(many, one[order])


@pytest.mark.parametrize("exc", [KeyboardInterrupt, RuntimeError])
def test_an_exception_in_one_chunk_stops_the_batch_and_reaches_the_caller(monkeypatch, exc):
    n = 400    # chunks of 50 rows on two threads
    P, C, S = np.zeros((n, plant.NP)), np.zeros((n, NC)), np.zeros((n, core.NS))
    S[:, core.N_STEPS] = 10_000   # enough to be worth threads
    done = []

    def fake_rows(P, C, S, M, N_VALID, rec, record, lo, hi):
        if lo <= 120 < hi:
            raise exc("row 120")
        time.sleep(5e-3)    # a chunk takes a while, and lets the other thread run
        done.append(lo)

    monkeypatch.setattr(core, "run_rows", fake_rows)
    with pytest.raises(exc, match="row 120"):
        core.run_batch(P, C, S, threads=2)
    # the two first chunks complete; after the failure the other thread starts at most one more
    assert {0, 50} <= set(done) <= {0, 50, 150}
