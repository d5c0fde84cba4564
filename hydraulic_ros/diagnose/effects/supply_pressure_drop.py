"""supply_pressure_drop: supply pressure sags with the flow drawn (plant extension ``supply_droop``, Pa per m^3/s).

Proven (test/test_diagnose_effects.py): closed loop, confined to the
high-flow moments of the step responses, droop 2e10 and 3e10 Pa s/m^3 (2-3 bar of
sag per 1e-5 m^3/s drawn). Below ~5e9 the sag is within the noise of
these short recordings and the held-out gain stays under 30 %."""
from .base import Effect, plant_param

EFFECT = Effect(
    name="supply_pressure_drop", param="supply_droop", unit="Pa s/m^3", bounds=(0.0, 5e10),
    grid=(0.0, 1e9, 3e9, 1e10, 2.5e10, 5e10), apply=plant_param("supply_droop"), kind="plant",
    signature="at high flow the supplied chamber pressure and the velocity fall short; nothing at small openings",
    separating_test="measure p_s during large spool steps",
    meaning="supply pressure falls by droop * flow drawn")
