"""payload_mass: unmodelled moving mass (kg added to the piston's ``mass``).

Shows in the force balance as a constant extra load m g (plus m x'' during accelerations, a few
newtons at most under these controllers). Look-alikes: a pressure offset that reads as more load,
a load spring (its mean force). Proven: shared recording b7 (3 kg: 3.01 kg), generator (4 kg)."""
from .base import Effect, single

EFFECT = Effect(
    name="payload_mass", kind="plant", subsystems=("force",),
    variants=single("mass", "payload", "kg", -0.45, 100.0, 0.5, (0.5, 2.0, 6.0, 15.0)),
    signature="a constant extra load m*g in the force balance at every position and pressure level",
    separating_test=("vent both chambers to tank with the piston on its bottom stop: a payload leaves both sensors "
                     "at 0 Pa, an offset sensor reads its offset; move to another height: a spring's force changes, "
                     "a mass's does not"),
    meaning="unmodelled moving mass", lookalikes=("pressure_sensor_offset", "load_spring", "pressure_sensor_gain"),
    example=3.0, example_source="shared recording b7: 3 kg on the rod",
    compensation="the moving mass m in the law and the estimator", compensating_parameters=("mass",))
