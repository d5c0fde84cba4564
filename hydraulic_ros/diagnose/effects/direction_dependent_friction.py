"""direction_dependent_friction: friction (alpha0, alpha1, alpha2) moving down (v < 0) over moving up
(plant extension ``friction_direction_ratio``); a controller compensates it with a
direction-dependent friction feed-forward.

Shows in the force balance as a friction error of one sign on the way down only.
Look-alike: a payload or pressure offset (constant force, both ways). Proven: shared recording c2 (1.4: 1.40),
generator (1.3)."""
from .base import Effect, single

EFFECT = Effect(
    name="direction_dependent_friction", kind="plant", subsystems=("force",),
    variants=single("ratio", "plant:friction_direction_ratio", "", 0.2, 5.0, 0.05, (0.7, 0.85, 1.2, 1.4),
                    neutral=1.0),
    signature="friction force moving down differs from moving up at the same speed; a constant load does not flip",
    separating_test="constant-speed strokes up and down: friction from A1 p1 - A2 p2 - m g in each direction",
    meaning="friction moving down over friction moving up",
    lookalikes=("payload_mass", "pressure_sensor_offset"),
    example=1.4, example_source="shared recording c2: friction moving down 1.4 times up",
    compensation="a direction-dependent friction level in the estimator", compensating_parameters=("friction_direction_ratio",))
