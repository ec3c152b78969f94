"""The compiled filter and smoother against filterpy on the same data (two implementations, one answer)."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter, rts_smoother
from numba import njit

from pipeline.estimate import kalman, models
from pipeline.model.params import Params

PARAMS = Params()
Q_STEP = PARAMS.sensor.rad_per_count          # ADC step [rad]
TS = 1.0 / PARAMS.control.rate_hz
# same float64 recursion in another order: agreement to a millionth of an ADC step
ATOL_THETA = 1e-6 * Q_STEP
ATOL_RATE = 1e-6 * Q_STEP / TS


def swing(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quantised angle of a seeded random swing, its input acceleration, and a loss mask."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * TS
    theta = 0.3 * np.sin(2 * np.pi * 0.7 * t) + 0.1 * np.sin(2 * np.pi * 1.9 * t + 1.0)
    z = np.floor(theta / Q_STEP + 0.5) * Q_STEP
    w = rng.normal(0.0, 2.0, n)
    lost = rng.random(n) < 0.05
    lost[0] = False
    return z, w, lost


def filterpy_run(model: models.StateSpace, z, w, lost, x0, P0):
    kf = KalmanFilter(dim_x=3, dim_z=1)
    kf.F, kf.Q, kf.R = model.F, model.Q, np.array([[model.R]])
    kf.H = np.array([[1.0, 0.0, 0.0]])
    kf.B = model.B.reshape(3, 1)
    kf.x, kf.P = x0.copy(), P0.copy()
    xs, Ps, ll = [], [], 0.0
    for k in range(z.size):
        if k > 0:
            kf.predict(u=np.array([w[k - 1]]))
        if not lost[k]:
            kf.update(np.array([z[k]]))
            ll += kf.log_likelihood
        xs.append(kf.x.copy())
        Ps.append(kf.P.copy())
    return np.array(xs), np.array(Ps), ll


@pytest.mark.parametrize("kind", ["kinematic", "model"])
def test_filter_matches_filterpy_with_lost_samples(kind):
    z, w, lost = swing(1500, seed=11)
    model = models.from_params(PARAMS, kind)
    w_in = w if kind == "model" else np.zeros_like(w)
    x0 = np.array([z[0], 0.0, 0.0])
    P0 = kalman.default_prior(model)
    zz = np.where(lost, np.nan, z)
    ours = kalman.kalman_filter(model, zz, w=w_in, x0=x0, P0=P0)
    xs, Ps, ll = filterpy_run(model, z, w_in, lost, x0, P0)
    np.testing.assert_allclose(ours.x[:, 0], xs[:, 0], atol=ATOL_THETA)
    np.testing.assert_allclose(ours.x[:, 1], xs[:, 1], atol=ATOL_RATE)
    np.testing.assert_allclose(ours.x[:, 2], xs[:, 2], atol=ATOL_RATE / TS)
    np.testing.assert_allclose(ours.P, Ps, rtol=1e-7, atol=1e-15)
    assert ours.log_likelihood == pytest.approx(ll, rel=1e-9)
    assert ours.n_scored == int((~lost).sum())


def test_lost_sample_is_a_prediction_not_an_interpolation():
    z, w, lost = swing(600, seed=5)
    model = models.from_params(PARAMS, "model")
    zz = np.where(lost, np.nan, z)
    est = kalman.kalman_filter(model, zz, w=w)
    k = np.flatnonzero(lost)
    k = k[k > 0]
    pred = est.x[k - 1] @ model.F.T + np.outer(w[k - 1], model.B)
    np.testing.assert_allclose(est.x[k], pred, atol=ATOL_THETA)
    # and the uncertainty grows there instead of shrinking
    assert np.all(est.std[k, 0] > est.std[k - 1, 0])


def test_a_read_only_recording_runs_the_filter_already_compiled():
    # a pandas column or a memory-mapped file hands over a read-only array, which numba types apart
    # from a writable one: without the writable copy every process compiled the filter twice
    z, w, _ = swing(200, seed=7)
    model = models.from_params(PARAMS, "model")
    kalman.kalman_filter(model, z, w=w)
    compiled = set(kalman._filter.signatures)
    z_ro, w_ro = z.copy(), w.copy()
    z_ro.flags.writeable = w_ro.flags.writeable = False
    est = kalman.kalman_filter(model, z_ro, w=w_ro)
    assert set(kalman._filter.signatures) == compiled
    np.testing.assert_array_equal(est.x, kalman.kalman_filter(model, z, w=w).x)


def test_kinematic_smoother_matches_filterpy():
    z, w, lost = swing(1500, seed=3)
    model = models.from_params(PARAMS, "kinematic")
    zz = np.where(lost, np.nan, z)
    filt, smooth = kalman.rts_smoother(model, zz)
    xs, Ps, _ = filterpy_run(model, z, np.zeros_like(w), lost, filt.x[0] * 0 + np.array([z[0], 0, 0]),
                             kalman.default_prior(model))
    xr, Pr, _, _ = rts_smoother(xs, Ps, [model.F] * z.size, [model.Q] * z.size)
    np.testing.assert_allclose(smooth.x[:, 0], xr[:, 0], atol=ATOL_THETA)
    np.testing.assert_allclose(smooth.x[:, 1], xr[:, 1], atol=ATOL_RATE)
    np.testing.assert_allclose(smooth.P, Pr, rtol=1e-6, atol=1e-14)


def test_model_aided_smoother_by_superposition():
    """filterpy's smoother has no input; by linearity, smoothing ``z - H x_det`` and adding
    the input's deterministic response ``x_det`` must give our smoother with the input."""
    z, w, lost = swing(1200, seed=8)
    model = models.from_params(PARAMS, "model")
    x_det = np.zeros((z.size, 3))
    for k in range(1, z.size):
        x_det[k] = model.F @ x_det[k - 1] + model.B * w[k - 1]
    x0 = np.array([z[0], 0.0, 0.0])
    P0 = kalman.default_prior(model)
    _, smooth = kalman.rts_smoother(model, np.where(lost, np.nan, z), w=w, x0=x0, P0=P0)
    xs, Ps, _ = filterpy_run(model, z - x_det[:, 0], np.zeros_like(w), lost, x0, P0)
    xr, _, _, _ = rts_smoother(xs, Ps, [model.F] * z.size, [model.Q] * z.size)
    np.testing.assert_allclose(smooth.x[:, 0], xr[:, 0] + x_det[:, 0], atol=1e-4 * Q_STEP)
    np.testing.assert_allclose(smooth.x[:, 1], xr[:, 1] + x_det[:, 1], atol=1e-4 * Q_STEP / TS)


