"""Piston velocity from the LVDT with a window chosen per sample (ICI rule).

A fixed Savitzky-Golay window is either too short for slow creep (the
derivative of 5 um LVDT noise at 1 kHz is ~1 mm/s over 7 samples) or too long
for a slip that lasts a few milliseconds. Here the velocity at every sample
is the slope of a local least-squares line (Savitzky-Golay, quadratic, first
derivative: for a symmetric window the slope of the best line) over the
longest window that is still consistent with all shorter ones: the
*intersection of confidence intervals* rule (Katkovnik 1999; Goldenshluger and
Nemirovski 1997). For half-widths ``h_1 < h_2 < ...`` the estimates
``v_j +- gamma sigma_j`` (``sigma_j`` the white-noise standard deviation of the
window's derivative, from the measured position noise) are intersected in
turn; the window kept is the last one before the intersection becomes empty,
i.e. before the smoothing bias exceeds the noise. Noise falls as ``h^-1.5``,
the bias of a line grows as ``h^2 x'''``, so the rule picks long windows in
creep and steady sliding and short ones in slips.

Quantised positions (16-bit ADC: 2.3 um over the 152 mm stroke) are treated
as noise of at least ``step/sqrt(12)``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_coeffs, savgol_filter

from .common import noise_std

#: half-widths of the candidate windows [samples]: 7 .. 181 samples at 1 kHz
HALF_WIDTHS = (3, 5, 8, 12, 18, 27, 40, 60, 90)
#: ICI threshold (confidence multiplier of each window's noise std)
ICI_GAMMA = 2.5


@dataclass
class PistonVelocity:
    """Velocity estimate of one recording.

    Attributes
    ----------
    v : ndarray
        Piston velocity [m/s] at every sample.
    v_std : ndarray
        White-noise standard deviation of ``v`` [m/s] for the window used there.
    half_width : ndarray
        Half-width of the window used [samples].
    noise_x : float
        Position noise standard deviation used [m].
    quant_x : float
        Quantisation step of the positions [m] (0: unquantised).
    """

    v: np.ndarray
    v_std: np.ndarray
    half_width: np.ndarray
    noise_x: float
    quant_x: float = 0.0


def quantisation_step(x) -> float:
    """Smallest step between distinct position values [m] (0 for unquantised data).

    Parameters
    ----------
    x : array_like
        Positions [m].

    Returns
    -------
    float
        Step [m].
    """
    u = np.unique(np.asarray(x, float))
    if u.size < 3:
        return 0.0
    d = np.diff(u)
    step = float(np.median(d))
    # an ADC's levels are whole multiples of its step
    k = d / step
    return step if np.mean(np.abs(k - np.round(k)) < 0.05) > 0.9 else 0.0


def position_noise(x) -> float:
    """Position noise std [m]: white noise from third differences, at least the quantisation's.

    Parameters
    ----------
    x : array_like
        Positions [m].

    Returns
    -------
    float
        Noise std [m], at least 1e-9 m.
    """
    return max(noise_std(x), quantisation_step(x) / np.sqrt(12.0), 1e-9)


def adaptive_velocity(x, dt: float, noise_x: float | None = None, gamma: float = ICI_GAMMA,
                      polyorder: int = 2, half_widths=HALF_WIDTHS) -> PistonVelocity:
    """Velocity [m/s] of the position samples ``x`` [m] at step ``dt`` [s] by the ICI rule (module doc).

    Parameters
    ----------
    x : array_like
        Measured piston position [m], uniformly sampled.
    dt : float
        Sample period [s].
    noise_x : float, optional
        Position noise std [m]; estimated with :func:`position_noise` if not given.
    gamma : float
        ICI confidence multiplier.
    polyorder : int
        Savitzky-Golay polynomial order (2: local line at the centre).
    half_widths : sequence of int
        Candidate half-widths [samples], increasing.

    Returns
    -------
    PistonVelocity
    """
    x = np.asarray(x, float)
    n = x.size
    sig = position_noise(x) if noise_x is None else float(noise_x)
    lo = np.full(n, -np.inf)
    hi = np.full(n, np.inf)
    v = np.full(n, np.nan)
    sd = np.full(n, np.nan)
    hw = np.zeros(n, dtype=int)
    alive = np.ones(n, bool)
    for h in half_widths:
        w = 2 * h + 1
        if w > n or w <= polyorder:
            break
        c = savgol_coeffs(w, polyorder, deriv=1, delta=dt, use="dot")
        s = sig * float(np.sqrt(np.sum(c * c)))
        e = savgol_filter(x, w, polyorder, deriv=1, delta=dt, mode="interp")
        lo2 = np.maximum(lo, e - gamma * s)
        hi2 = np.minimum(hi, e + gamma * s)
        ok = alive & (lo2 <= hi2)
        v[ok] = e[ok]
        sd[ok] = s
        hw[ok] = h
        lo[ok] = lo2[ok]
        hi[ok] = hi2[ok]
        alive = ok
    if np.isnan(v).any():  # shorter than the smallest window
        v = np.gradient(x, dt)
        sd = np.full(n, sig * np.sqrt(2.0) / dt)
    return PistonVelocity(v, sd, hw, sig, quantisation_step(x))
