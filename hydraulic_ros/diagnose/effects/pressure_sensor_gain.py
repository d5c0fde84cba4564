"""pressure_sensor_gain: measured over true pressure of one chamber sensor.

Shows in the force balance as a force (gain - 1) * A_i * p_i that follows the pressure level, and
in the hydraulic balance as a stiffness of that chamber alone off by the gain. Look-alike: an
offset (constant force), a payload. Proven: shared recording c5 (p1, 0.96: 0.960), generator (p2, 1.04)."""
from ..fitting import Param
from .base import Effect, Variant


def _variant(ch):
    return Variant(ch, (Param("gain", f"art:gain_{ch}", "", 0.5, 1.5, 0.01, grid=(0.95, 0.98, 1.02, 1.05), neutral=1.0),),
                   report=(("channel", ch),))


def _inject(value, base):
    """``(channel, gain)`` -> that sensor's gain."""
    ch, v = value
    return {f"pressure_sensor_gain_{ch}": float(v)}


EFFECT = Effect(
    name="pressure_sensor_gain", kind="sensor", subsystems=("hydraulic", "force"),
    variants=(_variant("p1"), _variant("p2")),
    signature="a force-balance error proportional to one chamber's pressure; that chamber's pressure swings scaled",
    separating_test=("apply two known pressures (dead-weight tester, or supply and tank): a gain error grows with "
                     "the pressure, an offset does not"),
    meaning="measured over true pressure", lookalikes=("pressure_sensor_offset", "payload_mass"),
    example=("p1", 0.96), example_source="shared recording c5: p1 sensor gain 0.96",
    injection=_inject,
    compensation="the gain is undone on every pressure sample before the estimator and the law",
    compensating_parameters=("pressure_sensor_gain_p1", "pressure_sensor_gain_p2"))
