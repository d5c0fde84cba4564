"""The effect catalogue: one module per effect, each exporting ``EFFECT`` (an
:class:`~.base.Effect`), registered explicitly in :data:`REGISTERED` (order: sensor artefacts
first, then valve, then plant effects; in a tie the diagnosis prefers the earlier kind).

Adding an effect is one module here plus its test (docs/developer/add_an_effect.md); where its
physics is new, its parameters get a spec in :mod:`hydraulic_ros.model.parameters` and its
equation a term in :mod:`hydraulic_ros.model.plant`.
"""
from __future__ import annotations

from importlib import import_module

REGISTERED = ("valve_transport_delay", "pressure_sensor_offset", "pressure_sensor_gain", "sensor_lag",
              "position_sensor_nonlinearity", "internal_leakage", "valve_null_bias", "valve_deadband",
              "valve_underlap", "valve_asymmetry", "supply_pressure_drop", "supply_pressure_ripple", "entrained_air",
              "pressure_line", "payload_mass", "load_spring", "load_compliance", "friction_drift", "thermal_drift",
              "position_dependent_friction", "direction_dependent_friction", "pressure_dependent_friction")
SHIPPED = REGISTERED  # the catalogue a diagnosis tries by default (every registered effect is proven)
ALL = REGISTERED


def load(names=None) -> list:
    """Effect objects by name (default: the shipped catalogue), in registration order.

    Parameters
    ----------
    names : iterable of str, optional
        Effect names out of :data:`REGISTERED`.

    Returns
    -------
    list of Effect

    Raises
    ------
    KeyError
        One line naming an unknown effect and the known ones.
    """
    names = list(names) if names is not None else list(SHIPPED)
    for n in names:
        if n not in ALL:
            raise KeyError(f"unknown effect '{n}'; known: {', '.join(ALL)}")
    return [import_module(f"{__name__}.{n}").EFFECT for n in names]


def by_name(name: str):
    """The registered :class:`~.base.Effect` called ``name``."""
    return load([name])[0]


def render_config(effect) -> str:
    """The text of ``config/effects/NAME.yaml``: plant_sim's parameters that hide the effect at its
    ``example`` size (the key ``/**/plant_sim`` reaches no other node, so the controller's model does
    not see it; ``hydraulic-demo --close-the-loop NAME``)."""
    from ...model.parameters import load_parameters, yaml_float

    values = effect.inject(effect.example, load_parameters())
    lines = [f"# {effect.name}: {effect.meaning} ({effect.example_source}).",
             "# Generated from hydraulic_ros/diagnose/effects/" + effect.name + ".py (python -m "
             "hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.",
             "# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,",
             f"# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop {effect.name}).",
             "/**/plant_sim:", "  ros__parameters:"]
    for k, v in values.items():
        lines.append(f"    {k}: {int(v) if isinstance(v, int) and not isinstance(v, bool) else yaml_float(v)}")
    return "\n".join(lines) + "\n"


def uncompensated_parameters() -> dict:
    """The main parameter of every form of the effects the controller cannot compensate -> why
    (smc_controller logs it when its model carries a non-neutral value)."""
    from .base import parameter_name

    out = {}
    for e in load(REGISTERED):
        if e.not_compensated:
            for v in e.variants:
                out.setdefault(parameter_name(v.params[0].target), e.not_compensated)
    return out
