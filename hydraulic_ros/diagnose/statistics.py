"""Residual statistics of the held-out judgement: block means, the block ratio, the chi-square sum
and the command correlation.

The *block ratio* of a residual is the mean square of its 50-sample (:data:`BLOCK`) block means over
what white noise at the channel's noise level gives (``sigma^2 / BLOCK``): 1 for white noise at that
level, large for any slow structure (a model error is slow next to the sensor noise).
"""
from __future__ import annotations

import math

import numpy as np

from .noise import white_noise_std

BLOCK = 50  # samples per block of the structure statistic (50 ms at 1 kHz)


def block_means(r: np.ndarray, block: int = BLOCK) -> np.ndarray:
    """Means of consecutive ``block``-sample blocks over the contiguous finite runs of ``r``.

    Parameters
    ----------
    r : ndarray
        A residual, 1-D (samples, NaN where left out) or 2-D (windows x samples).
    block : int
        Samples per block.

    Returns
    -------
    ndarray
        The block means (same unit as ``r``); runs shorter than a block contribute nothing.
    """
    rows = r if r.ndim == 2 else r[None, :]
    out = []
    for row in rows:
        ok = np.isfinite(row)
        if ok.all():
            runs = [row]
        else:
            edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
            runs = [row[a:b] for a, b in zip(edges[::2], edges[1::2])]
        for run in runs:
            nb = run.size // block
            if nb:
                out.append(run[:nb * block].reshape(nb, block).mean(axis=1))
    return np.concatenate(out) if out else np.zeros(0)


def channel_statistics(r, sigma: float, u=None, block_sigma: float | None = None) -> dict:
    """Held-out statistics of one channel's residual against the channel's noise.

    Parameters
    ----------
    r : array_like
        The residual (1-D or windows x samples; NaN where left out), in the channel's unit.
    sigma : float
        The channel's per-sample noise level (same unit): ``chi2`` is the sum of ``(r/sigma)^2``.
    u : array_like, optional
        The command [V] on the same samples: ``xcorr_u`` is the largest ``|correlation|`` of the
        residual's block means with the command's over lags 0..5 blocks.
    block_sigma : float, optional
        The noise level of one block mean (same unit). Default ``sigma / sqrt(BLOCK)`` (white noise);
        with correlated noise it is larger (:meth:`.noise.ChannelNoise.block_sigma`).

    Returns
    -------
    dict
        ``n``, ``chi2``, ``rms_over_noise``, ``block_ratio`` (mean square of the block means over
        ``block_sigma^2``), ``n_blocks``, ``white_noise`` (the residual's own white level) and, with
        ``u``, ``xcorr_u``.
    """
    r = np.asarray(r, float)
    x = r[np.isfinite(r)]
    bm = block_means(r, BLOCK)
    bs = sigma / math.sqrt(BLOCK) if block_sigma is None else block_sigma
    out = {"n": int(x.size), "chi2": float(np.sum((x / sigma) ** 2)),
           "rms_over_noise": float(np.sqrt(np.mean(x ** 2)) / sigma) if x.size else float("nan"),
           "block_ratio": float(np.mean(bm ** 2) / bs ** 2) if bm.size else float("nan"),
           "n_blocks": int(bm.size), "white_noise": white_noise_std(x) if x.size > 3 else float("nan")}
    if u is not None:
        ub = block_means(np.where(np.isfinite(r), u, np.nan), BLOCK)
        out["xcorr_u"] = max_xcorr(bm, ub) if bm.size == ub.size and bm.size > 10 else 0.0
    return out


def max_xcorr(a, b, max_lag: int = 5) -> float:
    """Largest ``|normalised cross-correlation|`` of ``b`` leading ``a`` by 0..``max_lag`` samples.

    Parameters
    ----------
    a, b : ndarray
        Two series of equal length (any units: the correlation is dimensionless).
    max_lag : int
        Largest lag tried, in samples.

    Returns
    -------
    float
        In [0, 1]; 0 when either series is constant.
    """
    a = a - a.mean()
    b = b - b.mean()
    den = math.sqrt(float(a @ a) * float(b @ b))
    if den <= 0:
        return 0.0
    best = 0.0
    for k in range(max_lag + 1):
        best = max(best, abs(float(a[k:] @ b[:b.size - k])) / den)
    return best
