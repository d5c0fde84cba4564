"""Sensor spikes: isolated outliers in a measured channel, found robustly, replaced for the balances
and left out of every fit and statistic (they are never physics).
"""
from __future__ import annotations

import numpy as np

SPIKE_THRESHOLD = 8.0  # a sample this many robust standard deviations off its neighbours' local fit
SPIKE_FIT_QUALITY = 3.0  # ... whose neighbours themselves fit within this many (else: fast motion, not a spike)
# leave-one-out quadratic through the three samples either side, evaluated at the middle: the even
# part of the neighbours, weighted (intercept of the least-squares line in j^2 through j = 1, 2, 3)
_LOO_WEIGHTS = np.array([6.0, 3.0, -2.0]) / 7.0


def _loo_prediction(y: np.ndarray) -> tuple:
    """(prediction of each sample from its six neighbours, rms misfit of those neighbours to the
    quadratic), both NaN within 3 samples of the ends."""
    n = y.size
    pred = np.full(n, np.nan)
    misfit = np.full(n, np.nan)
    if n < 7:
        return pred, misfit
    c = slice(3, n - 3)
    even = [(y[3 - j:n - 3 - j] + y[3 + j:n - 3 + j]) / 2.0 for j in (1, 2, 3)]
    odd = [(y[3 + j:n - 3 + j] - y[3 - j:n - 3 - j]) / 2.0 for j in (1, 2, 3)]
    a0 = sum(w * e for w, e in zip(_LOO_WEIGHTS, even))
    # the quadratic's even part: a0 + a2 j^2 fitted to the three even means; odd part: a1 j to the odd ones
    jj = np.array([1.0, 4.0, 9.0])
    a2 = sum((jv - jj.mean()) * e for jv, e in zip(jj, even)) / float(np.sum((jj - jj.mean()) ** 2))
    a1 = sum(j * o for j, o in zip((1.0, 2.0, 3.0), odd)) / 14.0
    sq = sum((e - a0 - a2 * jv) ** 2 for e, jv in zip(even, jj)) * 2.0
    sq = sq + sum((o - a1 * j) ** 2 for o, j in zip(odd, (1.0, 2.0, 3.0))) * 2.0
    pred[c] = a0
    misfit[c] = np.sqrt(sq / 3.0)  # 6 points, 3 parameters
    return pred, misfit


def find_spikes(y, threshold: float = SPIKE_THRESHOLD) -> np.ndarray:
    """Isolated outliers of a series (sensor spikes), robustly.

    Each sample is compared with the quadratic that its three neighbours on either side fit
    (leave-one-out): a spike is a sample more than ``threshold`` robust standard deviations (MAD of
    those leave-one-out errors over the whole series, so the spikes do not inflate it) off that
    quadratic, while the neighbours themselves fit it within :data:`SPIKE_FIT_QUALITY` (fast plant
    motion, a stick-slip burst, leaves its neighbours off any quadratic and is never a spike), and
    the larger of two adjacent candidates.

    Parameters
    ----------
    y : array_like
        The series (a measured channel, or a balance residual), any unit.
    threshold : float
        In robust standard deviations of the leave-one-out error.

    Returns
    -------
    ndarray of int
        Sample indices of the spikes, ascending.
    """
    y = np.asarray(y, float)
    pred, misfit = _loo_prediction(y)
    e = y - pred
    ok = np.isfinite(e)
    if ok.sum() < 20:
        return np.zeros(0, dtype=int)
    scale = 1.4826 * float(np.median(np.abs(e[ok] - np.median(e[ok]))))
    if scale <= 0.0:
        scale = float(np.std(e[ok])) or 1e-300
    z = np.where(ok, np.abs(e) / scale, 0.0)
    # the neighbours' own fit, relative to the noise of a 6-point quadratic misfit (~ the noise level)
    quality = np.where(ok, misfit / scale, np.inf)
    cand = np.flatnonzero((z > threshold) & (quality < SPIKE_FIT_QUALITY))
    keep = [k for k in cand if z[k] >= max(z[max(k - 1, 0)], z[min(k + 1, y.size - 1)])]
    return np.asarray(keep, dtype=int)


def replace_spikes(y, idx) -> np.ndarray:
    """A copy of ``y`` with the samples ``idx`` replaced by their neighbours' leave-one-out quadratic."""
    y = np.asarray(y, float).copy()
    if len(idx):
        pred, _ = _loo_prediction(y)
        for k in idx:
            y[k] = pred[k] if np.isfinite(pred[k]) else np.nanmedian(y[max(k - 3, 0):k + 4])
    return y


SPIKE_CHANNELS = ("x_p", "x_v", "p1", "p2", "p_s")


def despike_recording(rec, params):
    """The recording with its isolated sensor spikes replaced, and where they were.

    Spikes are looked for in every measured channel: the piston position, the chamber (and supply)
    pressures on their own series; the spool in the valve balance's residual (measured minus the
    valve model driven by the command, ``params``' valve), so that the spool's fast answer to a
    command step is not taken for a spike. The command ``u`` is what was sent, not a measurement.

    Parameters
    ----------
    rec : Recording
        The recording.
    params : PlantParameters
        The model whose valve predicts the spool.

    Returns
    -------
    (Recording, dict)
        A copy with the spikes replaced (:func:`replace_spikes`), and ``{channel: sample indices}``
        for the channels with spikes.
    """
    from dataclasses import replace

    from .balances import valve_prediction

    found, cols = {}, {}
    for ch in SPIKE_CHANNELS:
        y = getattr(rec, ch, None)
        if y is None:
            continue
        y = np.asarray(y, float)
        probe = y - valve_prediction(params, rec.u, y[0], rec.dt) if ch == "x_v" else y
        idx = find_spikes(probe)
        if idx.size:
            found[ch] = idx
            cols[ch] = replace_spikes(y, idx) if ch != "x_v" else y - (probe - replace_spikes(probe, idx))
    return (replace(rec, **cols) if cols else rec), found
