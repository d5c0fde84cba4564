"""internal_leakage: laminar leak across the piston q = c (p1 - p2) (plant extension ``leakage_coefficient``)."""
from .base import Effect, plant_param

EFFECT = Effect(
    name="internal_leakage", param="coefficient", unit="m^3/(s Pa)", bounds=(0.0, 2e-10),
    grid=(0.0, 1e-12, 4e-12, 1.5e-11, 5e-11, 2e-10), apply=plant_param("leakage_coefficient"), kind="plant",
    signature="chamber pressures converge (p1 - p2 shrinks) and the piston creeps while the spool is closed",
    separating_test="hold the spool closed with the piston blocked: p1 - p2 decays exponentially",
    meaning="laminar leak across the piston")
