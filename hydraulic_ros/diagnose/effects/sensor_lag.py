"""sensor_lag: first-order lag in the position signal (a sensor artefact, measured = lag(true x_p)).

EXPERIMENTAL, not proven. On the closed-loop generator case (5 ms lag, seed 2)
the fit-span cost keeps falling past the true value (fit 12 ms) and the
held-out NRMSE gets *worse* (x_p +1000 %): the windowed replay starts each
window from x_p = x_m + tau v_m, which is poor where a window starts inside a
fast transient (large u swing); one or two held-out windows then diverge
(x_p residual 20-500x the noise, p1 pressures 40x) and dominate the cost.
Correcting the start velocity too (v = v_m + tau a_m) did not help. Needs a
replay change (replay.py, not this module): e.g. a robust per-window cost
(median / trimmed over windows) or windows that start only where |u'| is
small, or the lagged position carried as an extra state estimated from the
window's first samples."""
from ..replay import SensorArtefacts
from .base import Effect


def _apply(params, value, channel=None):
    return params, SensorArtefacts(position_lag=float(value))


EFFECT = Effect(
    name="sensor_lag", param="time_constant", unit="s", bounds=(0.0, 0.05),
    grid=(0.0, 1e-3, 3e-3, 1e-2, 2.5e-2, 5e-2), apply=_apply, kind="sensor",
    signature="x_p residual proportional to -tau*v_p while moving, zero while holding; pressures unaffected",
    separating_test="move at constant velocity: a lag shifts x_p by tau*v without changing the pressures",
    meaning="first-order lag in the position signal")
