"""valve_null_bias: the spool's hydraulic null is not at 0 V; flow as if x_v - bias (plant extension
``valve_null_bias``). A controller compensates it with a command offset: u - bias.

Shows in the hydraulic balance: at the measured spool's zero the model has no flow, the plant has
the flow of -bias (pressures drift the same way whatever p1 - p2 is). Look-alikes: internal
leakage (drift towards equal pressures), deadband (no drift at all near zero).
Proven: shared recording c1 (0.12 V: 0.120 V), generator (-0.1 V)."""
from .base import Effect, single

EFFECT = Effect(
    name="valve_null_bias", kind="valve", subsystems=("hydraulic",),
    variants=single("bias", "plant:valve_null_bias", "V", -2.0, 2.0, 0.02, (-0.2, -0.05, 0.05, 0.2)),
    signature="with the spool at 0 V the chambers fill and drain as if it were at -bias; the piston holds with x_v = bias",
    separating_test=("piston blocked, spool stepped to small +-values: the pressure rates vanish at x_v = bias, "
                     "not at 0 V; a leak instead makes p1 - p2 decay whatever the spool"),
    meaning="spool null offset", lookalikes=("internal_leakage", "valve_deadband"),
    example=0.12, example_source="shared recording c1: null at +0.12 V",
    compensation="a command offset u + bias before the saturation", compensating_parameters=("valve_null_bias",))
