"""sensor_lag: first-order lag in the position signal (a sensor artefact, measured = lag(true x_p)).

Proven (test/test_diagnose_cases.py, all 11 shipped candidates): closed loop, 5 ms and 15 ms, seed 2.
The replay runs the lag filter on the simulated position (filter state = measured position at the
window start, true start position = measured + tau * v). This needed window starts away from fast
command swings (engine.quiet_starts): a start inside a swing got poor start pressures / spool rate
that the replay integrated into a position offset of 20-500x the noise over the whole window.
"""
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
