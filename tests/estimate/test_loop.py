"""The estimator in the loop: steady-state gains, parity with the loop, and the closed loop.

In the loop: ``--sensing adc --thdd estimate``, the paper's PD
and SMC gains from 5 deg, 500 Hz, 3-turn pot; the model-aided fixed-gain
estimator (``control.estimator = kalman_model``) against raw finite differences.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from pipeline.estimate import models
from pipeline.sim.estimator_merit import ensemble, loop_metrics, with_estimator, adc_params
from pipeline.control.controller import kf_predict
from pipeline.estimate.loop import fixed_gain_filter, fixed_gains, gain_vector, steady_state
from pipeline.model.params import load_params
from pipeline.sim.runner import simulate
from tests import inprocess

from tests.paths import ROOT
PARAMS = load_params(ROOT / "params.yaml", ["control.thdd=estimate"])
Q_STEP = PARAMS.sensor.rad_per_count
TS = 1.0 / PARAMS.control.rate_hz


@pytest.mark.parametrize("kind", ["kinematic", "model"])
def test_riccati_gain_is_filterpys_converged_gain(kind):
    model = models.from_params(PARAMS, kind)
    kf = KalmanFilter(dim_x=3, dim_z=1)
    kf.F, kf.Q, kf.R, kf.H = model.F, model.Q, np.array([[model.R]]), np.array([[1.0, 0.0, 0.0]])
    kf.P = np.diag([model.R, 1.0, 4.0])
    for _ in range(20000):          # 40 s at 500 Hz: far past the slowest filter pole
        kf.predict()
        kf.update(np.array([0.0]))
    np.testing.assert_allclose(steady_state(model)["K"], kf.K.ravel(), rtol=1e-6)
    assert fixed_gains(PARAMS, kind).K_linear == pytest.approx(list(kf.K.ravel()), rel=1e-6)


@pytest.mark.parametrize("kind", ["kinematic", "model"])
def test_fixed_gain_recursion_matches_filterpy_once_converged(kind):
    rng = np.random.default_rng(21)
    n = 6000
    t = np.arange(n) * TS
    z = np.floor((0.2 * np.sin(2 * np.pi * 0.8 * t)) / Q_STEP + 0.5) * Q_STEP
    w = rng.normal(0, 1.0, n) if kind == "model" else np.zeros(n)
    g = fixed_gains(PARAMS, kind)
    ours = fixed_gain_filter(g, z, w=w, linear=True)
    model = models.from_params(PARAMS, kind)
    kf = KalmanFilter(dim_x=3, dim_z=1)
    kf.F, kf.Q, kf.R, kf.H = model.F, model.Q, np.array([[model.R]]), np.array([[1.0, 0.0, 0.0]])
    kf.B = model.B.reshape(3, 1)
    kf.x = np.array([z[0], 0.0, 0.0])
    kf.P = np.diag([model.R, 1.0, 4.0])
    ref = np.empty((n, 3))
    for k in range(n):
        if k > 0:
            kf.predict(u=np.array([w[k - 1]]))
        kf.update(np.array([z[k]]))
        ref[k] = kf.x
    late = slice(n // 2, None)  # after 6 s the gains agree to 1e-9 and the start is forgotten
    np.testing.assert_allclose(ours[late, 0], ref[late, 0], atol=1e-6 * Q_STEP)
    np.testing.assert_allclose(ours[late, 1], ref[late, 1], atol=1e-6 * Q_STEP / TS)
    # early on they differ (the Kalman gain is still converging): the test can tell them apart
    assert np.max(np.abs(ours[:50, 1] - ref[:50, 1])) > 1e-3


def test_loop_runs_the_python_recursion():
    """The compiled controller's estimate equals :func:`fixed_gain_filter` on what it measured."""
    p = with_estimator(adc_params(PARAMS), "kalman_model")
    r = simulate(p, "smc")
    g = fixed_gains(p)
    k = np.arange(0, r.t.size - 1, round(TS / p.sim.dt))
    w = models.known_acceleration(p, r.theta_meas[k], r.v_alpha[k], r.v_beta[k])
    x = fixed_gain_filter(g, r.theta_meas[k], w=w)
    # the same float64 recursion, compiled and in numpy: agreement to rounding, far below the
    # smallest rate the loop can resolve (one ADC step per second, 0.018 rad/s)
    np.testing.assert_allclose(r.theta_dot_hat[k], x[:, 1], atol=1e-9)


