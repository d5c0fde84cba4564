"""Effect module interface: a model extension with one main parameter, bounds, units, signature."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from ..replay import SensorArtefacts


@dataclass(frozen=True)
class Effect:
    """One catalogue effect.

    ``apply(params, value, channel)`` returns (PlantParameters, SensorArtefacts)
    with the effect set to ``value`` of the main parameter ``param`` [``unit``]
    within ``bounds``; ``grid`` are the start points of the fit; ``channels``
    the sub-variants (e.g. which pressure sensor); ``kind`` "sensor", "valve" or
    "plant" (sensor artefacts are checked first); ``signature`` the expected
    residual pattern; ``separating_test`` the experiment that tells it apart."""

    name: str
    param: str
    unit: str
    bounds: tuple
    grid: tuple
    apply: Callable
    kind: str
    signature: str
    separating_test: str
    neutral: float = 0.0
    channels: tuple = (None,)
    meaning: str = ""
    extra: dict = field(default_factory=dict)


def plant_param(name: str):
    """apply() that sets one plant extension parameter."""

    def apply(params, value, channel=None):
        return params.replace(**{name: float(value)}), SensorArtefacts()

    return apply
