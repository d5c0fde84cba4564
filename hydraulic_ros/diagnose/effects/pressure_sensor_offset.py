"""pressure_sensor_offset: measured minus true pressure of one chamber sensor (Pa)."""
from ..replay import SensorArtefacts
from .base import Effect


def _apply(params, value, channel="p1"):
    return params, SensorArtefacts(**{"offset_" + channel: float(value)})


EFFECT = Effect(
    name="pressure_sensor_offset", param="offset", unit="Pa", bounds=(-1.5e5, 1.5e5),
    grid=(-1e5, -3e4, -1e4, 0.0, 1e4, 3e4, 1e5), apply=_apply, kind="sensor", channels=("p1", "p2"),
    signature="constant offset of one pressure channel; a constant force in the force balance",
    separating_test="vent both chambers to tank (p = 0 gauge): an offset sensor reads non-zero",
    meaning="measured minus true pressure")
