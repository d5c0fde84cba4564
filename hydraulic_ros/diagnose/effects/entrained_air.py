"""entrained_air: 1/beta_e = 1/beta + a/(p + p_atm) (``air_fraction``, volume fraction at atmosphere).

Proven (test/test_diagnose_effects.py): closed loop, air_fraction 0.1 (beta_e
about 20 % low at mid pressure) and 0.3."""
from .base import Effect, plant_param

EFFECT = Effect(
    name="entrained_air", param="air_fraction", unit="", bounds=(0.0, 1.0),
    grid=(0.0, 0.02, 0.08, 0.25, 0.6, 1.0), apply=plant_param("air_fraction"), kind="plant",
    signature="pressure transients slower than the model, most at low chamber pressure",
    separating_test="pressure step response at two pre-charge levels: air makes the low-pressure one slower",
    meaning="effective bulk modulus falls at low pressure")
