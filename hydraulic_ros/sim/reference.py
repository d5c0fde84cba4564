"""Tight-tolerance reference of the closed loop with scipy's Radau (rtol 1e-9).

The same plant equations (:func:`plant_rhs`, :func:`plant_jacobian`) and the
same controller step as the fast simulator; only the integration differs:
every 1 ms interval with the command held is solved by
``scipy.integrate.solve_ivp(method="Radau")``. Used by the accuracy test and
``hydraulic-bench sim``.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..control.estimators import FE_F, FE_V, FE_ZDOT, N_FE, estimator_config, friction_estimator_step
from ..control.references import REF_START, reference_eval
from ..control.sliding_mode import CO_U, N_CO, control_law
from ..model.plant import P1, P2, XP, plant_jacobian, plant_rhs, rest_state

# absolute tolerances per state (x_v, x_v', x_p, v_p, p1, p2, z)
REFERENCE_ATOL = np.array([1e-9, 1e-6, 1e-11, 1e-10, 1e-4, 1e-4, 1e-11])


def reference_closed_loop(params, controller, reference, duration: float, dt: float = 1e-3,
                          initial_position: float | None = None, rtol: float = 1e-9):
    """Returns (t, states (n, 7), u (n,)) of the noise-free closed loop."""
    P = params.to_array()
    ctrl = controller.to_array()
    ref = reference.to_array()
    est_cfg = estimator_config()
    x0 = ref[REF_START] if initial_position is None else initial_position
    y = rest_state(params, x0)
    n = int(round(duration / dt))
    est = np.zeros(N_FE)
    out = np.zeros(N_CO)
    states = np.zeros((n, 7))
    us = np.zeros(n)
    for k in range(n):
        t = k * dt
        states[k] = y
        friction_estimator_step(est, y[XP], y[P1], y[P2], dt, P, est_cfg)
        xd, xd1, xd2, xd3 = reference_eval(ref, t)
        control_law(ctrl, P, y[XP], est[FE_V], y[P1], y[P2], est[FE_F], est[FE_ZDOT], xd, xd1, xd2, xd3, out)
        u = float(out[CO_U])
        us[k] = u

        def f(tt, yy, u=u):
            d = np.empty(7)
            plant_rhs(tt, yy, u, P, d)
            return d

        def jac(tt, yy, u=u):
            J = np.empty((7, 7))
            plant_jacobian(tt, yy, u, P, J)
            return J

        sol = solve_ivp(f, (t, t + dt), y, method="Radau", rtol=rtol, atol=REFERENCE_ATOL, jac=jac)
        if not sol.success:
            raise RuntimeError(f"reference integration failed at t = {t:.4f} s: {sol.message}")
        y = sol.y[:, -1].copy()
    return np.arange(n) * dt, states, us
