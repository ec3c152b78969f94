"""The Newey-West sum by FFT is statsmodels' ``S_hac_simple`` (to rounding), for short and long windows;
the autocorrelation is statsmodels' ``acf`` (bit for bit)."""

from __future__ import annotations

import numpy as np
import pytest
from statsmodels.compat.scipy import _next_regular as statsmodels_next_regular
from statsmodels.stats.sandwich_covariance import S_hac_simple
from statsmodels.tsa.stattools import acf as statsmodels_acf

from pipeline.identify.hac import _next_regular, acf, hac_meat


@pytest.mark.parametrize("lags", [0, 3, 40, 999])
def test_fft_sum_equals_the_direct_sum(lags):
    """A random walk's scores (strongly correlated, as a misfit's are): equal to 1e-13 of the largest
    entry, the rounding of sums over three thousand products."""
    x = np.cumsum(np.random.default_rng(lags).standard_normal((3000, 4)), axis=0) * 1e-3
    want = S_hac_simple(x, nlags=lags)
    assert np.abs(hac_meat(x, lags) - want).max() <= 1e-13 * np.abs(want).max()


def test_fft_length_is_the_next_5_smooth_number():
    assert [_next_regular(n) for n in range(1, 5000)] == [statsmodels_next_regular(n) for n in range(1, 5000)]
    assert _next_regular(2 * 20_000 + 1) == 40_500 == 2**2 * 3**4 * 5**3


@pytest.mark.parametrize("n", [2, 7, 500, 4097, 20_000])
def test_autocorrelation_is_statsmodels_bit_for_bit(n):
    """The motor fit's HAC window comes from where the residuals' autocorrelation dies out: the same
    operations as statsmodels' in its order give the same numbers, not merely close ones (a window
    one lag longer moves every standard error the fit writes)."""
    rng = np.random.default_rng(n)
    r = np.cumsum(rng.standard_normal(n)) * 1e-3 + 0.2 * rng.standard_normal(n) * 1e-3
    nlags = max(1, min(n // 4, 5000))
    want = statsmodels_acf(r - r.mean(), nlags=nlags, fft=True)
    got = acf(r - r.mean(), nlags=nlags)
    assert got.shape == want.shape and np.array_equal(got, want)
