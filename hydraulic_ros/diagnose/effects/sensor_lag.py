"""sensor_lag: lag in the position signal, measured = 1/(tau s + 1)^order of the true position,
first order or second order (two equal lags); a sensor artefact.

Shows in the hydraulic balance: the pressures answer a stick-slip burst before the measured
position moves (the position is un-lagged there, exactly inside bursts, with short derivatives
elsewhere), and in the force balance (kinematics un-lagged on the smoothed signals). It is fitted
on the hydraulic balance only: with the bristle damping (sigma1 = 1e4 N s/m) the force balance
turns the un-lagging's velocity noise into force and would pull the time constant low. Proven: shared
recordings b2 (first
order, 4 ms: 4.03 ms), c7 (second order), generator (first order 5 ms; second order 2.5 ms)."""
from ..fitting import Param
from .base import Effect, Variant


def _variant(order):
    return Variant("first order" if order == 1 else "second order",
                   (Param("time_constant", "art:position_lag", "s", 0.0, 0.05, 1e-3, grid=(1e-3, 3e-3, 1e-2)),),
                   fixed=(("art:position_lag_order", order),), report=(("order", order),), rank=order - 1)


def _inject(value, base):
    """``tau`` [s] (first order) or ``(tau, order)``."""
    tau, order = value if isinstance(value, tuple) else (value, 1)
    return {"position_sensor_lag": float(tau), "position_sensor_lag_order": int(order)}


EFFECT = Effect(
    name="sensor_lag", kind="sensor", subsystems=("hydraulic", "force"), fit_subsystems=("hydraulic",),
    variants=(_variant(1), _variant(2)),
    signature="pressures lead the measured position by tau in every burst; pressures themselves unaffected",
    separating_test="move at constant velocity: a lag shifts x_p by tau*v without changing the pressures",
    meaning="lag in the position signal", lookalikes=("valve_transport_delay",),
    example=4e-3, example_source="shared recording b2: first-order LVDT lag 4 ms", injection=_inject,
    not_compensated="the LVDT lag is not compensated (the observer would need the lag's inverse)")
