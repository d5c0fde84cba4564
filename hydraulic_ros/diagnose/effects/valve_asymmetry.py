"""valve_asymmetry: flow gain for x_v < 0 over that for x_v > 0 (plant extension ``asymmetry_ratio``).

Proven (test/test_diagnose_effects.py): closed loop (the controller
compensates the gain difference with a larger negative spool opening), ratio
0.7 and 1.4; regime: moving down."""
from .base import Effect, plant_param

EFFECT = Effect(
    name="valve_asymmetry", param="ratio", unit="", bounds=(0.3, 3.0), neutral=1.0,
    grid=(0.5, 0.7, 0.85, 1.0, 1.2, 1.5, 2.0), apply=plant_param("asymmetry_ratio"), kind="valve",
    signature="velocity (x_p slope) wrong only while the spool is negative (retracting)",
    separating_test="equal and opposite spool steps: compare extension and retraction velocities",
    meaning="flow gain for x_v < 0 over that for x_v > 0")
