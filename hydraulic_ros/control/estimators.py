"""Velocity and friction estimation on measured signals (numba).

The friction estimator is the thesis' LuGre model (eq. 5.5-5.7, figure 5.6)
driven by an estimate of the piston velocity. Two velocity estimators:

- ``observer`` (default): a kinematic observer on the LVDT position, states
  ``(x_p, v_p, a_p)`` (constant-acceleration model, triple error pole at
  ``exp(-w dt)``). Its friction force is what the piston equation eq. 3.30
  leaves of the measured driving force, ``F_f = p1 A1 - p2 A2 - m g - m a``.
  Why not the LuGre force alone for the acceleration in e'': with m = 0.5 kg
  a force error of 1 N is 2 m/s^2, i.e. 62 mm of position error on the
  sliding surface (lambda2 = 32); friction parameters vary along the stroke and
  with temperature (thesis chapter V), so the controller's LuGre force is off
  by tens of newtons. The kinematic estimate is bias-free at rest. The LuGre
  model (eq. 5.5-5.7) still runs on the observer's velocity: it gives the
  bristle state z, the model friction, and z' for F_f' in f_hat.
- ``filtered_derivative``: the thesis' differentiated LVDT signal through
  ``1/(tau s + 1)`` (tau = 0.4 s in chapters V and VII), kept for comparison.

The estimator state is a small array (``FE_*`` slots) so the same
:func:`friction_estimator_step` runs in the simulator loop and in the
friction_estimator node.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..model.friction import lugre_force, lugre_z_step, stribeck_g
from ..model.parameters import (
    IDX_A1F, IDX_AREA1, IDX_AREA2, IDX_BUMP_H, IDX_FDIR, IDX_FPOS, IDX_G, IDX_M, IDX_S0, IDX_S1, IDX_VS,
)
from ..model.plant import coulomb_level, friction_scale, viscous_coefficient

FE_X, FE_V, FE_Z, FE_F, FE_ZDOT, FE_XPREV, FE_INIT, FE_F_LUGRE, FE_A, FE_DRIVE = range(10)
N_FE = 10

# estimator configuration slots
EC_METHOD, EC_BANDWIDTH, EC_FILTER_TAU, EC_L1, EC_L2, EC_L3 = range(6)
N_EC = 6
METHOD_OBSERVER, METHOD_FILTERED_DERIVATIVE = 0.0, 1.0
VELOCITY_METHODS = {"observer": METHOD_OBSERVER, "filtered_derivative": METHOD_FILTERED_DERIVATIVE}


def observer_gains(dt: float, bandwidth: float) -> np.ndarray:
    """Gains (l_x, l_v, l_a) of the (x, v, a) observer, current-estimator form,
    placing the three poles of (I - L C) A at exp(-bandwidth dt) (Ackermann).

    Parameters
    ----------
    dt : float
        Sample interval [s].
    bandwidth : float
        Pole location as a continuous-time rate [rad/s].

    Returns
    -------
    numpy.ndarray
        (l_x [1], l_v [1/s], l_a [1/s^2]).
    """
    A = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    C = np.array([[1.0, 0.0, 0.0]])
    Ct = C @ A  # (I - L C) A = A - L (C A)
    O = np.vstack([Ct, Ct @ A, Ct @ A @ A])
    lam = math.exp(-bandwidth * dt)
    I = np.eye(3)
    phi = (A - lam * I) @ (A - lam * I) @ (A - lam * I)
    return (phi @ np.linalg.solve(O, np.array([0.0, 0.0, 1.0]))).ravel()


def estimator_config(method: str = "observer", observer_bandwidth: float = 100.0,
                     velocity_filter_time_constant: float = 0.4, mass: float = 0.5, dt: float = 1e-3) -> np.ndarray:
    """Estimator configuration array. ``observer_bandwidth`` [rad/s] places the
    observer poles; ``velocity_filter_time_constant`` [s] is the thesis' filter;
    ``mass`` [kg] and ``dt`` [s] fix the observer gains.

    Parameters
    ----------
    method : str, optional
        Velocity estimator, one of ``VELOCITY_METHODS``.
    observer_bandwidth : float, optional
        Observer triple pole [rad/s], > 0 and <= 1/dt.
    velocity_filter_time_constant : float, optional
        Time constant of the thesis' velocity filter [s].
    mass : float, optional
        Moving mass [kg].
    dt : float, optional
        Sample interval [s].

    Returns
    -------
    numpy.ndarray
        The configuration (``N_EC`` values) for :func:`friction_estimator_step`.

    Raises
    ------
    ValueError
        One line: unknown method, or a bandwidth or time constant out of range.
    """
    if method not in VELOCITY_METHODS:
        raise ValueError(f"velocity estimator '{method}' unknown; allowed: {', '.join(VELOCITY_METHODS)}")
    if not (observer_bandwidth > 0 and math.isfinite(observer_bandwidth)) or observer_bandwidth * dt > 1.0:
        raise ValueError(f"observer_bandwidth = {observer_bandwidth} must be > 0 and <= {1.0 / dt:g} rad/s (1/dt)")
    if not (velocity_filter_time_constant > 0 and math.isfinite(velocity_filter_time_constant)):
        raise ValueError(f"velocity_filter_time_constant = {velocity_filter_time_constant} must be > 0 s")
    c = np.zeros(N_EC)
    c[EC_METHOD] = VELOCITY_METHODS[method]
    c[EC_BANDWIDTH] = observer_bandwidth
    c[EC_FILTER_TAU] = velocity_filter_time_constant
    c[EC_L1:EC_L3 + 1] = observer_gains(dt, observer_bandwidth)
    return c


@njit(cache=True)
def drive_force(p1, p2, P):
    """Measured driving force p1 A1 - p2 A2 - m g [N] (eq. 3.30 without friction and inertia).

    Parameters
    ----------
    p1, p2 : float
        Chamber pressures [Pa].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).

    Returns
    -------
    float
        Driving force [N].
    """
    return p1 * P[IDX_AREA1] - p2 * P[IDX_AREA2] - P[IDX_M] * P[IDX_G]


@njit(cache=True, error_model="numpy")
def friction_estimator_step(est, x_meas, p1, p2, dt, P, cfg):
    """One sample of the friction estimator (in place on ``est``).

    Observer: predict (x, v, a) kinematically, correct with the LVDT
    innovation; friction from eq. 3.30 and the measured pressures. Then the LuGre bristle state z over dt
    (exact exponential update of eq. 5.5) and the LuGre force (eq. 5.7) on the
    estimated velocity, its g with the model's friction forms and pressure-dependent Coulomb level
    (alpha0 + c (p1 + p2) on the sample's pressures). ``est[FE_F]`` is the friction the controller uses.

    Parameters
    ----------
    est : numpy.ndarray
        Estimator state (``N_FE`` slots: x [m], v [m/s], z [m], z' [m/s], forces [N], ...), updated in place.
    x_meas : float
        Measured piston position [m].
    p1, p2 : float
        Chamber pressures [Pa].
    dt : float
        Sample interval [s].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).
    cfg : numpy.ndarray
        Configuration from :func:`estimator_config`.
    """
    drive = drive_force(p1, p2, P)
    if est[FE_INIT] == 0.0:
        est[FE_X] = x_meas
        est[FE_XPREV] = x_meas
        est[FE_V] = 0.0
        est[FE_Z] = 0.0
        est[FE_F] = drive  # at rest the friction balances the driving force
        est[FE_A] = 0.0
        est[FE_ZDOT] = 0.0
        est[FE_F_LUGRE] = 0.0
        est[FE_INIT] = 1.0
        est[FE_DRIVE] = drive
        return
    m = P[IDX_M]
    if cfg[EC_METHOD] == 0.0:
        # the acceleration state is carried as the friction it implies (F = drive - m a): the published
        # estimate (F) and the sample's pressures then give it back bit for bit (the controller's catch-up)
        a = (est[FE_DRIVE] - est[FE_F]) / m
        x_pred = est[FE_X] + dt * est[FE_V] + 0.5 * dt * dt * a
        v_pred = est[FE_V] + dt * a
        r = x_meas - x_pred
        est[FE_X] = x_pred + cfg[EC_L1] * r
        est[FE_V] = v_pred + cfg[EC_L2] * r
        est[FE_A] = a + cfg[EC_L3] * r
        est[FE_F] = drive - m * est[FE_A]
    else:
        v_raw = (x_meas - est[FE_XPREV]) / dt
        k = dt / (cfg[EC_FILTER_TAU] + dt)
        est[FE_V] += k * (v_raw - est[FE_V])
        est[FE_X] = x_meas
    est[FE_XPREV] = x_meas
    est[FE_DRIVE] = drive
    v = est[FE_V]
    sc = 1.0
    if P[IDX_FPOS] != 0.0 or P[IDX_BUMP_H] != 0.0 or P[IDX_FDIR] != 1.0:
        # the model's friction forms (position gradient, bump, direction; not the run-time drift: the
        # estimator has no run time), as the plant model has them
        sc, _ = friction_scale(est[FE_X], v, 0.0, P)
    a0, _ = coulomb_level(p1, p2, P)  # pressure-dependent seal friction on the sample's pressures
    g = stribeck_g(v, a0 * sc, P[IDX_A1F] * sc, P[IDX_VS])
    est[FE_Z] = lugre_z_step(est[FE_Z], v, dt, P[IDX_S0], g)
    f, zd = lugre_force(est[FE_Z], v, P[IDX_S0], P[IDX_S1], viscous_coefficient(v, P, 0.0), g)
    est[FE_F_LUGRE] = f
    est[FE_ZDOT] = zd
    if cfg[EC_METHOD] != 0.0:
        est[FE_F] = f  # the thesis' way: friction from the LuGre model alone
