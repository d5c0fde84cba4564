"""pressure_dependent_friction: seal friction that grows with the chamber pressures, the Coulomb level
``alpha0 + coefficient (p1 + p2)`` [N/Pa] (plant extension ``friction_pressure_coefficient``).

Shows in the force balance as a friction error of the sign of the motion that follows the pressure
level: larger at high pressures, the same moving up or down at equal pressures. The fit re-calibrates
alpha0 beside it (at the recording's mean pressures a pressure-dependent level and a constant one are
the same). Look-alikes: position- or direction-dependent friction (when the pressures follow the
position or the direction), friction drift (when they drift). Proven: shared recording s04
(alpha0 24 N + 5e-5 N/Pa (p1 + p2))."""
from .base import Effect, single

EFFECT = Effect(
    name="pressure_dependent_friction", kind="plant", subsystems=("force",),
    variants=single("coefficient", "plant:friction_pressure_coefficient", "N/Pa", -1e-3, 1e-3, 1e-5,
                    (-3e-5, 2e-5, 5e-5, 1e-4)),
    signature=("a friction error of the sign of the motion that grows with p1 + p2, the same up and down at "
               "equal pressures"),
    separating_test=("constant-speed strokes at two supply pressures (or two pre-loads): seal friction that "
                     "follows the pressure changes between them, other friction does not"),
    meaning="seal friction grows with the chamber pressures",
    lookalikes=("position_dependent_friction", "direction_dependent_friction", "friction_drift"),
    example=5e-5, example_source="shared recording s04: 5e-5 N/Pa",
    compensation="the estimator's Coulomb level alpha0 + c (p1 + p2) from the measured pressures",
    compensating_parameters=("friction_pressure_coefficient",))
