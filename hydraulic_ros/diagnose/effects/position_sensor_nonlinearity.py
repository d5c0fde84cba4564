"""position_sensor_nonlinearity: the LVDT reads ``x + quadratic (x - centre)^2`` (sensor artefacts
``position_sensor_quadratic`` [1/m], ``position_sensor_centre`` [m]); a sensor artefact.

Shows in both balances as a velocity (and volume change) that is scaled by ``1 + 2 q (x - c)``: the
hydraulic balance sees a flow that the measured motion over- or under-reads in proportion to the
distance from the centre, the force balance friction and inertia off the same way, in opposite
directions on either side of the centre. Undone on the samples (the inverse root), the balances are
replayed on the true position. Look-alikes: position-dependent friction (force only), a load spring.
Proven: shared recording s07 (-0.6 1/m about 0.07 m)."""
from ..fitting import Param
from .base import Effect, Variant

EFFECT = Effect(
    name="position_sensor_nonlinearity", kind="sensor", subsystems=("hydraulic", "force"),
    variants=(Variant("", (Param("quadratic", "art:position_quadratic", "1/m", -20.0, 20.0, 0.1,
                                 grid=(-1.0, -0.3, 0.3, 1.0)),
                           Param("centre", "art:position_centre", "m", -0.1, 0.3, 0.005))),),
    signature=("flow and motion disagree in proportion to the distance from one position, with opposite signs on "
               "either side of it, in both balances"),
    separating_test="move to known positions (gauge blocks, a second sensor): the reading's error grows with the square of the distance",
    meaning="quadratic position-sensor nonlinearity",
    lookalikes=("position_dependent_friction", "load_spring", "sensor_lag"),
    example=(-0.6, 0.07), example_source="shared recording s07: -0.6 1/m about 0.07 m",
    injection=lambda value, base: {"position_sensor_quadratic": float(value[0]),
                                   "position_sensor_centre": float(value[1])},
    compensation="the nonlinearity undone on every position sample (the inverse root)",
    compensating_parameters=("position_sensor_quadratic", "position_sensor_centre"))
