"""The Newey-West sum by FFT is statsmodels' ``S_hac_simple`` (to rounding), for short and long windows."""

from __future__ import annotations

import numpy as np
import pytest
from statsmodels.stats.sandwich_covariance import S_hac_simple

from pipeline.identify.hac import hac_meat


@pytest.mark.parametrize("lags", [0, 3, 40, 999])
def test_fft_sum_equals_the_direct_sum(lags):
    """A random walk's scores (strongly correlated, as a misfit's are): equal to 1e-13 of the largest
    entry, the rounding of sums over three thousand products."""
    x = np.cumsum(np.random.default_rng(lags).standard_normal((3000, 4)), axis=0) * 1e-3
    want = S_hac_simple(x, nlags=lags)
    assert np.abs(hac_meat(x, lags) - want).max() <= 1e-13 * np.abs(want).max()
