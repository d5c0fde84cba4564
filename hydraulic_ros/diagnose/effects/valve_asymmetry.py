"""valve_asymmetry: flow gain for x_v < 0 over that for x_v > 0 (plant extension ``asymmetry_ratio``).

Shows in the hydraulic balance while the spool is negative. Proven: shared recording b6 (0.8: 0.800),
generator (0.75)."""
from .base import Effect, single

EFFECT = Effect(
    name="valve_asymmetry", kind="valve", subsystems=("hydraulic",),
    variants=single("ratio", "plant:asymmetry_ratio", "", 0.2, 5.0, 0.05, (0.7, 0.85, 1.2, 1.5), neutral=1.0),
    signature="flow (pressure rates and piston speed) wrong only while the spool is negative (retracting)",
    separating_test="equal and opposite spool steps: compare extension and retraction velocities",
    meaning="flow gain for x_v < 0 over that for x_v > 0", lookalikes=("supply_pressure_drop",),
    example=0.8, example_source="shared recording b6: negative openings pass 0.8 of the flow",
    compensation="the negative-opening branch of b carries Cv * ratio", compensating_parameters=("asymmetry_ratio",))
