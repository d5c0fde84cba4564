"""Step-by-step wrappers of the estimator and control law for the ROS nodes.

The nodes call these; they call the same numba functions as the simulator
loop (:mod:`hydraulic_ros.sim.closed_loop`), so a node and the in-process
simulation compute the same command from the same samples.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .estimators import (
    FE_DRIVE, FE_F, FE_F_LUGRE, FE_INIT, FE_V, FE_X, FE_XPREV, FE_Z, FE_ZDOT, N_FE, drive_force, estimator_config,
    friction_estimator_step,
)
from .proportional import ProportionalGains
from .sample_correction import correct_sample
from .sliding_mode import (
    CO_B, CO_E, CO_F_HAT, CO_S, CO_U, CO_U_LIN, CO_U_ROB, N_CO, SlidingModeGains, control_law,
)


@dataclass
class FrictionEstimate:
    """Output of the friction estimator for one sample (SI units)."""

    position: float  # x_hat [m]
    velocity: float  # v_hat [m/s]
    bristle: float  # z [m]
    bristle_rate: float  # z' [m/s]
    friction: float  # F_f used by the controller [N]
    friction_lugre: float  # LuGre model force [N]


@dataclass
class ControlOutput:
    """Output of the control law for one sample (SI units).

    Attributes
    ----------
    u : float
        Valve command after saturation [V].
    u_linear : float
        Equivalent-control (model) part of the command [V].
    u_robust : float
        Switching (robust) part of the command [V].
    s : float
        Sliding variable [m/s^2].
    f_hat : float
        Model drift term of the third-order error dynamics [m/s^3].
    b : float
        Input gain of the third-order dynamics [m/s^3/V].
    tracking_error : float
        ``x_d - x_p`` [m].
    """

    u: float  # command [V], saturated
    u_linear: float  # [V]
    u_robust: float  # [V]
    s: float  # sliding variable [m/s^2]
    f_hat: float  # [m/s^3]
    b: float  # [m/s^3/V]
    tracking_error: float  # x_d - x_p [m]


class FrictionEstimatorCore:
    """LuGre friction estimator on measured position and pressures (eq. 5.5-5.7)."""

    def __init__(self, params, dt: float = 1e-3, method: str = "observer", observer_bandwidth: float = 100.0,
                 velocity_filter_time_constant: float = 0.4):
        self.dt = float(dt)
        self.P = params.to_array()
        self.cfg = estimator_config(method, observer_bandwidth, velocity_filter_time_constant, params["mass"], self.dt)
        self.state = np.zeros(N_FE)

    def set_parameters(self, params) -> None:
        """New plant model (``PlantParameters``) from the next :meth:`update` on; the state is kept."""
        self.P = params.to_array()

    def set_config(self, cfg) -> None:
        """New estimator configuration (:func:`~.estimators.estimator_config`) from the next update on."""
        self.cfg = np.asarray(cfg, dtype=float)

    def reset(self) -> None:
        """Zero the estimator state (position [m], velocity [m/s], bristle [m], forces [N]); the next update re-initialises."""
        self.state[:] = 0.0

    def restore(self, estimate: FrictionEstimate, x_p: float, p1: float, p2: float) -> None:
        """Set the state to that of a published ``estimate`` of the sample (x_p, p1, p2) it
        answered, so that :meth:`update` continues exactly as the publishing estimator would
        (bit for bit: test_control_smc)."""
        st = self.state
        st[:] = 0.0
        st[FE_X], st[FE_V], st[FE_Z], st[FE_ZDOT] = estimate.position, estimate.velocity, estimate.bristle, estimate.bristle_rate
        st[FE_F], st[FE_F_LUGRE], st[FE_XPREV], st[FE_INIT] = estimate.friction, estimate.friction_lugre, x_p, 1.0
        # the step takes the acceleration from FE_F and FE_DRIVE (the estimator's own numba arithmetic)
        st[FE_DRIVE] = drive_force(float(p1), float(p2), self.P)

    def update(self, x_p: float, p1: float, p2: float) -> FrictionEstimate:
        """Advance the estimator by one sample.

        Parameters
        ----------
        x_p : float
            Measured piston position [m].
        p1, p2 : float
            Measured chamber pressures [Pa].

        Returns
        -------
        FrictionEstimate
            Position [m], velocity [m/s], bristle state [m] and rate [m/s], friction forces [N].
        """
        friction_estimator_step(self.state, float(x_p), float(p1), float(p2), self.dt, self.P, self.cfg)
        s = self.state
        return FrictionEstimate(s[FE_X], s[FE_V], s[FE_Z], s[FE_ZDOT], s[FE_F], s[FE_F_LUGRE])


def warm_up(params, gains, dt: float = 1e-3, estimator_config_=None) -> None:
    """Run the estimator step and the law once on throwaway objects (the piston at rest), so that the
    numba kernels are loaded before a node answers its first sample (a first call can take longer than
    the lockstep's re-send timeout on a busy machine). No state of any caller is touched.

    Parameters
    ----------
    params : PlantParameters
        Plant model.
    gains : SlidingModeGains or ProportionalGains
        Controller gains.
    dt : float, optional
        Sample interval [s].
    estimator_config_ : numpy.ndarray, optional
        Estimator configuration (:func:`~.estimators.estimator_config`; None: its defaults).
    """
    est = FrictionEstimatorCore(params, dt)
    if estimator_config_ is not None:
        est.set_config(estimator_config_)
    p1, p2 = params.rest_pressures()
    x = 0.5 * params["stroke"]
    e = est.update(x, p1, p2)
    if gains is not None:
        ControllerCore(params, gains).compute(x, p1, p2, e, (x, 0.0, 0.0, 0.0))


class ControllerCore:
    """Chapter 6 sliding-mode law (or the proportional baseline) for one sample, and the sample
    correction before it (:meth:`correct_sample`)."""

    def __init__(self, params, gains, artefacts=None):
        from ..model.sensors import SensorArtefacts

        self.P = params.to_array()
        self.set_gains(gains)
        self._out = np.zeros(N_CO)
        self._corr = np.zeros(5)
        self._neutral_artefacts = SensorArtefacts()
        self.set_sensor_artefacts(artefacts)
        self.u_last = 0.0  # the last command [V] (the spool estimate of the hose correction)

    def set_sensor_artefacts(self, artefacts) -> None:
        """The sensor artefacts (:class:`~hydraulic_ros.model.sensors.SensorArtefacts`; None:
        neutral) that :meth:`correct_sample` undoes from the next sample on."""
        self.sa = (artefacts or self._neutral_artefacts).to_array()

    def correct_sample(self, x_p: float, p1: float, p2: float) -> tuple[float, float, float, float, float]:
        """Estimates of the true (x_p [m], p1, p2 [Pa]) of a measured sample and the pressures the
        valve sees (p1_valve, p2_valve [Pa], for :meth:`compute`): the known sensor artefacts undone
        and, with hoses in the model, the chamber pressures from the port ones at the last command
        (:func:`~.sample_correction.correct_sample`; neutral: the sample itself, the pressures twice)."""
        c = self._corr
        correct_sample(float(x_p), float(p1), float(p2), self.u_last, self.P, self.sa, c)
        return float(c[0]), float(c[1]), float(c[2]), float(c[3]), float(c[4])

    def set_gains(self, gains) -> None:
        """New gains from the next sample on.

        Parameters
        ----------
        gains : SlidingModeGains or ProportionalGains or array_like
            Gains (validated by their ``to_array``), or a ready configuration array of ``N_CC`` values.

        Raises
        ------
        GainError
            If the gains are invalid.
        """
        if isinstance(gains, (SlidingModeGains, ProportionalGains)):
            self.cfg = gains.to_array()  # validates
        else:
            self.cfg = np.asarray(gains, dtype=float)
        self.gains = gains

    def set_parameters(self, params) -> None:
        """New plant model from the next :meth:`compute` on."""
        self.P = params.to_array()

    def compute(self, x_p: float, p1: float, p2: float, estimate: FrictionEstimate,
                reference, valve_pressures=None) -> ControlOutput:
        """``reference``: (x_d, x_d', x_d'', x_d''') or a reference array evaluated at t via ``at``;
        ``valve_pressures``: (p1, p2) the valve sees [Pa] (default the chamber pressures ``p1``, ``p2``;
        behind hoses the port pressures of :meth:`correct_sample`)."""
        xd, xd1, xd2, xd3 = reference
        pv1, pv2 = (p1, p2) if valve_pressures is None else valve_pressures
        o = self._out
        control_law(self.cfg, self.P, float(x_p), float(estimate.velocity), float(p1), float(p2), float(pv1), float(pv2),
                    float(estimate.friction), float(estimate.bristle_rate), float(xd), float(xd1), float(xd2),
                    float(xd3), o)
        self.u_last = float(o[CO_U]) if np.isfinite(o[CO_U]) else 0.0  # what the node sends
        return ControlOutput(o[CO_U], o[CO_U_LIN], o[CO_U_ROB], o[CO_S], o[CO_F_HAT], o[CO_B], o[CO_E])

