"""pressure_dependent_friction: seal friction that grows with the chamber pressures, the Coulomb level
``alpha0 + coefficient (p1 + p2)`` [N/Pa] (plant extension ``friction_pressure_coefficient``).

Shows in the force balance as a friction error of the sign of the motion that follows the pressure
level: larger at high pressures, the same moving up or down at equal pressures. The fit re-calibrates
alpha0 beside it (at the recording's mean pressures a pressure-dependent level and a constant one are
the same). Look-alikes: position- or direction-dependent friction (when the pressures follow the
position or the direction), friction drift (when they drift). Proven: shared recording s04
(alpha0 24 N + 5e-5 N/Pa (p1 + p2))."""
from ..fitting import Param
from .base import Effect, Variant


def _rest_pressure_sum() -> float:
    """p1 + p2 [Pa] at the design page's rest state of the default configuration: the typical pressures
    at which a calibration sees the Coulomb level."""
    from ...model.parameters import load_parameters

    p1, p2 = load_parameters().rest_pressures()
    return float(p1 + p2)


REST_PRESSURE_SUM = _rest_pressure_sum()


def _inject(value, base):
    """``coefficient`` [N/Pa], with alpha0 lowered so that the Coulomb level at the rest pressures is the
    base's (the effect moves friction with the pressure, not its mean: as shared recording s04)."""
    p1, p2 = base.rest_pressures()
    return {"friction_pressure_coefficient": float(value), "alpha0": max(float(base["alpha0"]) - float(value) * (p1 + p2), 0.0)}

EFFECT = Effect(
    name="pressure_dependent_friction", kind="plant", subsystems=("force",),
    variants=(Variant("", (Param("coefficient", "plant:friction_pressure_coefficient", "N/Pa", 0.0, 1e-3, 1e-5,
                                 grid=(1e-5, 3e-5, 6e-5, 1e-4), couple=("alpha0", REST_PRESSURE_SUM)),)),),
    signature=("a friction error of the sign of the motion that grows with p1 + p2, the same up and down at "
               "equal pressures"),
    separating_test=("constant-speed strokes at two supply pressures (or two pre-loads): seal friction that "
                     "follows the pressure changes between them, other friction does not"),
    meaning="seal friction grows with the chamber pressures",
    lookalikes=("position_dependent_friction", "direction_dependent_friction", "friction_drift"),
    example=5e-5, example_source="shared recording s04: 5e-5 N/Pa", injection=_inject,
    compensation="the estimator's Coulomb level alpha0 + c (p1 + p2) from the measured pressures",
    compensating_parameters=("friction_pressure_coefficient",))
