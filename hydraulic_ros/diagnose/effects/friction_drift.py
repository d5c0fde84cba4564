"""friction_drift: alpha0, alpha1 scaled by 1 + r t (``friction_drift_rate``, 1/s of run time)."""
from .base import Effect, plant_param

EFFECT = Effect(
    name="friction_drift", param="rate", unit="1/s", bounds=(-0.08, 0.08),
    grid=(-0.06, -0.02, -0.005, 0.0, 0.005, 0.02, 0.06), apply=plant_param("friction_drift_rate"), kind="plant",
    signature="force-balance residual while sliding that grows with run time (late in the run)",
    separating_test="repeat one motion at the start and the end of the run",
    meaning="friction changes over time (temperature)")
