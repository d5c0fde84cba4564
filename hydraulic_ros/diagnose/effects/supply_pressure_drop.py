"""supply_pressure_drop: supply pressure sags with the flow drawn (plant extension ``supply_droop``, Pa per
m^3/s). Shows in the hydraulic balance at large openings. Proven: shared recording b5, generator (1.5e10 Pa
s/m^3: 1.50e10)."""
from .base import Effect, single

EFFECT = Effect(
    name="supply_pressure_drop", kind="plant", subsystems=("hydraulic",),
    variants=single("supply_droop", "plant:supply_droop", "Pa s/m^3", 0.0, 5e11, 1e9, (3e9, 1e10, 3e10, 1e11)),
    signature="at high flow the supplied chamber fills slower than the model; nothing at small openings",
    separating_test="measure p_s during large spool steps",
    meaning="supply pressure falls by droop * flow drawn", lookalikes=("valve_asymmetry", "supply_pressure_ripple"),
    example=1.5e10, example_source="generator proof: 1.5e10 Pa s/m^3",
    not_compensated="supply droop is not compensated")