def test_gains_are_plain_and_at_the_controller_rate():
    g = fixed_gains(PARAMS.replace(control=dataclasses.replace(PARAMS.control, rate_hz=1000.0)), "model")
    assert g.ts == pytest.approx(1e-3) and g.F[0][1] == pytest.approx(1e-3)
    assert all(isinstance(v, float) for v in g.K) and len(g.K) == 3
    assert g.deadzone_rad == pytest.approx(Q_STEP / 2)


def test_prediction_decelerates_a_coasting_rod_by_its_friction_with_drag():
    """Between code changes the model-aided prediction slows the rod by (Cv + Cq |thd|) |thd| + Cc over I_rod."""
    p = PARAMS.replace(friction=dataclasses.replace(PARAMS.friction, Cq=0.003))
    g = fixed_gains(p, "model")
    i_rod = models.rod_inertias(p)[2]
    assert g.friction == pytest.approx((p.friction.Cv / i_rod, p.friction.Cc / i_rod, 0.003 / i_rod))
    c = gain_vector(g)
    for x1 in (3.0, -3.0):
        # no input and no disturbance: friction is the only acceleration over the period
        _, p1, _ = kf_predict(c, 0.0, x1, 0.0, 0.0)
        fr = (p.friction.Cv * abs(x1) + p.friction.Cc + 0.003 * x1 * x1) / i_rod
        assert p1 == pytest.approx(x1 - np.sign(x1) * fr * TS, rel=1e-12)
    # params without drag: eq. 8's deceleration, Cq thd^2 / I_rod less of it over the period
    _, with_drag, _ = kf_predict(c, 0.0, 3.0, 0.0, 0.0)
    _, without, _ = kf_predict(gain_vector(fixed_gains(PARAMS, "model")), 0.0, 3.0, 0.0, 0.0)
    assert without - with_drag == pytest.approx(0.003 * 9.0 / i_rod * TS, rel=1e-9)


@pytest.fixture(scope="module")
def default_point():
    return {(law, est): loop_metrics(PARAMS, law, est)
            for law in ("pd", "smc") for est in ("fd", "kalman_model")}


@pytest.mark.parametrize("law", ["pd", "smc"])
def test_in_loop_rms_voltage_beats_raw_fd(default_point, law):
    fd, kf = default_point[(law, "fd")], default_point[(law, "kalman_model")]
    assert not kf["fell"]
    assert kf["rms_v"] < fd["rms_v"], (fd, kf)


@pytest.mark.parametrize("law", ["pd", "smc"])
def test_in_loop_iae_beats_raw_fd(default_point, law):
    fd, kf = default_point[(law, "fd")], default_point[(law, "kalman_model")]
    assert kf["iae"] < fd["iae"], (fd, kf)


@pytest.mark.parametrize("law", ["pd", "smc"])
def test_in_loop_beats_raw_fd_over_calibrations_and_initial_angles(law):
    """Where upright falls in its code moves one run's IAE by several deg s (docs/model.md
    section 7); over 3 calibrations x 3 initial angles the estimator wins on both indices."""
    fd = ensemble(PARAMS, law, "fd")
    kf = ensemble(PARAMS, law, "kalman_model")
    assert kf["iae"] < fd["iae"], (fd["iae"], kf["iae"])
    assert kf["rms_v"] < 0.5 * fd["rms_v"], (fd["rms_v"], kf["rms_v"])
    wins = sum(k["iae"] < f["iae"] and k["rms_v"] < f["rms_v"] for f, k in zip(fd["runs"], kf["runs"]))
    assert wins >= 7  # PD 8/9, SMC 7/9 when measured


def test_rwp_simulate_with_the_kalman_estimator():
    for est in ("kalman", "kalman_model"):
        out = inprocess.rwp("simulate", "--sensing", "adc",
                              "--thdd", "estimate", "--set", f"control.estimator={est}",
                              "--params", str(ROOT / "params.yaml"), cwd=ROOT)
        assert out.returncode == 0, out.stderr
        assert "IAE" in out.stdout
