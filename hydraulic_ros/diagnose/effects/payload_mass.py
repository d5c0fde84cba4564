"""payload_mass: unmodelled moving mass (kg added to the piston's ``mass``)."""
from ..replay import SensorArtefacts
from .base import Effect


def _apply(params, value, channel=None):
    return params.replace(mass=params["mass"] + float(value)), SensorArtefacts()


EFFECT = Effect(
    name="payload_mass", param="mass", unit="kg", bounds=(-0.45, 30.0),
    grid=(-0.4, 0.0, 0.5, 2.0, 6.0, 15.0, 30.0), apply=_apply, kind="plant",
    signature="extra load m*g in the force balance (A1 p1 - A2 p2 higher at rest) and extra inertia in accelerations",
    separating_test="compare holding pressures at two positions with a sensor swap: a mass loads both sensors consistently, an offset follows the sensor",
    meaning="unmodelled moving mass")
