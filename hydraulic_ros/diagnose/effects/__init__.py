"""Effect catalogue: one module per effect; ``CATALOGUE`` lists the shipped (proven) ones.

Sensor artefacts come first: the diagnosis checks them before plant physics."""
from importlib import import_module

SHIPPED = ("valve_transport_delay", "pressure_sensor_offset", "sensor_lag", "internal_leakage", "payload_mass",
           "valve_deadband", "valve_asymmetry", "supply_pressure_drop", "position_dependent_friction",
           "entrained_air", "friction_drift")
# modules written but not yet proven by a concealed-case test: not in the default catalogue (none now)
EXPERIMENTAL = ()
ALL = SHIPPED + EXPERIMENTAL


def load(names=None):
    """Effect objects by name (default: the shipped catalogue), in catalogue order."""
    names = list(names) if names is not None else list(SHIPPED)
    for n in names:
        if n not in ALL:
            raise KeyError(f"unknown effect '{n}'; known: {', '.join(ALL)}")
    return [import_module(f"{__name__}.{n}").EFFECT for n in names]


CATALOGUE = SHIPPED
