"""Tight-tolerance references of the simulator with scipy's Radau on the same equations.

The same plant equations (:func:`plant_rhs`, :func:`plant_jacobian`, in the
plant's 7- or 11-state layout) and, in closed loop, the same sensor artefacts,
sample correction, estimator and controller step as the fast simulator (noise
free); only the integration differs: ``scipy.integrate.solve_ivp(method="Radau")``
over the whole run with the command held (open loop) or over every control
interval (closed loop, restarted each step). Used by the accuracy tests, the
Radau grid (:mod:`hydraulic_ros.sim.radau_grid`) and ``hydraulic-bench sim``.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..control.estimators import N_FE, estimator_config
from ..control.references import REF_START, reference_eval
from ..control.sample_correction import control_step
from ..control.sliding_mode import N_CO
from ..model.plant import XP, plant_jacobian, plant_rhs, pressure_sensor_slots, rest_state
from ..model.sensors import SensorArtefacts, sense, settle_lag

# absolute tolerances per state (x_v, x_v', x_p, v_p, p1, p2, z; structural: p1_port, p2_port, x_L, v_L)
REFERENCE_ATOL = np.array([1e-9, 1e-6, 1e-11, 1e-10, 1e-4, 1e-4, 1e-11, 1e-4, 1e-4, 1e-11, 1e-10])


def _functions(P, u, n):
    def f(tt, yy):
        d = np.empty(n)
        plant_rhs(tt, yy, u, P, d)
        return d

    def jac(tt, yy):
        J = np.empty((n, n))
        plant_jacobian(tt, yy, u, P, J)
        return J

    return f, jac


def reference_open_loop(params, u: float, duration: float, dt: float = 1e-3, initial_position: float = 0.05,
                        rtol: float = 1e-10, atol_scale: float = 1.0):
    """Open loop with the valve command ``u`` [V] held from the rest state at ``initial_position``
    [m]: one Radau solve. Returns (t, states (n, 7 or 11)) at the samples k dt (as
    ``simulate_open_loop`` logs them: the state at the start of each step).

    Parameters
    ----------
    params : PlantParameters
        The plant.
    u : float
        Held valve command [V].
    duration, dt : float
        Run length and sample interval [s].
    initial_position : float, optional
        Start position [m].
    rtol : float, optional
        Radau's relative tolerance [1].
    atol_scale : float, optional
        Factor on the default absolute tolerances.

    Returns
    -------
    tuple
        (t [s], states (SI units)).
    """
    P = params.to_array()
    y0 = rest_state(params, initial_position)
    f, jac = _functions(P, float(u), y0.shape[0])
    n = int(round(duration / dt))
    t = np.arange(n) * dt
    sol = solve_ivp(f, (0.0, t[-1]), y0, method="Radau", rtol=rtol,
                    atol=REFERENCE_ATOL[:y0.shape[0]] * atol_scale, jac=jac, t_eval=t)
    if not sol.success:
        raise RuntimeError(f"reference integration failed: {sol.message}")
    return t, sol.y.T.copy()


def reference_closed_loop(params, controller, reference, duration: float, dt: float = 1e-3,
                          initial_position: float | None = None, rtol: float = 1e-9, atol_scale: float = 1.0,
                          model_params=None, sensors: SensorArtefacts | None = None,
                          model_sensors: SensorArtefacts | None = None):
    """Returns (t, states (n, 7 or 11), u (n,)) of the noise-free closed loop (controller's model
    ``model_params``, default the plant's; ``sensors`` the measurements' artefacts, ``model_sensors``
    those the controller undoes, as ``simulate_closed_loop`` takes them).

    Parameters
    ----------
    params : PlantParameters
        The true plant.
    controller, reference
        Gains and reference (objects with ``to_array``).
    duration, dt : float
        Run length and control period [s].
    initial_position : float, optional
        Start position [m] (None: the reference's start).
    rtol : float, optional
        Radau's relative tolerance [1].
    atol_scale : float, optional
        Factor on the default absolute tolerances.
    model_params : PlantParameters, optional
        The controller's model.
    sensors, model_sensors : SensorArtefacts, optional
        Artefacts of the measurements and those the controller undoes.

    Returns
    -------
    tuple
        (t [s], states (SI units), u [V]).
    """
    P = params.to_array()
    Pm = (model_params or params).to_array()
    ctrl = controller.to_array()
    ref = reference.to_array()
    est_cfg = estimator_config()
    sa = (sensors or SensorArtefacts()).to_array()
    sa_model = (model_sensors or SensorArtefacts()).to_array()
    x0 = ref[REF_START] if initial_position is None else initial_position
    y = rest_state(params, x0)
    ns = y.shape[0]
    i1, i2 = pressure_sensor_slots(P, ns)
    atol = REFERENCE_ATOL[:ns] * atol_scale
    lag = np.zeros(2)
    settle_lag(lag, y[XP], sa)
    n = int(round(duration / dt))
    est = np.zeros(N_FE)
    out = np.zeros(N_CO)
    meas = np.zeros(3)
    corr = np.zeros(5)
    states = np.zeros((n, ns))
    us = np.zeros(n)
    u = 0.0
    for k in range(n):
        t = k * dt
        states[k] = y
        sense(y[XP], y[i1], y[i2], sa, lag, dt, meas)
        xd, xd1, xd2, xd3 = reference_eval(ref, t)
        u = float(control_step(ctrl, Pm, est_cfg, sa_model, True, est, meas[0], meas[1], meas[2], u, dt, xd, xd1, xd2,
                               xd3, corr, out))
        us[k] = u
        f, jac = _functions(P, u, ns)
        sol = solve_ivp(f, (t, t + dt), y, method="Radau", rtol=rtol, atol=atol, jac=jac)
        if not sol.success:
            raise RuntimeError(f"reference integration failed at t = {t:.4f} s: {sol.message}")
        y = sol.y[:, -1].copy()
    return np.arange(n) * dt, states, us
