"""entrained_air: 1/beta_e = 1/beta + a/(p + p_atm) (plant extension ``air_fraction``).

Shows in the hydraulic balance: the oil stiffness depends on the pressure (a constant error of beta
is a recalibration). Proven: shared recording b9 (air fraction 0.086), generator (0.1: 0.08)."""
from .base import Effect, single

EFFECT = Effect(
    name="entrained_air", kind="plant", subsystems=("hydraulic",),
    variants=single("air_fraction", "plant:air_fraction", "", 0.0, 1.0, 0.01, (0.01, 0.03, 0.1, 0.3)),
    signature="pressure transients softer than the model at low chamber pressure, stiffer at high pressure",
    separating_test="pressure step response at two pre-charge levels: air makes the low-pressure one slower",
    meaning="effective bulk modulus falls at low pressure", lookalikes=(),
    example=0.1, example_source="generator proof: air fraction 0.1",
    not_compensated="entrained air is not compensated")
