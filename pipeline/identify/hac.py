"""The Newey-West (Bartlett) long-run covariance of a series of scores, and a series' autocorrelation, by FFT.

``S = G_0 + sum_{l=1..L} (1 - l/(L+1)) (G_l + G_l^T)`` with ``G_l = sum_t x_{t+l} x_t^T``:
the same sum as :func:`statsmodels.stats.sandwich_covariance.S_hac_simple` (a test holds
the two together), but the lags' weighted sum is taken in the frequency domain (one FFT per column and one
small matrix product), so a window of thousands of samples (a clean recording's slowly
varying residual) costs milliseconds instead of a Python loop over the lags.
"""

from __future__ import annotations

import numpy as np


def hac_meat(x: np.ndarray, nlags: int) -> np.ndarray:
    """Bartlett-weighted sum of the lag cross-products of ``x`` (n, p) up to ``nlags``; (p, p)."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    n, p = x.shape
    L = int(max(0, min(nlags, n - 1)))
    if L < 8:            # a few lags: the direct sum, no padding
        S = x.T @ x
        for lag in range(1, L + 1):
            s = x[lag:].T @ x[:-lag]
            S += (1.0 - lag / (L + 1.0)) * (s + s.T)
        direct: np.ndarray = S
        return direct
    # With X_f the columns' DFT (length N >= n + L, no wrap-around), G_l = (1/N) sum_f X_f X_f^H e^{2 pi i f l/N},
    # so A = sum_{l=0..L} w_l G_l = sum_f k_f X_f X_f^H with k = ifft(w): one product of (p, N) by (N, p).
    nfft = 1 << int(np.ceil(np.log2(n + L + 1)))
    X = np.fft.fft(x, nfft, axis=0)
    w = np.zeros(nfft)
    w[:L + 1] = 1.0 - np.arange(L + 1) / (L + 1.0)
    k = np.fft.ifft(w)
    A = ((X * k[:, None]).T @ np.conj(X)).real
    meat: np.ndarray = A + A.T - x.T @ x
    return meat


def _next_regular(target: int) -> int:
    """The smallest 5-smooth number (``2^a 3^b 5^c``) at least ``target`` (``target`` itself up to 6)."""
    if target <= 6:
        return target
    best = 1 << (target - 1).bit_length()        # the next power of two: 5-smooth
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            p2 = 1 << (-(-target // p35) - 1).bit_length()     # the next power of two >= target / p35
            best = min(best, p2 * p35)
            p35 *= 3
        p5 *= 5
    return best


def acf(x: np.ndarray, nlags: int) -> np.ndarray:
    """Autocorrelation of ``x`` at lags ``0..nlags`` (the biased estimate, demeaned, by FFT).

    The same numbers, bit for bit, as :func:`statsmodels.tsa.stattools.acf` with ``fft=True`` (its
    operations in its order; a test holds the two together), without importing statsmodels and
    scipy.stats into a fit (a third of a second a process).
    """
    x = np.asarray(x, dtype=float)
    nobs = x.shape[0]
    xo = x - x.mean()
    d = nobs * np.ones(2 * nobs - 1)
    spectrum = np.fft.fft(xo, n=_next_regular(2 * nobs + 1))
    acov = (np.fft.ifft(spectrum * np.conjugate(spectrum))[:nobs] / d[nobs - 1:]).real
    out: np.ndarray = acov[:nlags + 1] / acov[0]
    return out
