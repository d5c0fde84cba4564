"""Tracking metrics of a run (time and signals in SI units)."""
from __future__ import annotations

import numpy as np


def step_metrics(t, x, target: float, step_size: float, band_fraction: float = 0.02,
                 final_window_s: float = 1.0, t_step: float = 0.0, x_ref=None) -> dict:
    """2 % settling time [s from the step], overshoot [% of the step], steady-state
    error (mean ``|target - x|`` over the last ``final_window_s``) [m], RMS error [m]
    (of ``x_ref - x`` when given, else of ``target - x`` after the step).

    Parameters
    ----------
    t : array_like
        Times [s].
    x : array_like
        Piston position [m].
    target : float
        Final position of the step [m].
    step_size : float
        Step amplitude [m].
    band_fraction : float, optional
        Settling band as a fraction of the step [1].
    final_window_s : float, optional
        Window of the steady-state error [s].
    t_step : float, optional
        Time of the step [s].
    x_ref : array_like, optional
        Reference position [m].

    Returns
    -------
    dict
        ``settling_time_s`` [s], ``overshoot_pct`` [%], ``steady_state_error_m``, ``rms_error_m`` [m].
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    after = t >= t_step
    tt, xx = t[after], x[after]
    band = band_fraction * abs(step_size)
    outside = np.nonzero(np.abs(xx - target) > band)[0]
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] + 1 < tt.size:
        settling = float(tt[outside[-1] + 1] - t_step)
    else:
        settling = float("inf")
    direction = np.sign(step_size) if step_size != 0 else 1.0
    overshoot = max(0.0, float(np.max(direction * (xx - target)))) / abs(step_size) * 100.0
    final = tt >= tt[-1] - final_window_s
    sse = float(np.mean(np.abs(target - xx[final])))
    err = (np.asarray(x_ref, float)[after] - xx) if x_ref is not None else (target - xx)
    return {"settling_time_s": settling, "overshoot_pct": overshoot, "steady_state_error_m": sse,
            "rms_error_m": float(np.sqrt(np.mean(err ** 2)))}


def tracking_metrics(t, x, x_ref, skip_s: float = 1.0) -> dict:
    """RMS and maximum ``|x_ref - x|`` after the first ``skip_s`` seconds [m].

    Parameters
    ----------
    t : array_like
        Times [s].
    x, x_ref : array_like
        Position and reference [m].
    skip_s : float, optional
        Start-up time left out [s].

    Returns
    -------
    dict
        ``rms_error_m``, ``max_error_m`` [m].
    """
    t = np.asarray(t, float)
    e = (np.asarray(x_ref, float) - np.asarray(x, float))[t >= t[0] + skip_s]
    return {"rms_error_m": float(np.sqrt(np.mean(e ** 2))), "max_error_m": float(np.max(np.abs(e)))}


def total_variation_per_second(t, u) -> float:
    """Chattering measure: sum ``|u_k+1 - u_k|`` over the run divided by its length [V/s].

    Parameters
    ----------
    t : array_like
        Times [s].
    u : array_like
        Command [V].

    Returns
    -------
    float
        TV(u) per second [V/s].
    """
    t = np.asarray(t, float)
    u = np.asarray(u, float)
    span = t[-1] - t[0] if t.size > 1 else 1.0
    return float(np.sum(np.abs(np.diff(u))) / span)
