"""Reference plant equations (docs/design/plant_model.md), compiled with numba.

State ``y = (x_v, x_v', x_p, v_p, p1, p2, z)`` (the reference plant), extended to 11 states
``(..., p1_port, p2_port, x_L, v_L)`` when a structural effect needs states of its own (a hose
between valve and chamber, a load on a compliant coupling; :func:`plant_layout`):

- valve, eq. 3.6: ``tau*tau_d x_v'' + (tau+tau_d) x_v' + x_v = sat(u, u_max)``
- orifice flows, eq. 3.17/3.18 corrected (design-page errata), regularised root
  ``r(d) = d/(d^2+dP0^2)^(1/4)``
- chambers, eq. 3.20-3.23: ``p1' = beta/V1 (q1 - A1 v_p)``, ``p2' = beta/V2 (A2 v_p - q2)``
- piston, eq. 3.30, LuGre friction eq. 5.5-5.7, end stops.

The extension parameters (laminar and turbulent leakage, deadband, null bias,
asymmetry, supply droop and ripple, entrained air, friction varying with
position (gradient, localised bump), direction and run time, load spring)
enter here too, and so do the rig structures the thesis leaves out (hoses with the pressure
sensors at the valve ports, pressure-dependent seal friction, a compliantly coupled load, an
underlapped spool, drift of beta, alpha2 and the leak over run time;
``docs/design/structural_effects.md``); at their neutral defaults the equations are exactly the
reference ones. :func:`plant_jacobian` is the analytic Jacobian used by the
Rosenbrock integrator, exact with every extension switched on (except on the
kinks: v = 0, ``|x_v - bias|`` = deadband width, the end stops).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .friction import stribeck_g
from .parameters import (
    IDX_A0, IDX_A1F, IDX_A2F, IDX_AIR, IDX_AREA1, IDX_AREA2, IDX_ASYM, IDX_BETA, IDX_BUMP_H, IDX_BUMP_W,
    IDX_BUMP_X, IDX_CSTOP, IDX_CV, IDX_DEADBAND, IDX_DP0, IDX_DROOP, IDX_FDIR, IDX_FDRIFT, IDX_FPOS, IDX_G,
    IDX_KSPRING, IDX_KSTOP, IDX_L, IDX_LEAK, IDX_LEAK_T, IDX_M, IDX_NULLBIAS, IDX_PS, IDX_PT, IDX_RIP_A,
    IDX_RIP_F, IDX_RIP_PH, IDX_S0, IDX_S1, IDX_TAU, IDX_TAUD, IDX_UMAX, IDX_VD1, IDX_VD2, IDX_VS, IDX_XSPRING,
    IDX_A2_DRIFT, IDX_BETA_DRIFT, IDX_FPRESS, IDX_LEAK_DRIFT, IDX_LINE_R, IDX_LINE_V, IDX_LOAD_F, IDX_LOAD_M,
    IDX_LOAD_Z, IDX_UNDERLAP,
)

XV, XVD, XP, VP, P1, P2, Z, PP1, PP2, XL, VL = range(11)
N_STATE = 7  # the reference plant
N_STATE_STRUCTURAL = 11  # with the hoses' port pressures and the compliant load's position and velocity
STATE_NAMES = ("x_v", "x_v_dot", "x_p", "v_p", "p1", "p2", "z", "p1_port", "p2_port", "x_L", "v_L")
P_ATM = 101325.0


@njit(cache=True, error_model="numpy")
def orifice_root(d, dP0):
    """``r(d) = d/(d^2+dP0^2)^(1/4) ~ sign(d) sqrt(|d|)`` (docs/design/plant_model.md).

    Parameters
    ----------
    d : float
        Pressure drop [Pa].
    dP0 : float
        Regularisation pressure [Pa].

    Returns
    -------
    float
        r(d) [sqrt(Pa)].
    """
    return d / np.sqrt(np.sqrt(d * d + dP0 * dP0))


@njit(cache=True, error_model="numpy")
def orifice_root_slope(d, dP0):
    """dr/dd = (d^2/2 + dP0^2) / (d^2 + dP0^2)^(5/4).

    Parameters
    ----------
    d : float
        Pressure drop [Pa].
    dP0 : float
        Regularisation pressure [Pa].

    Returns
    -------
    float
        dr/dd [1/sqrt(Pa)].
    """
    s = d * d + dP0 * dP0
    return (0.5 * d * d + dP0 * dP0) / (s * np.sqrt(np.sqrt(s)))


@njit(cache=True, error_model="numpy")
def effective_opening(xv, width):
    """Spool opening past the overlap (deadband extension): (x_e, dx_e/dx_v).

    Parameters
    ----------
    xv : float
        Spool position in command units [V] (less the null bias).
    width : float
        Overlap (deadband) width [V]; <= 0: none.

    Returns
    -------
    tuple of float
        (x_e [V], dx_e/dx_v [1]).
    """
    if width <= 0.0:
        return xv, 1.0
    if xv > width:
        return xv - width, 1.0
    if xv < -width:
        return xv + width, 1.0
    return 0.0, 0.0


@njit(cache=True, error_model="numpy")
def supply_pressure(t, P):
    """Supply pressure at run time ``t`` [s]: Ps + A sin(2 pi f t + phase) (pump ripple extension).

    Parameters
    ----------
    t : float
        Run time [s].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).

    Returns
    -------
    float
        Supply pressure [Pa].
    """
    ps = P[IDX_PS]
    if P[IDX_RIP_A] > 0.0:
        ps += P[IDX_RIP_A] * np.sin(2.0 * np.pi * P[IDX_RIP_F] * t + P[IDX_RIP_PH])
    return ps


@njit(cache=True, error_model="numpy")
def underlap_flows(xv, p1, p2, P, t=0.0):
    """Orifice flows of an underlapped spool (all four edges open by w = ``underlap_width`` at null),
    in :func:`valve_flows`' convention. With x = x_v - null bias the edge openings are
    ``PA = BT = max(x + w, 0)``, ``AT = PB = max(w - x, 0)``; the edges of negative openings (AT, PB)
    carry ``Cv * asymmetry_ratio``:

        q1 = Cv [PA r(Ps - p1) - a AT r(p1 - Pt)]     q2 = Cv [BT r(p2 - Pt) - a PB r(Ps - p2)]

    (q2 out of chamber 2). Supply droop sags Ps by droop times the flow drawn through PA and PB,
    evaluated at the undrooped supply as in :func:`valve_flows`; its cross-slopes dq1/dp2 and
    dq2/dp1 are not in the returned derivatives. At w = 0 this is :func:`valve_flows`' own law.

    Parameters
    ----------
    xv : float
        Spool position [V].
    p1, p2 : float
        Pressures at the valve ports [Pa].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).
    t : float, optional
        Run time [s] (supply ripple).

    Returns
    -------
    tuple of float
        (q1, q2 [m^3/s], dq1/dx_v, dq2/dx_v [m^3/(s V)], dq1/dp1, dq2/dp2 [m^3/(s Pa)]).
    """
    w = P[IDX_UNDERLAP]
    cv = P[IDX_CV]
    cvn = cv * P[IDX_ASYM]
    dP0 = P[IDX_DP0]
    ps0 = supply_pressure(t, P)
    pt = P[IDX_PT]
    droop = P[IDX_DROOP]
    x = xv - P[IDX_NULLBIAS]
    pa = max(x + w, 0.0)
    at = max(w - x, 0.0)
    dpa = 1.0 if x + w > 0.0 else 0.0
    dat = -1.0 if w - x > 0.0 else 0.0
    ps, dps_dx, dps_dp1, dps_dp2 = ps0, 0.0, 0.0, 0.0
    if droop > 0.0:  # ps = ps0 - droop * (flow drawn through PA and PB)
        ra = orifice_root(ps0 - p1, dP0)
        rb = orifice_root(ps0 - p2, dP0)
        ps = ps0 - droop * (cv * pa * ra + cvn * at * rb)
        dps_dx = -droop * (cv * dpa * ra + cvn * dat * rb)
        dps_dp1 = droop * cv * pa * orifice_root_slope(ps0 - p1, dP0)
        dps_dp2 = droop * cvn * at * orifice_root_slope(ps0 - p2, dP0)
    rs1 = orifice_root(ps - p1, dP0)
    ss1 = orifice_root_slope(ps - p1, dP0)
    rt1 = orifice_root(p1 - pt, dP0)
    rt2 = orifice_root(p2 - pt, dP0)
    rs2 = orifice_root(ps - p2, dP0)
    ss2 = orifice_root_slope(ps - p2, dP0)
    q1 = cv * pa * rs1 - cvn * at * rt1
    q2 = cv * pa * rt2 - cvn * at * rs2
    dq1dxv = cv * (dpa * rs1 + pa * ss1 * dps_dx) - cvn * dat * rt1
    dq2dxv = cv * dpa * rt2 - cvn * (dat * rs2 + at * ss2 * dps_dx)
    dq1dp1 = cv * pa * ss1 * (dps_dp1 - 1.0) - cvn * at * orifice_root_slope(p1 - pt, dP0)
    dq2dp2 = cv * pa * orifice_root_slope(p2 - pt, dP0) - cvn * at * ss2 * (dps_dp2 - 1.0)
    return q1, q2, dq1dxv, dq2dxv, dq1dp1, dq2dp2


@njit(cache=True, error_model="numpy")
def valve_flows(xv, p1, p2, P, t=0.0):
    """Orifice flows (q1 into chamber 1, q2 out of chamber 2), eq. 3.17/3.18 corrected, with the
    valve extensions (null bias, deadband, asymmetry, underlap: :func:`underlap_flows`) and the
    supply extensions (droop: the supply sags by droop * flow drawn; ripple, :func:`supply_pressure`).
    ``p1``, ``p2`` are the pressures at the valve's ports (the chambers' without a hose).

    Returns (q1, q2, dq1/dx_v, dq2/dx_v, dq1/dp1, dq2/dp2).

    Parameters
    ----------
    xv : float
        Spool position [V].
    p1, p2 : float
        Pressures at the valve ports [Pa].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).
    t : float, optional
        Run time [s] (supply ripple).

    Returns
    -------
    tuple of float
        (q1, q2 [m^3/s], dq1/dx_v, dq2/dx_v [m^3/(s V)], dq1/dp1, dq2/dp2 [m^3/(s Pa)]).
    """
    if P[IDX_UNDERLAP] > 0.0:
        return underlap_flows(xv, p1, p2, P, t)
    cv = P[IDX_CV]
    dP0 = P[IDX_DP0]
    ps0 = supply_pressure(t, P)
    pt = P[IDX_PT]
    droop = P[IDX_DROOP]
    xe, dxe = effective_opening(xv - P[IDX_NULLBIAS], P[IDX_DEADBAND])
    if xe >= 0.0:
        ps, dps_dp, dps_dxe = ps0, 0.0, 0.0
        if droop > 0.0:  # ps = ps0 - droop * cv xe r(ps0 - p1)
            ps = ps0 - droop * cv * xe * orifice_root(ps0 - p1, dP0)
            dps_dp = droop * cv * xe * orifice_root_slope(ps0 - p1, dP0)
            dps_dxe = -droop * cv * orifice_root(ps0 - p1, dP0)
        r1 = orifice_root(ps - p1, dP0)
        s1 = orifice_root_slope(ps - p1, dP0)
        r2 = orifice_root(p2 - pt, dP0)
        q1 = cv * xe * r1
        q2 = cv * xe * r2
        dq1dxv = cv * (r1 + xe * s1 * dps_dxe) * dxe
        dq2dxv = cv * r2 * dxe
        dq1dp1 = cv * xe * s1 * (dps_dp - 1.0)
        dq2dp2 = cv * xe * orifice_root_slope(p2 - pt, dP0)
    else:
        cv = cv * P[IDX_ASYM]
        ps, dps_dp, dps_dxe = ps0, 0.0, 0.0
        if droop > 0.0:  # ps = ps0 + droop * cv xe r(ps0 - p2)  (xe < 0: flow drawn)
            ps = ps0 + droop * cv * xe * orifice_root(ps0 - p2, dP0)
            dps_dp = -droop * cv * xe * orifice_root_slope(ps0 - p2, dP0)
            dps_dxe = droop * cv * orifice_root(ps0 - p2, dP0)
        r1 = orifice_root(p1 - pt, dP0)
        r2 = orifice_root(ps - p2, dP0)
        s2 = orifice_root_slope(ps - p2, dP0)
        q1 = cv * xe * r1
        q2 = cv * xe * r2
        dq1dxv = cv * r1 * dxe
        dq2dxv = cv * (r2 + xe * s2 * dps_dxe) * dxe
        dq1dp1 = cv * xe * orifice_root_slope(p1 - pt, dP0)
        dq2dp2 = cv * xe * s2 * (dps_dp - 1.0)
    return q1, q2, dq1dxv, dq2dxv, dq1dp1, dq2dp2


@njit(cache=True, error_model="numpy")
def leak_flow(p1, p2, P, t=0.0):
    """Internal leak from chamber 1 to chamber 2 at run time ``t`` [s]: laminar c (p1 - p2) (c drifting
    as c + r t, floored at 0: thermal drift) plus turbulent c_t r(p1 - p2) (regularised square root).
    Returns (q_leak, dq_leak/dp1).

    Parameters
    ----------
    p1, p2 : float
        Chamber pressures [Pa].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).
    t : float, optional
        Run time [s] (leak drift).

    Returns
    -------
    tuple of float
        (q_leak [m^3/s], dq_leak/dp1 [m^3/(s Pa)]).
    """
    d = p1 - p2
    c = P[IDX_LEAK]
    if P[IDX_LEAK_DRIFT] != 0.0:
        c = max(c + P[IDX_LEAK_DRIFT] * t, 0.0)
    q = c * d
    dq = c
    if P[IDX_LEAK_T] > 0.0:
        q += P[IDX_LEAK_T] * orifice_root(d, P[IDX_DP0])
        dq += P[IDX_LEAK_T] * orifice_root_slope(d, P[IDX_DP0])
    return q, dq


@njit(cache=True, error_model="numpy")
def chamber_volumes(xp, P):
    """V1 = Vd1 + A1 x_p, V2 = Vd2 + A2 (L - x_p), eq. 3.22/3.23 (floored at 1e-3 Vd).

    Parameters
    ----------
    xp : float
        Piston position [m].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).

    Returns
    -------
    tuple of float
        (V1, V2) [m^3].
    """
    v1 = P[IDX_VD1] + P[IDX_AREA1] * xp
    v2 = P[IDX_VD2] + P[IDX_AREA2] * (P[IDX_L] - xp)
    v1 = max(v1, 1e-3 * P[IDX_VD1])
    v2 = max(v2, 1e-3 * P[IDX_VD2])
    return v1, v2


@njit(cache=True, error_model="numpy")
def effective_bulk_modulus(p, P, t=0.0):
    """beta at run time ``t`` [s] (thermal drift: beta (1 + r t)), lowered by entrained air
    (extension): 1/beta_e = 1/beta + a/(p + p_atm). Returns (beta_e, dbeta_e/dp).

    Parameters
    ----------
    p : float
        Chamber pressure [Pa gauge].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).
    t : float, optional
        Run time [s] (drift).

    Returns
    -------
    tuple of float
        (beta_e [Pa], dbeta_e/dp [1]).
    """
    beta = P[IDX_BETA]
    if P[IDX_BETA_DRIFT] != 0.0:
        beta = beta * (1.0 + P[IDX_BETA_DRIFT] * t)
    air = P[IDX_AIR]
    if air <= 0.0:
        return beta, 0.0
    pa = max(p + P_ATM, 1e3)
    inv = 1.0 / beta + air / pa
    be = 1.0 / inv
    return be, be * be * air / (pa * pa)


FOUR_LN2 = 4.0 * np.log(2.0)


@njit(cache=True, error_model="numpy")
def friction_scale(xp, vp, t, P):
    """Scale of alpha0, alpha1 (extensions) and its slope d/dx_p: along the stroke (gradient from
    mid-stroke plus a Gaussian bump of relative height h, centre c, full width at half height w),
    over run time (drift), and by the direction of motion (ratio for v < 0; it scales alpha2 too,
    :func:`viscous_coefficient`). 1 in the reference.

    Parameters
    ----------
    xp : float
        Piston position [m].
    vp : float
        Piston velocity [m/s].
    t : float
        Run time [s].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).

    Returns
    -------
    tuple of float
        (scale [1], d scale/dx_p [1/m]); the scale is floored at 0.05.
    """
    dx = xp - P[IDX_BUMP_X]
    w = P[IDX_BUMP_W]
    bump = P[IDX_BUMP_H] * np.exp(-FOUR_LN2 * dx * dx / (w * w))
    sc = 1.0 + P[IDX_FPOS] * (xp - 0.5 * P[IDX_L]) + P[IDX_FDRIFT] * t + bump
    dsc = P[IDX_FPOS] - 2.0 * FOUR_LN2 * dx / (w * w) * bump
    if sc < 0.05:
        sc, dsc = 0.05, 0.0
    if vp < 0.0:
        sc *= P[IDX_FDIR]
        dsc *= P[IDX_FDIR]
    return sc, dsc


@njit(cache=True, error_model="numpy")
def stop_force(xp, vp, P):
    """End-stop force and its slopes (dF/dx, dF/dv).

    Parameters
    ----------
    xp : float
        Piston position [m] (stops at 0 and at the stroke L).
    vp : float
        Piston velocity [m/s].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).

    Returns
    -------
    tuple of float
        (force [N], dF/dx [N/m], dF/dv [N s/m]); zeros inside the stroke.
    """
    if xp < 0.0:
        return -P[IDX_KSTOP] * xp - P[IDX_CSTOP] * vp, -P[IDX_KSTOP], -P[IDX_CSTOP]
    if xp > P[IDX_L]:
        return -P[IDX_KSTOP] * (xp - P[IDX_L]) - P[IDX_CSTOP] * vp, -P[IDX_KSTOP], -P[IDX_CSTOP]
    return 0.0, 0.0, 0.0


@njit(cache=True, error_model="numpy")
def viscous_coefficient(vp, P, t=0.0):
    """alpha2 at run time ``t`` [s] (thermal drift: alpha2 (1 + r t)), scaled by the direction ratio
    moving down (extension).

    Parameters
    ----------
    vp : float
        Piston velocity [m/s].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).
    t : float, optional
        Run time [s] (drift).

    Returns
    -------
    float
        alpha2 [N s/m].
    """
    a2 = P[IDX_A2F]
    if P[IDX_A2_DRIFT] != 0.0:
        a2 = a2 * (1.0 + P[IDX_A2_DRIFT] * t)
    return a2 * P[IDX_FDIR] if vp < 0.0 else a2


@njit(cache=True, error_model="numpy")
def coulomb_level(p1, p2, P):
    """Coulomb friction before its scale (:func:`friction_scale`): alpha0 + c max(p1 + p2, 0) with the
    chamber pressures [Pa] (pressure-dependent seal friction; alpha0 when c = 0). Returns (level [N],
    its slope d/dp1 = d/dp2 [N/Pa]).

    Parameters
    ----------
    p1, p2 : float
        Chamber pressures [Pa].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).

    Returns
    -------
    tuple of float
        (level [N], slope [N/Pa]).
    """
    c = P[IDX_FPRESS]
    if c == 0.0:
        return P[IDX_A0], 0.0
    s = p1 + p2
    if s > 0.0:
        return P[IDX_A0] + c * s, c
    return P[IDX_A0], 0.0


@njit(cache=True, error_model="numpy")
def friction_force(vp, z, xp, p1, p2, t, P):
    """LuGre force eq. 5.7 with z' of eq. 5.5 at chamber pressures p1, p2 [Pa]: (F_f, z', g).

    Parameters
    ----------
    vp : float
        Piston velocity [m/s].
    z : float
        Bristle deflection [m].
    xp : float
        Piston position [m].
    p1, p2 : float
        Chamber pressures [Pa].
    t : float
        Run time [s].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).

    Returns
    -------
    tuple of float
        (F_f [N], z' [m/s], g [N]).
    """
    sc, _ = friction_scale(xp, vp, t, P)
    a0, _ = coulomb_level(p1, p2, P)
    g = stribeck_g(vp, a0 * sc, P[IDX_A1F] * sc, P[IDX_VS])
    zd = vp - P[IDX_S0] * abs(vp) * z / g
    return P[IDX_S0] * z + P[IDX_S1] * zd + viscous_coefficient(vp, P, t) * vp, zd, g


@njit(cache=True, error_model="numpy")
def friction_power(t, y, P):
    """Dissipation rate of the friction, F_f v - d/dt(sigma0 z^2/2) [W], at state y (>= 0 for all
    motions only inside the passivity bound).

    Parameters
    ----------
    t : float
        Run time [s].
    y : numpy.ndarray
        Plant state (layout of :func:`plant_layout`, SI units).
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).

    Returns
    -------
    float
        Dissipation rate [W].
    """
    v = y[VP]
    z = y[Z]
    ff, zd, _ = friction_force(v, z, y[XP], y[P1], y[P2], t, P)
    return ff * v - P[IDX_S0] * z * zd


@njit(cache=True, error_model="numpy")
def load_coupling(P):
    """The compliant load (structural effect): (m_L [kg], k [N/m], c [N s/m]) with
    k = m_L (2 pi f)^2 and c = 2 zeta m_L (2 pi f) from ``load_mass``, ``load_frequency`` and
    ``load_damping_ratio`` (m_L = 0: rigid).

    Parameters
    ----------
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).

    Returns
    -------
    tuple of float
        (m_L [kg], k [N/m], c [N s/m]).
    """
    m_l = P[IDX_LOAD_M]
    w = 2.0 * np.pi * P[IDX_LOAD_F]
    return m_l, m_l * w * w, 2.0 * P[IDX_LOAD_Z] * m_l * w


@njit(cache=True, error_model="numpy")
def structural_states(P, n):
    """(hose present, compliant load present) for a state of length ``n``: the structural states
    are carried only in the 11-state layout (:func:`plant_layout`).

    Parameters
    ----------
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).
    n : int
        Length of the state.

    Returns
    -------
    tuple of bool
        (hose, compliant load).
    """
    if n <= N_STATE:
        return False, False
    return P[IDX_LINE_R] > 0.0, P[IDX_LOAD_M] > 0.0


@njit(cache=True, error_model="numpy")
def pressure_sensor_slots(P, n):
    """State slots the pressure sensors read for a state of length ``n``: the valve ports (PP1, PP2)
    behind a hose, else the chambers (P1, P2).

    Parameters
    ----------
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).
    n : int
        Length of the state.

    Returns
    -------
    tuple of int
        The two state indices (pressures [Pa]).
    """
    line, _ = structural_states(P, n)
    return (PP1, PP2) if line else (P1, P2)


@njit(cache=True, error_model="numpy")
def plant_rhs(t, y, u, P, dydt):
    """dy/dt of the plant for valve command ``u`` [V] (written into ``dydt``); ``y`` the 7-state
    reference layout or the 11-state structural one (:func:`plant_layout`).

    Parameters
    ----------
    t : float
        Run time [s].
    y : numpy.ndarray
        State (x_v [V], x_v' [V/s], x_p [m], v_p [m/s], p1, p2 [Pa], z [m], then in the structural
        layout the port pressures [Pa] and the load's position [m] and velocity [m/s]).
    u : float
        Valve command [V].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).
    dydt : numpy.ndarray
        Output, same length as ``y`` (units of ``y`` per second).
    """
    if y.shape[0] == N_STATE:  # compiled without the structural states' code
        _rhs(t, y, u, P, dydt, False, False)
    else:
        line, load = structural_states(P, y.shape[0])
        _rhs(t, y, u, P, dydt, line, load)


@njit(cache=True, error_model="numpy", inline="always")
def _rhs(t, y, u, P, dydt, line, load):
    """:func:`plant_rhs` with the hoses (``line``) and the compliant load (``load``) on or off."""
    tau = P[IDX_TAU]
    taud = P[IDX_TAUD]
    umax = P[IDX_UMAX]
    us = min(max(u, -umax), umax)
    xv = y[XV]
    xvd = y[XVD]
    xp = y[XP]
    vp = y[VP]
    p1 = y[P1]
    p2 = y[P2]
    z = y[Z]
    a1 = P[IDX_AREA1]
    a2 = P[IDX_AREA2]
    dydt[XV] = xvd
    dydt[XVD] = (us - xv - (tau + taud) * xvd) / (tau * taud)
    # the valve sees the port pressures: the chambers' without a hose
    pv1 = y[PP1] if line else p1
    pv2 = y[PP2] if line else p2
    q1, q2, _, _, _, _ = valve_flows(xv, pv1, pv2, P, t)
    if line:  # each hose passes (p_port - p_chamber)/R into the chamber
        ql1 = (pv1 - p1) / P[IDX_LINE_R]  # into chamber 1
        ql2 = (p2 - pv2) / P[IDX_LINE_R]  # out of chamber 2
        bl1, _ = effective_bulk_modulus(pv1, P, t)
        bl2, _ = effective_bulk_modulus(pv2, P, t)
        dydt[PP1] = bl1 / P[IDX_LINE_V] * (q1 - ql1)
        dydt[PP2] = bl2 / P[IDX_LINE_V] * (ql2 - q2)
        q1 = ql1
        q2 = ql2
    v1, v2 = chamber_volumes(xp, P)
    ql, _ = leak_flow(p1, p2, P, t)
    be1, _ = effective_bulk_modulus(p1, P, t)
    be2, _ = effective_bulk_modulus(p2, P, t)
    dydt[P1] = be1 / v1 * (q1 - a1 * vp - ql)
    dydt[P2] = be2 / v2 * (a2 * vp - q2 + ql)
    ff, zd, _ = friction_force(vp, z, xp, p1, p2, t, P)
    fs, _, _ = stop_force(xp, vp, P)
    dydt[XP] = vp
    fk = P[IDX_KSPRING] * (xp - P[IDX_XSPRING])
    if load:  # the load on its coupling: F_c = k (x_p - x_L) + c (v_p - v_L) pulls the piston back
        m_l, k_c, c_c = load_coupling(P)
        mp = P[IDX_M] - m_l
        fc = k_c * (xp - y[XL]) + c_c * (vp - y[VL])
        dydt[VP] = (p1 * a1 - p2 * a2 - mp * P[IDX_G] - ff - fk + fs - fc) / mp
        dydt[XL] = y[VL]
        dydt[VL] = (fc - m_l * P[IDX_G]) / m_l
    else:
        dydt[VP] = (p1 * a1 - p2 * a2 - P[IDX_M] * P[IDX_G] - ff - fk + fs) / P[IDX_M]
    dydt[Z] = zd
    if y.shape[0] > N_STATE:
        if not line:  # no hose: the port slots are not used
            dydt[PP1] = 0.0
            dydt[PP2] = 0.0
        if not load:
            dydt[XL] = 0.0
            dydt[VL] = 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _chamber_rows(J, t, xp, vp, p1, p2, q1, q2, dq1dxv, dq2dxv, dq1dp1, dq2dp2, P):
    """Rows p1, p2 of the Jacobian for the flows q1 into chamber 1 and q2 out of chamber 2 and
    their slopes (in x_v and in the chamber's own pressure)."""
    a1 = P[IDX_AREA1]
    a2 = P[IDX_AREA2]
    v1, v2 = chamber_volumes(xp, P)
    ql, c = leak_flow(p1, p2, P, t)
    be1, dbe1 = effective_bulk_modulus(p1, P, t)
    be2, dbe2 = effective_bulk_modulus(p2, P, t)
    n1 = q1 - a1 * vp - ql
    n2 = a2 * vp - q2 + ql
    J[P1, XV] = be1 / v1 * dq1dxv
    # dV1/dx_p = A1, dV2/dx_p = -A2, except where a volume sits at its floor (constant there)
    if P[IDX_VD1] + a1 * xp > 1e-3 * P[IDX_VD1]:
        J[P1, XP] = -be1 * a1 / (v1 * v1) * n1
    J[P1, VP] = -be1 * a1 / v1
    J[P1, P1] = dbe1 * n1 / v1 + be1 / v1 * (dq1dp1 - c)
    J[P1, P2] = be1 / v1 * c
    J[P2, XV] = -be2 / v2 * dq2dxv
    if P[IDX_VD2] + a2 * (P[IDX_L] - xp) > 1e-3 * P[IDX_VD2]:
        J[P2, XP] = be2 * a2 / (v2 * v2) * n2
    J[P2, VP] = be2 * a2 / v2
    J[P2, P2] = dbe2 * n2 / v2 + be2 / v2 * (-dq2dp2 - c)
    J[P2, P1] = be2 / v2 * c
    return be1 / v1, be2 / v2


@njit(cache=True, error_model="numpy")
def plant_jacobian(t, y, u, P, J):
    """Analytic Jacobian d(dy/dt)/dy (written into the n x n ``J``, n = len(y)): the reference
    plant's (:func:`reference_jacobian`), then the structural effects' terms
    (:func:`structural_jacobian`) where they are on.

    Parameters
    ----------
    t : float
        Run time [s].
    y : numpy.ndarray
        State (SI units, as :func:`plant_rhs`).
    u : float
        Valve command [V].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).
    J : numpy.ndarray
        Output, n x n (units of dy_i/dt per unit of y_j).
    """
    reference_jacobian(t, y, u, P, J)
    if y.shape[0] > N_STATE or P[IDX_FPRESS] > 0.0:
        structural_jacobian(t, y, P, J)


@njit(cache=True, error_model="numpy")
def reference_jacobian(t, y, u, P, J):
    """The Jacobian of :func:`plant_jacobian` without the structural effects' terms: exact for a
    plant whose :func:`plant_layout` is the structured 7-state one (the integrator's fast path).

    Parameters
    ----------
    t : float
        Run time [s].
    y : numpy.ndarray
        State (SI units, as :func:`plant_rhs`).
    u : float
        Valve command [V].
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).
    J : numpy.ndarray
        Output, n x n (overwritten).
    """
    n = y.shape[0]
    if n == N_STATE:  # fixed-size: unrolled
        for i in range(N_STATE):
            for j in range(N_STATE):
                J[i, j] = 0.0
    else:
        for i in range(n):
            for j in range(n):
                J[i, j] = 0.0
    tau = P[IDX_TAU]
    taud = P[IDX_TAUD]
    xv = y[XV]
    xp = y[XP]
    vp = y[VP]
    p1 = y[P1]
    p2 = y[P2]
    z = y[Z]
    a1 = P[IDX_AREA1]
    a2 = P[IDX_AREA2]
    m = P[IDX_M]
    s0 = P[IDX_S0]
    s1 = P[IDX_S1]
    J[XV, XVD] = 1.0
    J[XVD, XV] = -1.0 / (tau * taud)
    J[XVD, XVD] = -(tau + taud) / (tau * taud)
    J[XP, VP] = 1.0
    # friction
    sc, dsc = friction_scale(xp, vp, t, P)
    a0, _ = coulomb_level(p1, p2, P)
    a0s = a0 * sc
    a1s = P[IDX_A1F] * sc
    vs = P[IDX_VS]
    e = np.exp(-(vp / vs) ** 2)
    g = a0s + a1s * e
    dg_dx = (a0 + P[IDX_A1F] * e) * dsc
    gp = a1s * e * (-2.0 * vp / (vs * vs))
    av = abs(vp)
    sv = 1.0 if vp > 0.0 else (-1.0 if vp < 0.0 else 0.0)
    dzd_dz = -s0 * av / g
    dzd_dv = 1.0 - s0 * z * (sv * g - av * gp) / (g * g)
    dff_dz = s0 + s1 * dzd_dz
    dff_dv = s1 * dzd_dv + viscous_coefficient(vp, P, t)
    dzd_dx = s0 * av * z * dg_dx / (g * g)
    _, dfs_dx, dfs_dv = stop_force(xp, vp, P)
    J[VP, XP] = (dfs_dx - s1 * dzd_dx - P[IDX_KSPRING]) / m
    J[Z, XP] = dzd_dx
    J[VP, VP] = (-dff_dv + dfs_dv) / m
    J[VP, P1] = a1 / m
    J[VP, P2] = -a2 / m
    J[VP, Z] = -dff_dz / m
    J[Z, VP] = dzd_dv
    J[Z, Z] = dzd_dz
    # chambers
    q1, q2, dq1dxv, dq2dxv, dq1dp1, dq2dp2 = valve_flows(xv, p1, p2, P, t)
    _chamber_rows(J, t, xp, vp, p1, p2, q1, q2, dq1dxv, dq2dxv, dq1dp1, dq2dp2, P)


@njit(cache=True, error_model="numpy")
def structural_jacobian(t, y, P, J):
    """The structural effects' terms of :func:`plant_jacobian`, on top of the reference plant's
    (which ``J`` holds): pressure-dependent Coulomb level (g, so z' and F_f, move with p1 + p2), the
    compliant load (piston mass m - m_L, the coupling), the hoses (the valve at the port pressures,
    the chambers fed by (p_port - p_chamber)/R).

    Parameters
    ----------
    t : float
        Run time [s].
    y : numpy.ndarray
        State (SI units, as :func:`plant_rhs`).
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).
    J : numpy.ndarray
        The reference plant's Jacobian, n x n; the structural terms are added in place.
    """
    n = y.shape[0]
    xv = y[XV]
    xp = y[XP]
    vp = y[VP]
    p1 = y[P1]
    p2 = y[P2]
    line, load = structural_states(P, n)
    m = P[IDX_M]
    a0, da0_dp = coulomb_level(p1, p2, P)
    if da0_dp != 0.0:
        sc, _ = friction_scale(xp, vp, t, P)
        g = stribeck_g(vp, a0 * sc, P[IDX_A1F] * sc, P[IDX_VS])
        dzd_dp = P[IDX_S0] * abs(vp) * y[Z] * da0_dp * sc / (g * g)
        J[VP, P1] -= P[IDX_S1] * dzd_dp / m
        J[VP, P2] -= P[IDX_S1] * dzd_dp / m
        J[Z, P1] = dzd_dp
        J[Z, P2] = dzd_dp
    if load:  # the piston row is over the piston's own mass; the coupling F_c = k (x_p - x_L) + c (v_p - v_L)
        m_l, k_c, c_c = load_coupling(P)
        mp = m - m_l
        for j in range(n):
            J[VP, j] *= m / mp
        J[VP, XP] -= k_c / mp
        J[VP, VP] -= c_c / mp
        J[VP, XL] = k_c / mp
        J[VP, VL] = c_c / mp
        J[XL, VL] = 1.0
        J[VL, XP] = k_c / m_l
        J[VL, VP] = c_c / m_l
        J[VL, XL] = -k_c / m_l
        J[VL, VL] = -c_c / m_l
    if line:
        r = P[IDX_LINE_R]
        vl = P[IDX_LINE_V]
        pp1 = y[PP1]
        pp2 = y[PP2]
        qv1, qv2, dq1dxv, dq2dxv, dq1dp1, dq2dp2 = valve_flows(xv, pp1, pp2, P, t)
        q1 = (pp1 - p1) / r
        q2 = (p2 - pp2) / r
        bl1, dbl1 = effective_bulk_modulus(pp1, P, t)
        bl2, dbl2 = effective_bulk_modulus(pp2, P, t)
        J[PP1, XV] = bl1 / vl * dq1dxv
        J[PP1, PP1] = dbl1 * (qv1 - q1) / vl + bl1 / vl * (dq1dp1 - 1.0 / r)
        J[PP1, P1] = bl1 / (vl * r)
        J[PP2, XV] = -bl2 / vl * dq2dxv
        J[PP2, PP2] = dbl2 * (q2 - qv2) / vl + bl2 / vl * (-1.0 / r - dq2dp2)
        J[PP2, P2] = bl2 / (vl * r)
        # the chambers are fed by the hoses: d q1/d p1 = -1/R, d q2/d p2 = 1/R, no spool
        k1, k2 = _chamber_rows(J, t, xp, vp, p1, p2, q1, q2, 0.0, 0.0, -1.0 / r, 1.0 / r, P)
        J[P1, PP1] = k1 / r
        J[P2, PP2] = k2 / r


def plant_layout(params) -> tuple[int, bool]:
    """(number of states, dense Jacobian) of the plant ``params`` (a :class:`PlantParameters`).

    7 states and the structured factorisation of the integrator for the reference plant and every
    extension that keeps its sparsity; 11 states (with the hoses' port pressures and the load's
    position and velocity) when ``line_resistance`` or ``load_mass`` is > 0; a dense factorisation
    also when the Coulomb level depends on the pressures (``friction_pressure_coefficient``: the
    bristle row then couples to p1, p2).

    Parameters
    ----------
    params : PlantParameters
        The plant.

    Returns
    -------
    tuple
        (7 or 11, whether the Jacobian is factorised dense).
    """
    n = N_STATE_STRUCTURAL if params["line_resistance"] > 0.0 or params["load_mass"] > 0.0 else N_STATE
    return n, n > N_STATE or params["friction_pressure_coefficient"] > 0.0


def state_in_layout(params, y) -> np.ndarray:
    """The state ``y`` (7 or 11 entries) in the layout of ``params`` (:func:`plant_layout`): extra
    slots dropped, missing ones filled at equilibrium with the rest (port pressures = chamber
    pressures, the load at its static deflection m_L g/k below the piston, moving with it).

    Parameters
    ----------
    params : PlantParameters
        The plant.
    y : array_like
        State, 7 or 11 entries (SI units, as :func:`plant_rhs`).

    Returns
    -------
    numpy.ndarray
        A new state in the layout of ``params``.
    """
    y = np.asarray(y, dtype=float)
    n, _ = plant_layout(params)
    if y.shape[0] == n:
        return y.copy()
    if y.shape[0] > n:
        return y[:n].copy()
    out = np.zeros(n)
    out[:y.shape[0]] = y
    out[PP1], out[PP2] = y[P1], y[P2]
    out[XL], out[VL] = y[XP], y[VP]
    m_l, k_c, _ = load_coupling(params.to_array())
    if m_l > 0.0:
        out[XL] -= m_l * params["gravity"] / k_c
    return out


def rest_state(params, position: float = 0.0) -> np.ndarray:
    """Design-page rest state at ``position`` [m]: valve closed, z = 0,
    p2 = 0.45 Ps, p1 = (p2 A2 + m g)/A1 (in the layout of :func:`plant_layout`).

    Parameters
    ----------
    params : PlantParameters
        The plant.
    position : float, optional
        Piston position [m].

    Returns
    -------
    numpy.ndarray
        The state (SI units, as :func:`plant_rhs`).
    """
    p1, p2 = params.rest_pressures()
    y = np.zeros(N_STATE)
    y[XP] = position
    y[P1] = p1
    y[P2] = p2
    return state_in_layout(params, y)
