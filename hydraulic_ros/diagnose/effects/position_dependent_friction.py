"""position_dependent_friction: alpha0, alpha1 scaled by 1 + g (x_p - L/2) (``friction_position_gradient``, 1/m).

Proven (test/test_diagnose_effects.py): closed loop (the sliding-mode law
and friction estimator absorb it in the tracking error), gradient 3 and 8 1/m
(friction 10-30 % off in the lower part of the stroke used)."""
from .base import Effect, plant_param

EFFECT = Effect(
    name="position_dependent_friction", param="gradient", unit="1/m", bounds=(-10.0, 10.0),
    grid=(-8.0, -4.0, -1.5, 0.0, 1.5, 4.0, 8.0), apply=plant_param("friction_position_gradient"), kind="plant",
    signature="force-balance residual while sliding that changes sign along the stroke",
    separating_test="constant-velocity strokes over the full length: friction force versus position",
    meaning="friction varies along the stroke")