def test_smoother_is_never_less_certain_than_the_filter():
    z, w, lost = swing(800, seed=2)
    model = models.from_params(PARAMS, "kinematic")
    filt, smooth = kalman.rts_smoother(model, np.where(lost, np.nan, z))
    assert np.all(smooth.std <= filt.std * (1 + 1e-9))
    assert np.all(smooth.std[:-50, 1] < filt.std[:-50, 1])


def test_friction_option_takes_the_estimate_off_the_input():
    """With ``friction = (Cv, Cc) / I_rod`` the input applied after sample k is
    ``w[k] - sgn(thd_k) (Cv |thd_k| + Cc) / I_rod`` at the filtered rate (paper eq. 8)."""
    z, w, lost = swing(400, seed=9)
    fr = (0.13, 0.45)
    m = models.model_aided(TS, 1.0, 0.03, models.measurement_variance(PARAMS), fr)
    est = kalman.kalman_filter(m, np.where(lost, np.nan, z), w=w)
    thd = est.x[:, 1]
    expected = w - np.sign(thd) * (fr[0] * np.abs(thd) + fr[1])
    np.testing.assert_allclose(est.w, expected, atol=1e-12)
    plain = kalman.kalman_filter(models.model_aided(TS, 1.0, 0.03, m.R), np.where(lost, np.nan, z), w=w)
    np.testing.assert_array_equal(plain.w, w)


def _fma_exact(a: float, b: float, c: float) -> float:
    """``a * b + c`` rounded once: exact rational arithmetic, then one rounding to float64."""
    from fractions import Fraction

    return float(Fraction(a) * Fraction(b) + Fraction(c))


def _awkward_floats(rng, n: int) -> np.ndarray:
    """Signed floats over twenty decades, a fifth of them zeros of either sign (the transition's)."""
    v = rng.standard_normal(n) * 10.0 ** rng.uniform(-10, 10, n)
    zeros = rng.random(n) < 0.2
    v[zeros] = np.where(rng.random(zeros.sum()) < 0.5, 0.0, -0.0)
    return v


def test_written_out_products_round_as_fused_multiply_adds_in_order():
    """The filter's 3 x 3 products: a matrix element is fma(a2, b2, fma(a1, b1, a0 b0)), a
    matrix-vector element fma(a2, x2, fma(a0, x0, a1 x1)), each step rounded once, and a zero
    comes out +0 (what the BLAS they replace writes)."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        a0, a1, a2, b0, b1, b2 = _awkward_floats(rng, 6)
        gemm = _fma_exact(a2, b2, _fma_exact(a1, b1, a0 * b0))
        gemv = _fma_exact(a2, b2, _fma_exact(a0, b0, a1 * b1))
        got_mm = kalman._gemm_element(a0, a1, a2, b0, b1, b2)
        got_mv = kalman._gemv_element(a0, a1, a2, b0, b1, b2)
        assert got_mm == gemm and got_mv == gemv, (a0, a1, a2, b0, b1, b2)
        assert not (got_mm == 0.0 and np.signbit(got_mm)) and not (got_mv == 0.0 and np.signbit(got_mv))


@njit(cache=True)
def _blas_products(A, B, x):
    return A @ B, A @ B.T, A @ x


@njit(cache=True)
def _written_products(A, B, x):
    AB, ABt, Ax = np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    kalman._matmul(A, B, AB)
    kalman._matmul_t_plus(A, B, np.zeros((3, 3)), ABt)
    for i in range(3):
        Ax[i] = kalman._gemv_element(A[i, 0], A[i, 1], A[i, 2], x[0], x[1], x[2])
    return AB, ABt, Ax


def _blas_core() -> str:
    from threadpoolctl import threadpool_info

    return ",".join(sorted({str(i.get("architecture")) for i in threadpool_info() if i["user_api"] == "blas"}))


@pytest.mark.skipif(_blas_core() != "Haswell", reason="the products were read off OpenBLAS's Haswell kernels")
def test_written_out_products_equal_the_blas_they_replace():
    """Bit for bit numba's ``@`` (OpenBLAS dgemm and dgemv), on the transition's structure and on
    awkward values: the filter's numbers did not move when its products were written out."""
    rng = np.random.default_rng(11)
    F = models.transition(TS)
    for i in range(500):
        A = F if i % 3 == 0 else _awkward_floats(rng, 9).reshape(3, 3)
        B, x = _awkward_floats(rng, 9).reshape(3, 3), _awkward_floats(rng, 3)
        for want, got in zip(_blas_products(A, B, x), _written_products(A, B, x)):
            assert np.array_equal(want, got) and np.array_equal(np.signbit(want), np.signbit(got)), (A, B, x)
