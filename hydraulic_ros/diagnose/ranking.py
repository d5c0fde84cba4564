"""Scores: NRMSE, BIC / AICc, Ljung-Box whiteness, residual-input cross-correlation."""
from __future__ import annotations

import numpy as np
from scipy.stats import chi2


def nrmse(residual, measured) -> float:
    """rms(measured - model) / std(measured) (design-page definition)."""
    s = float(np.std(measured))
    return float(np.sqrt(np.mean(np.square(residual))) / s) if s > 0 else float("inf")


def bic(loglik_term: float, k: int, n: float) -> float:
    """BIC = n log(MSE) terms + k log n (``loglik_term`` = sum_c n log MSE_c)."""
    return float(loglik_term + k * np.log(n))


def aicc(loglik_term: float, k: int, n: float) -> float:
    """AICc = n log(MSE) terms + 2k + 2k(k+1)/(n-k-1)."""
    return float(loglik_term + 2 * k + 2 * k * (k + 1) / max(n - k - 1, 1.0))


def ljung_box(x, lags: int = 20, decimate: int = 10) -> float:
    """Ljung-Box p-value of a residual (windows x samples, decimated per window; small p = not white)."""
    x = np.asarray(x)
    x = (x[:, ::decimate] if x.ndim == 2 else x[::decimate]).ravel()
    x = x - x.mean()
    n = x.size
    d = float(np.dot(x, x))
    if n <= lags + 1 or d <= 0:
        return 1.0
    q = 0.0
    for k in range(1, lags + 1):
        r = float(np.dot(x[:-k], x[k:])) / d
        q += r * r / (n - k)
    q *= n * (n + 2)
    return float(chi2.sf(q, lags))


def cross_correlation(res, u, max_lag: int = 50) -> float:
    """Largest |normalised cross-correlation| of residual and input over lags 0..max_lag (per window)."""
    res = np.atleast_2d(res)
    u = np.atleast_2d(u)
    best = 0.0
    rr = res - res.mean(axis=1, keepdims=True)
    uu = u - u.mean(axis=1, keepdims=True)
    den = np.sqrt((rr ** 2).sum() * (uu ** 2).sum())
    if den <= 0:
        return 0.0
    for k in range(0, max_lag + 1, 5):
        c = float((rr[:, k:] * uu[:, :uu.shape[1] - k]).sum()) / den
        best = max(best, abs(c))
    return best
