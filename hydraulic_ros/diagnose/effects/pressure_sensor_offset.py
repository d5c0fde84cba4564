"""pressure_sensor_offset: measured minus true pressure of one chamber sensor (Pa).

Proven (test/test_diagnose_effects.py): closed loop, p1 +20 kPa (10x the
sensor noise, near the floor of what the loop shows) and p2 -50 kPa. An
offset that reads as extra load (p1 high or p2 low) is a look-alike of
payload_mass on low-acceleration data; with both candidates the engine then
says "ambiguous between" with the separating test below (sensor artefacts are
preferred in a tie)."""
from ..replay import SensorArtefacts
from .base import Effect


def _apply(params, value, channel="p1"):
    return params, SensorArtefacts(**{"offset_" + channel: float(value)})


EFFECT = Effect(
    name="pressure_sensor_offset", param="offset", unit="Pa", bounds=(-1.5e5, 1.5e5),
    grid=(-1e5, -3e4, -1e4, 0.0, 1e4, 3e4, 1e5), apply=_apply, kind="sensor", channels=("p1", "p2"),
    signature=("constant offset of one pressure channel: a constant force A_i*offset in the force balance, "
               "the other chamber unaffected; the same at rest and while moving, independent of acceleration"),
    separating_test=("vent both chambers to tank (p = 0 gauge): an offset sensor reads its offset, a payload "
                     "or friction change reads 0 Pa"),
    meaning="measured minus true pressure")
