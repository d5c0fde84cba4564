"""friction_drift: alpha0, alpha1 scaled by 1 + r t (``friction_drift_rate``, 1/s of run time).

Shows in the force balance as a friction error that grows with run time. Look-alikes: a load
spring or position-dependent friction when the position drifts with time. Proven: shared recording b8 (rate
-0.010 1/s), generator (0.01 1/s)."""
from .base import Effect, single

EFFECT = Effect(
    name="friction_drift", kind="plant", subsystems=("force",),
    variants=single("rate", "plant:friction_drift_rate", "1/s", -0.1, 0.1, 1e-3, (-0.02, -0.005, 0.005, 0.02)),
    signature="force-balance residual while sliding that grows with run time (late in the run)",
    separating_test="repeat one motion at the start and the end of the run",
    meaning="friction changes over time (temperature)", lookalikes=("load_spring", "position_dependent_friction"),
    example=-0.005, example_source="generator proof: friction -0.5 % per second of run time",
    not_compensated="friction drift over run time is not compensated")
