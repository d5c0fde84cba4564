"""valve_deadband: spool overlap, no flow while |x_v - bias| < width (plant extension ``deadband_width``).

Shows in the hydraulic balance around spool zero crossings. Proven: shared recording b1 (0.25 V: 0.249 V),
generator (0.2 V, proportional loop)."""
from .base import Effect, single

EFFECT = Effect(
    name="valve_deadband", kind="valve", subsystems=("hydraulic",),
    variants=single("width", "plant:deadband_width", "V", 0.0, 2.0, 0.05, (0.05, 0.15, 0.4, 1.0)),
    signature="no flow (pressures flat at fixed position) while the spool is near zero; normal flow at large openings",
    separating_test="slow spool ramp through zero with the piston blocked: pressures start to change only past +-width",
    meaning="spool overlap", lookalikes=("valve_null_bias", "internal_leakage"),
    example=0.25, example_source="shared recording b1: overlap 0.25 V either side",
    compensation="a smooth deadband inverse on the command", compensating_parameters=("deadband_width",))
