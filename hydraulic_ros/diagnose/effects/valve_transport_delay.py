"""valve_transport_delay: pure delay between command and spool (plant extension ``valve_delay``)."""
from .base import Effect, plant_param

EFFECT = Effect(
    name="valve_transport_delay", param="delay", unit="s", bounds=(0.0, 5e-3),
    grid=(0.0, 2.5e-4, 5e-4, 1e-3, 2e-3, 3.5e-3), apply=plant_param("valve_delay"), kind="sensor",
    signature="spool x_v lags the command u by a constant time at every frequency; x_v residual correlates with u'",
    separating_test="valve Bode test: phase falls linearly with frequency (delay) rather than saturating (lag)",
    meaning="pure delay between command and spool")
