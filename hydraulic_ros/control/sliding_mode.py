"""Third-order sliding-mode position controller, thesis chapter 6 (numba).

With the valve taken as instantaneous (x_v = u) the piston obeys
``x_p''' = f + b u`` (eq. 6.11-6.13). With ``e = x_d - x_p``:

    s = e'' + lambda1 e' + lambda2 e                                  (eq. 6.17)
    u = (-f_hat + x_d''' + lambda1 e'' + lambda2 e' + K sw(s)) / b     (eq. 6.22, 6.24/6.35; errata)
    K = F + eta                                                        (eq. 6.31)

``sw`` is ``sgn(s)`` (switching law, eq. 6.24) or ``sat(s/eps)`` (boundary
layer, eq. 6.35). The acceleration in e'' comes from the measured pressures
and the friction estimate, ``(p1 A1 - p2 A2 - m g - F_f)/m`` (eq. 3.30);

    f_hat = -(beta v (A1^2/V1 + A2^2/V2) + F_f')/m                     (eq. 6.13)
    b     = beta Cv (A1 r1/V1 + A2 r2/V2)/m                            (eq. 6.11)

with ``r1, r2`` the square roots of the branch selected by the sign of the
opening (corrected eq. 6.8/6.9: x_v >= 0 -> sqrt(Ps - p1), sqrt(p2 - Pt);
x_v < 0 -> sqrt(p1 - Pt), sqrt(Ps - p2)). ``b > 0`` in both branches, so the
sign of the numerator selects the branch. ``F_f' ~ sigma0 z' + alpha2 x_p''``
(the sigma1 z'' term is left to the robust part).

Model compensation (issue 13). The law reads the controller's *model*
parameter array ``P``; every extension slot of it that is not neutral is
compensated, so a parameter file written by ``hydraulic-diagnose
--write-params`` switches the matching term on (neutral = off, and the law is
then exactly the thesis one):

- payload: ``mass`` (it is ``m`` everywhere above);
- load spring ``k``: ``m x_p''' = ... - k x_p'`` adds ``-k v/m`` to ``f_hat``;
- leakage (laminar ``c_l``, turbulent ``c_t``): ``q_l = c_l (p1 - p2) + c_t r(p1 - p2)``
  leaves chamber 1 and enters chamber 2, adding ``-beta q_l (A1/V1 + A2/V2)/m`` to ``f_hat``;
- flow asymmetry: the negative-opening branch of ``b`` carries ``Cv * asymmetry_ratio``;
- friction forms (direction ratio, position gradient, bump): in the estimator's LuGre
  ``g`` and in ``alpha2`` (:func:`~hydraulic_ros.control.estimators.friction_estimator_step`);
- valve deadband ``w``: the command is pre-distorted, ``u + w sat(u/delta)`` with
  ``delta = DEADBAND_SMOOTHING * w`` (a smooth inverse: a pure ``w sgn(u)`` chatters
  by 2w about u = 0);
- valve null bias ``u0``: ``u + u0`` (the spool's hydraulic null sits at ``u0``);
  both before the saturation;
- valve underlap ``w`` (all four edges open by ``w`` at null): the valve term
  ``beta/m (A1 q1/V1 + A2 q2/V2)`` is piecewise linear in the opening, ``b_up (x + w)`` above ``w``,
  ``b_lo (x - w)`` below ``-w`` and ``(b_up + b_lo) x + w (b_up - b_lo)`` between (both edges
  pass: the null flow and the steeper gain), with ``b_up``, ``b_lo`` the two branches' ``b``; the
  law solves it for the piece the demand falls on, its slope as ``b`` and its offset in ``f_hat``
  (:func:`underlap_valve_term`);
- pressure-dependent Coulomb friction: in the estimator's LuGre ``g``; the LVDT nonlinearity:
  undone on the samples before the estimator and the law; hoses (the pressure sensors at the
  valve ports): the chamber pressures estimated from the port ones for the estimator, the
  acceleration and the leak, while ``b`` keeps the port pressures the valve sees
  (:mod:`~hydraulic_ros.control.sample_correction`).

Not here: pressure-sensor offset and gain are undone on the measurements before
the estimator and the law (smc_controller, with :class:`~hydraulic_ros.model.sensors.SensorArtefacts`);
a valve transport delay is not compensated (docs/guide/diagnosis.md, "What the controller compensates").
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..model.parameters import (
    IDX_AREA1, IDX_AREA2, IDX_ASYM, IDX_BETA, IDX_CV, IDX_DEADBAND, IDX_DP0, IDX_G, IDX_KSPRING, IDX_L, IDX_M,
    IDX_NULLBIAS, IDX_PS, IDX_PT, IDX_S0, IDX_UMAX, IDX_UNDERLAP, IDX_VD1, IDX_VD2,
)
from ..model.plant import leak_flow, orifice_root, viscous_coefficient
from ..exceptions import GainError  # noqa: F401 - re-exported

# controller configuration slots
CC_KIND, CC_LAW, CC_LAMBDA1, CC_LAMBDA2, CC_ETA, CC_F_BOUND, CC_EPS, CC_KP = range(8)
N_CC = 8
KIND_SMC, KIND_PROPORTIONAL = 0.0, 1.0
LAW_SAT, LAW_SGN = 0.0, 1.0
SWITCHING_LAWS = {"sat": LAW_SAT, "sgn": LAW_SGN}

# outputs of one control step
CO_U, CO_U_LIN, CO_U_ROB, CO_S, CO_F_HAT, CO_B, CO_E = range(7)
N_CO = 7
DEADBAND_SMOOTHING = 0.2  # width of the deadband inverse's linear part, in deadband widths


@dataclass(frozen=True)
class SlidingModeGains:
    """Gains of the chapter 6 law; the defaults are the project's at 1 kHz (one home: the nodes and
    the demo take them from here).

    Attributes
    ----------
    lambda1 : float
        Sliding-surface gain of ``e'`` [1/s] (thesis 8).
    lambda2 : float
        Sliding-surface gain of ``e`` [1/s^2] (thesis 32).
    eta : float
        Reaching gain [m/s^3] (thesis 1e4 for the step, 5e4 for the sine; eq. 6.31).
    eps : float
        Boundary-layer thickness of ``sat(s/eps)`` [m/s^2]. The thesis' 0.1 needs ``K/eps Ts < 2``,
        i.e. ``Ts < 20 us`` at eta 1e4; at 1 kHz the project's default is ten times it, 1.0
        (docs/design/plant_model.md, "the boundary layer at 1 kHz").
    switching_law : str
        ``sat`` (boundary layer, eq. 6.35) or ``sgn`` (eq. 6.24).
    uncertainty_bound : float
        F of eq. 6.31 [m/s^3].
    """

    lambda1: float = 8.0
    lambda2: float = 32.0
    eta: float = 1.0e4
    eps: float = 1.0
    switching_law: str = "sat"
    uncertainty_bound: float = 0.0

    def validate(self) -> "SlidingModeGains":
        """Check the gains and return them.

        Returns
        -------
        SlidingModeGains
            ``self``, unchanged.

        Raises
        ------
        GainError
            If a gain is not finite, ``lambda1`` [1/s] or ``lambda2`` [1/s^2] is not > 0 (unstable sliding
            surface), ``eps`` [m/s^2] or ``eta`` [m/s^3] is not > 0, or ``uncertainty_bound`` [m/s^3] is < 0.
        """
        for name in ("lambda1", "lambda2", "eta", "eps", "uncertainty_bound"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise GainError(f"gain '{name}' = {v!r} must be a finite number")
        if self.lambda1 <= 0 or self.lambda2 <= 0:
            # s = e'' + l1 e' + l2 e: e -> 0 on s = 0 only if both are > 0 (Hurwitz)
            raise GainError(f"lambda1 = {self.lambda1:g}, lambda2 = {self.lambda2:g} make the sliding surface unstable; "
                            "allowed: lambda1 > 0 and lambda2 > 0")
        if self.eps <= 0:
            raise GainError(f"gain 'eps' = {self.eps:g} must be > 0 (boundary-layer thickness, m/s^2)")
        if self.eta <= 0:
            raise GainError(f"gain 'eta' = {self.eta:g} must be > 0 m/s^3")
        if self.uncertainty_bound < 0:
            raise GainError(f"gain 'uncertainty_bound' = {self.uncertainty_bound:g} must be >= 0 m/s^3")
        if self.switching_law not in SWITCHING_LAWS:
            raise GainError(f"switching_law '{self.switching_law}' unknown; allowed: sgn, sat")
        return self

    def replace(self, **changes) -> "SlidingModeGains":
        """A validated copy with ``changes`` applied."""
        return dataclasses.replace(self, **changes).validate()

    def to_array(self) -> np.ndarray:
        """Validated gains as the controller configuration array of the numba law.

        Returns
        -------
        numpy.ndarray
            ``N_CC`` values: kind, switching law, ``lambda1`` [1/s], ``lambda2`` [1/s^2], ``eta`` [m/s^3],
            ``uncertainty_bound`` [m/s^3], ``eps`` [m/s^2].

        Raises
        ------
        GainError
            If :meth:`validate` refuses the gains.
        """
        self.validate()
        c = np.zeros(N_CC)
        c[CC_KIND] = KIND_SMC
        c[CC_LAW] = SWITCHING_LAWS[self.switching_law]
        c[CC_LAMBDA1] = self.lambda1
        c[CC_LAMBDA2] = self.lambda2
        c[CC_ETA] = self.eta
        c[CC_F_BOUND] = self.uncertainty_bound
        c[CC_EPS] = self.eps
        return c


@njit(cache=True, error_model="numpy")
def valve_precompensation(u, P):
    """The command [V] that opens a valve with the model's deadband (smooth inverse,
    :data:`DEADBAND_SMOOTHING`) and null bias by ``u`` [V]; ``u`` itself when both are 0.

    Parameters
    ----------
    u : float
        Wanted effective opening [V].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).

    Returns
    -------
    float
        Command [V].
    """
    w = P[IDX_DEADBAND]
    if w > 0.0:
        u = u + w * min(max(u / (DEADBAND_SMOOTHING * w), -1.0), 1.0)
    return u + P[IDX_NULLBIAS]


@njit(cache=True, error_model="numpy")
def underlap_valve_term(demand, b_up, b_lo, w):
    """The piece of the underlapped valve term G(x) (piecewise linear in the opening x [V]: module
    docstring) on which G(x) = ``demand`` [m/s^3] is solved: (slope b [m/s^3/V], offset [m/s^3]) with
    x = (demand - offset)/b. ``b_up``, ``b_lo``: the positive and negative branches' b; ``w`` the
    underlap [V].

    Parameters
    ----------
    demand : float
        Wanted value of G(x) [m/s^3].
    b_up, b_lo : float
        Input gains of the positive and negative branches [m/s^3/V].
    w : float
        Underlap [V].

    Returns
    -------
    tuple of float
        (b [m/s^3/V], offset [m/s^3]).
    """
    if demand >= 2.0 * w * b_up:
        return b_up, w * b_up
    if demand <= -2.0 * w * b_lo:
        return b_lo, -w * b_lo
    return b_up + b_lo, w * (b_up - b_lo)


@njit(cache=True, error_model="numpy")
def smc_law(cfg, P, x_p, v_hat, p1, p2, pv1, pv2, f_fric, zdot_hat, xd, xd1, xd2, xd3, out):
    """Chapter 6 sliding-mode law; writes u, u_linear, u_robust, s, f_hat, b, e into ``out``. ``p1``,
    ``p2``: the chamber pressures [Pa] (acceleration, leak); ``pv1``, ``pv2``: those the valve sees
    (its flows in ``b``: the port pressures behind hoses, else the same).

    Parameters
    ----------
    cfg : numpy.ndarray
        Gains (``SlidingModeGains.to_array()``).
    P : numpy.ndarray
        Parameter array of the controller's model (SI units).
    x_p : float
        Piston position [m].
    v_hat : float
        Estimated piston velocity [m/s].
    p1, p2 : float
        Chamber pressures [Pa].
    pv1, pv2 : float
        Pressures the valve sees [Pa].
    f_fric : float
        Estimated friction force [N].
    zdot_hat : float
        Estimated bristle rate [m/s].
    xd, xd1, xd2, xd3 : float
        Desired position [m] and its derivatives [m/s, m/s^2, m/s^3].
    out : numpy.ndarray
        Output (``N_CO`` entries): u, u_linear, u_robust [V], s [m/s^2], f_hat [m/s^3], b [m/s^3/V], e [m].
    """
    m = P[IDX_M]
    a1 = P[IDX_AREA1]
    a2 = P[IDX_AREA2]
    beta = P[IDX_BETA]
    acc = (p1 * a1 - p2 * a2 - m * P[IDX_G] - f_fric) / m
    e = xd - x_p
    e1 = xd1 - v_hat
    e2 = xd2 - acc
    lam1 = cfg[CC_LAMBDA1]
    lam2 = cfg[CC_LAMBDA2]
    s = e2 + lam1 * e1 + lam2 * e
    v1 = max(P[IDX_VD1] + a1 * x_p, 1e-3 * P[IDX_VD1])
    v2 = max(P[IDX_VD2] + a2 * (P[IDX_L] - x_p), 1e-3 * P[IDX_VD2])
    fdot = P[IDX_S0] * zdot_hat + viscous_coefficient(v_hat, P, 0.0) * acc
    q_leak, _ = leak_flow(p1, p2, P, 0.0)
    f_hat = -(beta * v_hat * (a1 * a1 / v1 + a2 * a2 / v2) + fdot + P[IDX_KSPRING] * v_hat
              + beta * q_leak * (a1 / v1 + a2 / v2)) / m
    if cfg[CC_LAW] == LAW_SGN:
        sw = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
    else:
        r = s / cfg[CC_EPS]
        sw = min(max(r, -1.0), 1.0)
    k = cfg[CC_F_BOUND] + cfg[CC_ETA]
    n_lin = -f_hat + xd3 + lam1 * e2 + lam2 * e1
    n_rob = k * sw
    dP0 = P[IDX_DP0]
    ps = P[IDX_PS]
    pt = P[IDX_PT]
    w = P[IDX_UNDERLAP]
    if w > 0.0:  # both branches' b, and the piece of the underlapped valve the demand falls on
        b_up = beta * P[IDX_CV] * (a1 * max(orifice_root(ps - pv1, dP0), 1.0) / v1
                                   + a2 * max(orifice_root(pv2 - pt, dP0), 1.0) / v2) / m
        b_lo = beta * P[IDX_CV] * P[IDX_ASYM] * (a1 * max(orifice_root(pv1 - pt, dP0), 1.0) / v1
                                                 + a2 * max(orifice_root(ps - pv2, dP0), 1.0) / v2) / m
        b, offset = underlap_valve_term(n_lin + n_rob, b_up, b_lo, w)
        f_hat += offset
        n_lin -= offset
    else:
        if n_lin + n_rob >= 0.0:
            r1 = orifice_root(ps - pv1, dP0)
            r2 = orifice_root(pv2 - pt, dP0)
        else:
            r1 = orifice_root(pv1 - pt, dP0)
            r2 = orifice_root(ps - pv2, dP0)
        cv = P[IDX_CV] if n_lin + n_rob >= 0.0 else P[IDX_CV] * P[IDX_ASYM]
        b = beta * cv * (a1 * max(r1, 1.0) / v1 + a2 * max(r2, 1.0) / v2) / m
    u_lin = n_lin / b
    u_rob = n_rob / b
    umax = P[IDX_UMAX]
    u = min(max(valve_precompensation(u_lin + u_rob, P), -umax), umax)
    out[CO_U] = u
    out[CO_U_LIN] = u_lin
    out[CO_U_ROB] = u_rob
    out[CO_S] = s
    out[CO_F_HAT] = f_hat
    out[CO_B] = b
    out[CO_E] = e


@njit(cache=True, error_model="numpy")
def proportional_law(cfg, P, x_p, xd, out):
    """Thesis' proportional baseline (section 5.4): u = Kp (x_d - x_p), saturated.

    Parameters
    ----------
    cfg : numpy.ndarray
        Gains (``ProportionalGains.to_array()``: Kp [V/m]).
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``; ``u_max`` [V]).
    x_p : float
        Piston position [m].
    xd : float
        Desired position [m].
    out : numpy.ndarray
        Output (``N_CO`` entries): u [V] and e [m] set, the SMC terms 0.
    """
    umax = P[IDX_UMAX]
    e = xd - x_p
    u = min(max(cfg[CC_KP] * e, -umax), umax)
    out[CO_U] = u
    out[CO_U_LIN] = u
    out[CO_U_ROB] = 0.0
    out[CO_S] = 0.0
    out[CO_F_HAT] = 0.0
    out[CO_B] = 0.0
    out[CO_E] = e


@njit(cache=True, error_model="numpy")
def control_law(cfg, P, x_p, v_hat, p1, p2, pv1, pv2, f_fric, zdot_hat, xd, xd1, xd2, xd3, out):
    """Dispatch on the controller kind (SMC or proportional); pressures as :func:`smc_law` takes them.

    Parameters
    ----------
    cfg : numpy.ndarray
        Controller configuration (kind in ``CC_KIND``).
    P : numpy.ndarray
        Parameter array of the controller's model (SI units).
    x_p, v_hat, p1, p2, pv1, pv2, f_fric, zdot_hat, xd, xd1, xd2, xd3 :
        As :func:`smc_law` (SI units).
    out : numpy.ndarray
        Output (``N_CO`` entries).
    """
    if cfg[CC_KIND] == KIND_PROPORTIONAL:
        proportional_law(cfg, P, x_p, xd, out)
    else:
        smc_law(cfg, P, x_p, v_hat, p1, p2, pv1, pv2, f_fric, zdot_hat, xd, xd1, xd2, xd3, out)
