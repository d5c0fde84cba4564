"""What the controller undoes on every sample before the estimator and the law (numba).

A controller whose model knows part of the sensor chain and of the rig's structure corrects each
sample with it, so that the estimator and the law see estimates of the true piston position and
chamber pressures:

- sensor artefacts (:class:`~hydraulic_ros.model.sensors.SensorArtefacts`, the controller's
  knowledge of them): pressure offset and gain, the LVDT's static nonlinearity (exact inverse);
  not the LVDT lag (no predictor);
- hoses (``line_resistance`` R of the controller's model): the pressure sensors sit at the valve
  ports, so each chamber pressure is the port pressure less the hose's drop at the flow the valve
  passes, ``p1 = p1_port - R q1``, ``p2 = p2_port + R q2`` (q2 out of chamber 2), with ``q`` from
  the model's valve flows at the port pressures and the spool taken at the last command (the law's
  own valve model, x_v = u). The chamber estimates feed the estimator and the law's acceleration;
  the port pressures stay what the valve model of the law sees. The hose's oil volume (its filling
  flow, a lag of R V_line/beta between valve and chamber) is not compensated.

Neutral artefacts and R = 0 pass a sample through bit for bit. :func:`control_step` is the one
sample of estimator and law that the simulator's runner, the Radau reference and the nodes'
cores share.
"""
from __future__ import annotations

from numba import njit

from ..model.parameters import IDX_LINE_R, IDX_UMAX
from ..model.plant import valve_flows
from ..model.sensors import SA_GAIN_P1, SA_GAIN_P2, SA_OFF_P1, SA_OFF_P2, SA_XQ, unsense
from .estimators import FE_F, FE_V, FE_ZDOT, friction_estimator_step
from .sliding_mode import CO_U, control_law


@njit(cache=True, error_model="numpy")
def chamber_pressures_from_ports(pp1, pp2, x_v, P):
    """Chamber pressures [Pa] behind the hoses of the model ``P`` from the port pressures ``pp1``,
    ``pp2`` [Pa] and the spool ``x_v`` [V]: (pp1 - R q1, pp2 + R q2) with the valve flows at the
    ports; the port pressures themselves when R = 0.

    Parameters
    ----------
    pp1, pp2 : float
        Port pressures [Pa].
    x_v : float
        Spool position [V].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).

    Returns
    -------
    tuple of float
        (p1, p2) chamber pressures [Pa].
    """
    r = P[IDX_LINE_R]
    if r <= 0.0:
        return pp1, pp2
    umax = P[IDX_UMAX]
    q1, q2, _, _, _, _ = valve_flows(min(max(x_v, -umax), umax), pp1, pp2, P, 0.0)
    return pp1 - r * q1, pp2 + r * q2


@njit(cache=True, error_model="numpy")
def correct_sample(x_meas, p1_meas, p2_meas, u_prev, P, sa, out):
    """``out`` = (x_p, p1, p2, p1_valve, p2_valve) estimated from a measured sample: the known sensor
    artefacts ``sa`` undone (:func:`~hydraulic_ros.model.sensors.unsense`) give the position and the
    pressures the valve sees (``*_valve``), the hoses' drop (:func:`chamber_pressures_from_ports`,
    spool at the last command ``u_prev`` [V]) the chamber pressures.

    Parameters
    ----------
    x_meas : float
        Measured piston position [m].
    p1_meas, p2_meas : float
        Measured pressures [Pa].
    u_prev : float
        Last command [V].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).
    sa : numpy.ndarray
        Known sensor artefacts (``SensorArtefacts.to_array()``).
    out : numpy.ndarray
        Output, 5 entries: x_p [m], p1, p2, p1_valve, p2_valve [Pa].
    """
    unsense(x_meas, p1_meas, p2_meas, sa, out)
    out[3], out[4] = out[1], out[2]
    out[1], out[2] = chamber_pressures_from_ports(out[3], out[4], u_prev, P)


@njit(cache=True, error_model="numpy")
def corrects_samples(P, sa):
    """True when :func:`correct_sample` changes a sample for the model ``P`` and the known sensor
    artefacts ``sa`` (hoses in the model, or artefacts other than neutral).

    Parameters
    ----------
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).
    sa : numpy.ndarray
        Known sensor artefacts (``SensorArtefacts.to_array()``).

    Returns
    -------
    bool
        Whether samples need correcting.
    """
    if P[IDX_LINE_R] > 0.0 or sa[SA_XQ] != 0.0:
        return True
    return sa[SA_OFF_P1] != 0.0 or sa[SA_OFF_P2] != 0.0 or sa[SA_GAIN_P1] != 1.0 or sa[SA_GAIN_P2] != 1.0


@njit(cache=True, error_model="numpy", inline="always")
def control_step(cfg, P, est_cfg, sa, correct, est, x_meas, p1_meas, p2_meas, u_prev, dt, xd, xd1, xd2, xd3, corr,
                 out):
    """One control sample: :func:`correct_sample` into ``corr`` (5 entries; when ``correct``, from
    :func:`corrects_samples`; else the sample as measured), the friction estimator (in place on
    ``est``), the law (into ``out``). Returns the command [V].

    Parameters
    ----------
    cfg : numpy.ndarray
        Controller configuration (``SlidingModeGains``/``ProportionalGains`` ``.to_array()``).
    P : numpy.ndarray
        Parameter array of the controller's model (SI units).
    est_cfg : numpy.ndarray
        Estimator configuration (:func:`~.estimators.estimator_config`).
    sa : numpy.ndarray
        Known sensor artefacts (``SensorArtefacts.to_array()``).
    correct : bool
        Correct the sample (:func:`corrects_samples`).
    est : numpy.ndarray
        Estimator state, updated in place.
    x_meas : float
        Measured piston position [m].
    p1_meas, p2_meas : float
        Measured pressures [Pa].
    u_prev : float
        Last command [V].
    dt : float
        Sample interval [s].
    xd, xd1, xd2, xd3 : float
        Desired position [m] and its derivatives [m/s, m/s^2, m/s^3].
    corr : numpy.ndarray
        Output of :func:`correct_sample` (5 entries).
    out : numpy.ndarray
        Output of the law (``N_CO`` entries).

    Returns
    -------
    float
        The command [V].
    """
    pv1, pv2 = p1_meas, p2_meas
    if correct:
        correct_sample(x_meas, p1_meas, p2_meas, u_prev, P, sa, corr)
        x_meas, p1_meas, p2_meas, pv1, pv2 = corr[0], corr[1], corr[2], corr[3], corr[4]
    friction_estimator_step(est, x_meas, p1_meas, p2_meas, dt, P, est_cfg)
    control_law(cfg, P, x_meas, est[FE_V], p1_meas, p2_meas, pv1, pv2, est[FE_F], est[FE_ZDOT], xd, xd1, xd2, xd3,
                out)
    return out[CO_U]
