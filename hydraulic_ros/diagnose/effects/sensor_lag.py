"""sensor_lag: first-order lag in the position signal (a sensor artefact, measured = lag(true x_p))."""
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
