"""payload_mass: unmodelled moving mass (kg added to the piston's ``mass``).

Proven (test/test_diagnose_effects.py): closed loop, 2 and 8 kg. In this
cylinder (0.5 kg piston, ~90-270 N friction, accelerations below ~1 m/s^2 under
the project's controllers) the inertia term m x'' is a few newtons, so a
payload shows almost only as the constant weight m g: on such data it is a
look-alike of a pressure_sensor_offset (an offset is a constant force
A_i * offset). With both candidates the engine reports "ambiguous between ..."
with the separating test below. A payload cannot be negative (bounds), so an
offset that reads as *less* load (p1 reading low or p2 reading high) is not
confused with it; one that reads as more load (p1 high, p2 low) is."""
from ..replay import SensorArtefacts
from .base import Effect


def _apply(params, value, channel=None):
    return params.replace(mass=params["mass"] + float(value)), SensorArtefacts()


EFFECT = Effect(
    name="payload_mass", param="mass", unit="kg", bounds=(-0.45, 30.0),
    grid=(-0.4, 0.0, 0.5, 2.0, 6.0, 15.0, 30.0), apply=_apply, kind="plant",
    signature=("extra load m*g in the force balance (A1 p1 - A2 p2 higher at rest, both chambers) and extra inertia "
               "m*x'' during accelerations; x_p and p1 residuals while the controller holds or moves the load"),
    separating_test=("vent both chambers to tank with the piston on its bottom stop: a payload leaves both "
                     "sensors at 0 Pa, "
                     "an offset sensor reads its offset; or fast valve pulses (large x''): only a mass adds m*x''"),
    meaning="unmodelled moving mass")
