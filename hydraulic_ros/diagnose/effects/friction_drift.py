"""friction_drift: alpha0, alpha1 scaled by 1 + r t (``friction_drift_rate``, 1/s of run time).

Proven only on recordings with a continuous run time (test/test_diagnose_effects.py
builds them, closed loop, rate 0.02 and 0.05 1/s). The generator's closed-loop
recordings restart the simulator's time at the second (validation) part, so an
injected drift resets there (friction back to its start value) and the fitted
rate is wrong on held-out data: stays EXPERIMENTAL until generator.generate
carries the run time over (rescale alpha0, alpha1 by 1 + r T1 for the second
part). In open loop the valve sets the velocity and friction hardly shows: no
detection there (verdict none), as expected."""
from .base import Effect, plant_param

EFFECT = Effect(
    name="friction_drift", param="rate", unit="1/s", bounds=(-0.08, 0.08),
    grid=(-0.06, -0.02, -0.005, 0.0, 0.005, 0.02, 0.06), apply=plant_param("friction_drift_rate"), kind="plant",
    signature="force-balance residual while sliding that grows with run time (late in the run)",
    separating_test="repeat one motion at the start and the end of the run",
    meaning="friction changes over time (temperature)")
