"""Each channel's sensor noise, estimated from the recording itself, and the statistics that use it.

A real rig's sensor chain does not give white noise: anti-alias filters and amplifier drift
correlate it over a few samples. A residual judged against white noise at the level its sample-
to-sample scatter shows would call that correlation structure (a slow-looking wiggle) and every
clean recording a mismatch. Each channel's noise is therefore modelled as

    n_k = a_k + w_k,   a_k = rho a_{k-1} + eta_k   (AR(1), marginal std ``ar_level``)

plus white noise ``w`` (std ``white_level``): :class:`ChannelNoise`. Its innovations filter
(:meth:`ChannelNoise.innovations`, ARMA(1,1) from the spectral factorisation) turns a residual
of pure noise into white noise of unit variance, so the fits (generalised least squares) and the
held-out chi-square gains use whitened residuals, and the block-ratio test compares 50-sample
block means with the block-mean noise the model implies (:meth:`ChannelNoise.block_sigma`).

:func:`white_noise_std` is the robust white-noise level of a series from its second differences
(slow content, the signal itself or a model error, hardly enters).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit


def white_noise_std(x) -> float:
    """White-noise standard deviation of a series from robust second differences (MAD / sqrt(6)).

    Parameters
    ----------
    x : array_like
        The series (any unit; NaN samples are left out).

    Returns
    -------
    float
        The noise level in the unit of ``x``; NaN for an empty series.
    """
    d = np.diff(np.asarray(x, float), 2)
    d = d[np.isfinite(d)]
    if d.size == 0:
        return float("nan")
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / np.sqrt(6.0))


@njit(cache=True)
def _innovations_rows(x, rho, theta, marginal, innov, out):
    """ARMA(1,1) innovations of each row of ``x`` (NaN: a gap; each finite run restarts from the
    stationary state), divided by ``innov``: unit-variance white noise for a row of pure noise."""
    nr, n = x.shape
    for i in range(nr):
        started = False
        e = 0.0
        prev = 0.0
        for k in range(n):
            v = x[i, k]
            if not np.isfinite(v):
                out[i, k] = np.nan
                started = False
                continue
            if not started:
                e = v * innov / marginal
                started = True
            else:
                e = v - rho * prev + theta * e
            prev = v
            out[i, k] = e / innov


@dataclass(frozen=True)
class ChannelNoise:
    """One channel's noise: AR(1) with pole ``rho`` and marginal std ``ar_level`` plus white noise
    of std ``white_level`` (unit of the channel: V, Pa or N).

    White noise is ``ChannelNoise.white(level)`` (``ar_level`` 0); its innovations are ``r / level``.
    """

    white_level: float
    ar_level: float = 0.0
    rho: float = 0.0

    @classmethod
    def white(cls, level: float) -> "ChannelNoise":
        """White noise of std ``level``."""
        return cls(white_level=float(level))

    @property
    def level(self) -> float:
        """Marginal standard deviation of the noise (channel unit)."""
        return math.sqrt(self.white_level ** 2 + self.ar_level ** 2)

    @property
    def lag1_correlation(self) -> float:
        """Correlation of consecutive noise samples."""
        return self.rho * self.ar_level ** 2 / self.level ** 2 if self.level > 0 else 0.0

    def arma(self) -> np.ndarray:
        """``[rho, theta, marginal std, innovation std]`` of the ARMA(1,1) form ``(1 - rho B) n =
        (1 - theta B) e`` (for the numba kernels: :func:`.balances.window_residuals`)."""
        rho, theta, innov = self._arma()
        return np.array([rho, theta, self.level, innov])

    def _arma(self):
        """(rho, theta, innovation std) of the ARMA(1,1) form ``(1 - rho B) n = (1 - theta B) e``."""
        rho, sw2 = self.rho, self.white_level ** 2
        q = self.ar_level ** 2 * (1.0 - rho * rho)
        if self.ar_level <= 0.0 or rho == 0.0:
            return 0.0, 0.0, self.level
        if sw2 <= 0.0:
            return rho, 0.0, math.sqrt(q)
        var_y = q + sw2 * (1.0 + rho * rho)
        c = rho * sw2 / var_y  # theta / (1 + theta^2)
        theta = (1.0 - math.sqrt(max(1.0 - 4.0 * c * c, 0.0))) / (2.0 * c)
        return rho, theta, math.sqrt(var_y / (1.0 + theta * theta))

    def innovations(self, r) -> np.ndarray:
        """The residual whitened by the noise model: unit-variance white noise where ``r`` is noise.

        Parameters
        ----------
        r : array_like
            A residual (1-D, NaN where left out, or 2-D: each row a separate window), channel unit.

        Returns
        -------
        ndarray
            Same shape, dimensionless; NaN where ``r`` is NaN. Each contiguous finite run starts
            from the noise's stationary state.
        """
        r = np.asarray(r, float)
        rho, theta, innov = self._arma()
        if rho == 0.0:
            return r / self.level
        x = np.ascontiguousarray(r if r.ndim == 2 else r[None, :])
        out = np.empty_like(x)
        _innovations_rows(x, rho, theta, self.level, innov, out)
        return out if r.ndim == 2 else out[0]

    def autocovariance(self, lags) -> np.ndarray:
        """Autocovariance of the noise at integer ``lags`` [channel unit squared]."""
        k = np.abs(np.asarray(lags))
        return self.ar_level ** 2 * self.rho ** k + np.where(k == 0, self.white_level ** 2, 0.0)

    def block_sigma(self, block: int) -> float:
        """Standard deviation of the mean of ``block`` consecutive noise samples (channel unit)."""
        k = np.arange(1, block)
        var = self.autocovariance(0) + 2.0 * float(np.sum((1.0 - k / block) * self.autocovariance(k)))
        return math.sqrt(max(float(var), 0.0) / block)

    def gain_factor_slow(self) -> float:
        """How much a slow residual counts after whitening, relative to white noise of the same level:
        ``S_white / S_noise(f -> 0)`` (1 for white noise, ``(1 - rho) / (1 + rho)`` for pure AR(1))."""
        s0 = self.white_level ** 2 + self.ar_level ** 2 * (1.0 + self.rho) / (1.0 - self.rho) if self.rho < 1 else math.inf
        return self.level ** 2 / s0

    def to_json(self) -> dict:
        """``level`` and ``lag1_correlation`` (the issue's report fields) and the model's parts."""
        return {"level": self.level, "lag1_correlation": self.lag1_correlation, "model": "AR(1) + white",
                "ar_pole": self.rho, "ar_level": self.ar_level, "white_level": self.white_level}


# ----------------------------------------------------------------------------- estimation

MAX_LAG = 40  # samples of the variogram the noise model is fitted to (40 ms at 1 kHz)
MAX_POLE = 0.98  # largest AR pole: a slower "noise" is indistinguishable from slow structure (model error)
AR_SUPPORT = 3.0  # the AR(1) + white model is taken when it fits the variogram this many times better than white
_CHI2_1_MEDIAN = 0.454936423119572  # median of a chi-square variable with one degree of freedom


def _runs(r):
    """The contiguous finite runs of a residual (rows of a 2-D one are separate)."""
    rows = r if r.ndim == 2 else r[None, :]
    for row in rows:
        ok = np.isfinite(row)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            yield row[a:b]


def robust_variogram(r, max_lag: int = MAX_LAG) -> np.ndarray:
    """``V(k) = E[(x_{i+k} - x_i)^2] / 2`` for k = 1..``max_lag``, robustly (median of the squared
    differences over the chi-square median: a few outliers or bursts do not move it), over the runs
    of ``r``. Differences cancel any offset and nearly all slow content at small lags."""
    runs = [x for x in _runs(np.asarray(r, float)) if x.size > max_lag]
    out = np.empty(max_lag)
    for k in range(1, max_lag + 1):
        d = np.concatenate([x[k:] - x[:-k] for x in runs]) if runs else np.zeros(0)
        out[k - 1] = 0.5 * float(np.median(d * d)) / _CHI2_1_MEDIAN if d.size else np.nan
    return out


def estimate_noise(r, max_lag: int = MAX_LAG) -> ChannelNoise:
    """A channel's noise model from a residual that is mostly noise (the fit span's residual of the
    recalibrated model, spikes left out).

    The robust variogram (:func:`robust_variogram`) of AR(1) + white noise is
    ``sw^2 + sa^2 (1 - rho^k)``; slow structure (a model error the calibration did not remove)
    adds about ``b k^2`` at small lags, which is fitted as a nuisance term so that it is not taken
    for correlated noise. The AR part is kept only where it fits the variogram
    :data:`AR_SUPPORT` times better than white noise plus that nuisance (else the noise is white at
    the variogram's level), and its pole is at most :data:`MAX_POLE`.

    Parameters
    ----------
    r : array_like
        The residual (1-D with NaN gaps, or windows x samples), channel unit.
    max_lag : int
        Lags of the variogram used.

    Returns
    -------
    ChannelNoise
    """
    from scipy.optimize import least_squares

    V = robust_variogram(r, max_lag)
    if not np.all(np.isfinite(V)) or V[-1] <= 0:
        x = np.asarray(r, float)
        return ChannelNoise.white(max(white_noise_std(x[np.isfinite(x)]), 1e-300))
    k = np.arange(1, V.size + 1, dtype=float)
    s = float(V[-1])

    def rel(th, ar: bool):
        sw2, sa2, rho, b = th[0] * s, th[1] * s, th[2], th[3] * s / V.size ** 2
        return (sw2 + (sa2 * (1.0 - rho ** k) if ar else 0.0) + b * k * k) / V - 1.0

    best = None
    for rho0 in (0.5, 0.8, 0.9, 0.95):
        fit = least_squares(rel, [0.3, 0.7, rho0, 0.01], args=(True,),
                            bounds=([0.0, 0.0, 0.0, 0.0], [10.0, 10.0, MAX_POLE, 10.0]))
        if best is None or fit.cost < best.cost:
            best = fit
    white = least_squares(lambda th: rel([th[0], 0.0, 0.0, th[1]], False), [1.0, 0.01],
                          bounds=([0.0, 0.0], [10.0, 10.0]))
    if white.cost <= AR_SUPPORT * best.cost:
        return ChannelNoise.white(math.sqrt(white.x[0] * s))
    sw2, sa2, rho = best.x[0] * s, best.x[1] * s, float(best.x[2])
    return ChannelNoise(white_level=math.sqrt(sw2), ar_level=math.sqrt(sa2), rho=rho)
