"""supply_pressure_drop: supply pressure sags with the flow drawn (plant extension ``supply_droop``, Pa per m^3/s)."""
from .base import Effect, plant_param

EFFECT = Effect(
    name="supply_pressure_drop", param="supply_droop", unit="Pa s/m^3", bounds=(0.0, 5e10),
    grid=(0.0, 1e9, 3e9, 1e10, 2.5e10, 5e10), apply=plant_param("supply_droop"), kind="plant",
    signature="at high flow the supplied chamber pressure and the velocity fall short; nothing at small openings",
    separating_test="measure p_s during large spool steps",
    meaning="supply pressure falls by droop * flow drawn")
