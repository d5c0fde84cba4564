"""valve_transport_delay: pure delay between command and spool (plant extension ``valve_delay``).

Shows in the valve balance only: the measured spool lags the two-lag valve model driven by the
command by a constant time. Proven: shared recording b4 (3 ms: 3.000 ms), generator (2 ms)."""
from .base import Effect, single

EFFECT = Effect(
    name="valve_transport_delay", kind="valve", subsystems=("valve",),
    variants=single("delay", "plant:valve_delay", "s", 0.0, 0.02, 1e-3, (5e-4, 1e-3, 2e-3, 4e-3, 8e-3)),
    signature="spool x_v lags the command u by a constant time at every frequency; x_v residual correlates with u'",
    separating_test="valve Bode test: phase falls linearly with frequency (delay) rather than saturating (lag)",
    meaning="pure delay between command and spool", lookalikes=(),
    example=3e-3, example_source="shared recording b4: 3 ms",
    not_compensated="a transport delay is not compensated (no predictor in the law)")
