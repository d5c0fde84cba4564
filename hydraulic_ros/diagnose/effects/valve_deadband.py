"""valve_deadband: spool overlap, no flow while |x_v| < width (plant extension ``deadband_width``).

Proven (test/test_diagnose_effects.py): closed loop (the controller pushes the
spool through the overlap, the tracking error stays small), 0.1 V and 0.3 V;
regime: spool near zero."""
from .base import Effect, plant_param

EFFECT = Effect(
    name="valve_deadband", param="width", unit="V", bounds=(0.0, 2.0),
    grid=(0.0, 0.05, 0.15, 0.4, 1.0, 2.0), apply=plant_param("deadband_width"), kind="valve",
    signature="no piston motion and flat pressures while the spool is near zero; normal flow at large openings",
    separating_test="slow spool ramp through zero: flow starts only past +-width",
    meaning="spool overlap")
