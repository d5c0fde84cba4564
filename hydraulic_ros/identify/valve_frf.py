"""Valve frequency response (thesis 3.2.1, table A.1).

Fits, by complex least squares on ``G(j w) - A e^{j phi}`` (real and imaginary
parts, so amplitude and phase both count):

- first order, eq. 3.2: ``G = 1/(tau s + 1)``
- first order plus delay, eq. 3.3: ``G = e^{-tau_d s}/(tau s + 1)``

and reports the two-lag form eq. 3.6 ``1/(tau tau_d s^2 + (tau+tau_d) s + 1)``
(the simulator's valve) with the eq. 3.3 constants. The -3 dB bandwidth is
taken from the data (interpolated crossing of ``1/sqrt 2``) and from each model.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import brentq, least_squares

from .common import IdentificationError, IdentResult, lsq_stderr

DB3 = 1.0 / np.sqrt(2.0)


def g_first_order(w, tau):
    """eq. 3.2

    Parameters
    ----------
    w : array_like
        Angular frequency [rad/s].
    tau : float
        Time constant [s].

    Returns
    -------
    numpy.ndarray
        Complex response [1].
    """
    return 1.0 / (1j * w * tau + 1.0)


def g_first_order_delay(w, tau, tau_d):
    """eq. 3.3

    Parameters
    ----------
    w : array_like
        Angular frequency [rad/s].
    tau : float
        Time constant [s].
    tau_d : float
        Delay [s].

    Returns
    -------
    numpy.ndarray
        Complex response [1].
    """
    return np.exp(-1j * w * tau_d) / (1j * w * tau + 1.0)


def g_two_lag(w, tau, tau_d):
    """eq. 3.6 (Pade-like lag for the delay, eq. 3.5)

    Parameters
    ----------
    w : array_like
        Angular frequency [rad/s].
    tau : float
        Time constant [s].
    tau_d : float
        Delay time constant [s].

    Returns
    -------
    numpy.ndarray
        Complex response [1].
    """
    s = 1j * w
    return 1.0 / (tau * tau_d * s * s + (tau + tau_d) * s + 1.0)


def _bandwidth_model(fun, *args):
    """-3 dB frequency of a model (Hz), nan if none below 1e5 Hz."""
    f = lambda fh: abs(fun(2 * np.pi * fh, *args)) - DB3  # noqa: E731
    try:
        return float(brentq(f, 1e-3, 1e5))
    except ValueError:
        return float("nan")


def bandwidth_from_data(f_hz, amp) -> float:
    """First -3 dB crossing of the measured amplitude ratio, log-interpolated (Hz).

    Parameters
    ----------
    f_hz : array_like
        Frequencies [Hz].
    amp : array_like
        Amplitude ratio [1].

    Returns
    -------
    float
        Bandwidth [Hz] (nan without a crossing).
    """
    below = np.flatnonzero(amp < DB3)
    if below.size == 0 or below[0] == 0:
        return float("nan")
    i = below[0]
    f0, f1, a0, a1 = f_hz[i - 1], f_hz[i], amp[i - 1], amp[i]
    x = (a0 - DB3) / (a0 - a1)
    return float(np.exp(np.log(f0) + x * (np.log(f1) - np.log(f0))))


def identify_valve_frf(bode) -> IdentResult:
    """Fit eq. 3.2 and eq. 3.3 to a valve Bode data set; report eq. 3.6 with the eq. 3.3 constants.

    Parameters
    ----------
    bode : BodeData
        Valve Bode data.

    Returns
    -------
    IdentResult
        ``tau``, ``tau_d`` [s] and the bandwidth [Hz].

    Raises
    ------
    IdentificationError
        With fewer than 3 frequencies.
    """
    if bode.n < 3:
        raise IdentificationError(f"Bode data {bode.source}: {bode.n} frequencies, need at least 3")
    w = bode.omega
    H = bode.response

    def res(G):
        d = G - H
        return np.concatenate([d.real, d.imag])

    f_ref = float(np.median(bode.f_hz))
    tau0 = 1.0 / (2 * np.pi * max(f_ref, 1e-3))
    s1 = least_squares(lambda p: res(g_first_order(w, p[0])), [tau0], bounds=([1e-9], [10.0]), x_scale=[tau0])
    s2 = least_squares(lambda p: res(g_first_order_delay(w, p[0], p[1])), [tau0, 0.3 * tau0],
                       bounds=([1e-9, 0.0], [10.0, 10.0]), x_scale=[tau0, tau0])
    se1, se2 = lsq_stderr(s1), lsq_stderr(s2)
    tau1 = float(s1.x[0])
    tau, tau_d = map(float, s2.x)
    r1 = float(np.sqrt(np.mean(s1.fun ** 2)))
    r2 = float(np.sqrt(np.mean(s2.fun ** 2)))
    r3 = float(np.sqrt(np.mean(res(g_two_lag(w, tau, tau_d)) ** 2)))
    s3 = least_squares(lambda p: res(g_two_lag(w, p[0], p[1])), [tau, tau_d],
                       bounds=([1e-9, 1e-9], [10.0, 10.0]), x_scale=[tau0, tau0])
    r3_fit = float(np.sqrt(np.mean(s3.fun ** 2)))

    out = IdentResult("valve-frf")
    out.add("tau", tau, se2[0], "s", "eq. 3.3 first order + delay", update=True)
    out.add("tau_d", tau_d, se2[1], "s", "eq. 3.3 delay (simulated as the eq. 3.6 lag)", update=True)
    bw_data = bandwidth_from_data(bode.f_hz, bode.amplitude_ratio)
    bw_model = _bandwidth_model(g_first_order_delay, tau, tau_d)
    out.add("bandwidth_hz", bw_data if np.isfinite(bw_data) else bw_model, float("nan"), "Hz",
            "-3 dB crossing of the data" if np.isfinite(bw_data) else "-3 dB of the eq. 3.3 fit")
    out.add("tau_first_order", tau1, se1[0], "s", "eq. 3.2 alone")
    better = "first order + delay (eq. 3.3)" if r2 < r1 else "first order (eq. 3.2)"
    ratio = max(r1, r2) / max(min(r1, r2), 1e-300)
    out.notes.append(f"complex residual rms: eq. 3.2 {r1:.4f}, eq. 3.3 {r2:.4f}, eq. 3.6 with the eq. 3.3 "
                     f"constants {r3:.4f} (eq. 3.6 refitted: {r3_fit:.4f}, tau {s3.x[0]:.3g} s, tau_d {s3.x[1]:.3g} s)")
    out.notes.append(f"{better} fits better, residual ratio {ratio:.2f}")
    out.notes.append(f"-3 dB bandwidth: data {bw_data:.4g} Hz, eq. 3.3 fit {bw_model:.4g} Hz, "
                     f"eq. 3.2 fit {_bandwidth_model(g_first_order, tau1):.4g} Hz, "
                     f"eq. 3.6 {_bandwidth_model(g_two_lag, tau, tau_d):.4g} Hz")
    lo = bode.f_hz < 1.0
    if np.any(lo):
        out.notes.append(f"{int(lo.sum())} rows below 1 Hz ({bode.f_hz[lo].min():g}-{bode.f_hz[lo].max():g} Hz) "
                         "were measured at 5 V amplitude in table A.1 (the rest at 0.5 V); they only pin the unit DC gain")
    out.details = {"residual_rms": {"first_order": r1, "first_order_delay": r2, "two_lag": r3},
                   "better_model": better, "residual_ratio": ratio,
                   "bandwidth_hz_model": bw_model, "two_lag_refit": {"tau": float(s3.x[0]), "tau_d": float(s3.x[1])}}

    def plot(fig):
        fg = np.logspace(np.log10(bode.f_hz.min()), np.log10(bode.f_hz.max() * 1.3), 300)
        wg = 2 * np.pi * fg
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        ax1.semilogx(bode.f_hz, bode.gain_db, "ko", ms=4, label="data")
        ax2.semilogx(bode.f_hz, bode.phase_deg, "ko", ms=4)
        for G, lab in ((g_first_order(wg, tau1), "eq. 3.2"), (g_first_order_delay(wg, tau, tau_d), "eq. 3.3"),
                       (g_two_lag(wg, tau, tau_d), "eq. 3.6")):
            ax1.semilogx(fg, 20 * np.log10(np.abs(G)), label=lab)
            ax2.semilogx(fg, np.rad2deg(np.unwrap(np.angle(G))))
        ax1.axhline(-3, color="grey", lw=0.5)
        ax1.set_ylabel("gain, dB")
        ax2.set_ylabel("phase, deg")
        ax2.set_xlabel("frequency, Hz")
        ax1.legend()
        ax1.set_title(f"valve FRF: tau = {tau * 1e3:.3g} ms, tau_d = {tau_d * 1e3:.3g} ms")

    out.plot = plot
    return out
