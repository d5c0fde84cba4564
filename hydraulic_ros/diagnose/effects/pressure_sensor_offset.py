"""pressure_sensor_offset: measured minus true pressure of one chamber sensor (Pa).

Shows in the force balance as a constant force A_i * offset, and a little in the hydraulic
balance (the orifice sees the true pressure). Look-alikes: a payload (a constant load; but a
payload cannot read as less load), a gain error (a force proportional to the pressure).
Proven: shared recording b3 (p1, -15 kPa: -14.98 kPa), generator (p2, +20 kPa)."""
from ..fitting import Param
from .base import Effect, Variant


def _variant(ch):
    return Variant(ch, (Param("offset", f"art:offset_{ch}", "Pa", -3e5, 3e5, 5e3, grid=(-3e4, -1e4, 1e4, 3e4)),),
                   report=(("channel", ch),))


def _inject(value, base):
    """``(channel, offset [Pa])`` -> that sensor's offset."""
    ch, v = value
    return {f"pressure_sensor_offset_{ch}": float(v)}


EFFECT = Effect(
    name="pressure_sensor_offset", kind="sensor", subsystems=("hydraulic", "force"),
    variants=(_variant("p1"), _variant("p2")),
    signature=("a constant force A_i * offset in the force balance, the same at every pressure level, "
               "at rest and while moving"),
    separating_test=("vent both chambers to tank (p = 0 gauge): an offset sensor reads its offset, a gain error "
                     "reads 0 Pa; a payload reads 0 Pa too"),
    meaning="measured minus true pressure", lookalikes=("pressure_sensor_gain", "payload_mass", "load_spring"),
    example=("p1", -15000.0), example_source="shared recording b3: p1 sensor -15 kPa",
    injection=_inject,
    compensation="the offset is undone on every pressure sample before the estimator and the law",
    compensating_parameters=("pressure_sensor_offset_p1", "pressure_sensor_offset_p2"))
