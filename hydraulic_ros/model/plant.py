"""Reference plant equations (plant-model.md), compiled with numba.

State ``y = (x_v, x_v', x_p, v_p, p1, p2, z)``:

- valve, eq. 3.6: ``tau*tau_d x_v'' + (tau+tau_d) x_v' + x_v = sat(u, u_max)``
- orifice flows, eq. 3.17/3.18 corrected (design-page errata), regularised root
  ``r(d) = d/(d^2+dP0^2)^(1/4)``
- chambers, eq. 3.20-3.23: ``p1' = beta/V1 (q1 - A1 v_p)``, ``p2' = beta/V2 (A2 v_p - q2)``
- piston, eq. 3.30, LuGre friction eq. 5.5-5.7, end stops.

The extension parameters (laminar and turbulent leakage, deadband, null bias,
asymmetry, supply droop and ripple, entrained air, friction varying with
position (gradient, localised bump), direction and run time, load spring)
enter here too; at their neutral defaults the equations are exactly the
reference ones. :func:`plant_jacobian` is the analytic Jacobian used by the
Rosenbrock integrator, exact with every extension switched on (except on the
kinks: v = 0, |x_v - bias| = deadband width, the end stops).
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
)

XV, XVD, XP, VP, P1, P2, Z = range(7)
N_STATE = 7
STATE_NAMES = ("x_v", "x_v_dot", "x_p", "v_p", "p1", "p2", "z")
P_ATM = 101325.0


@njit(cache=True, error_model="numpy")
def orifice_root(d, dP0):
    """r(d) = d/(d^2+dP0^2)^(1/4) ~ sign(d) sqrt(|d|) (plant-model.md)."""
    return d / np.sqrt(np.sqrt(d * d + dP0 * dP0))


@njit(cache=True, error_model="numpy")
def orifice_root_slope(d, dP0):
    """dr/dd = (d^2/2 + dP0^2) / (d^2 + dP0^2)^(5/4)."""
    s = d * d + dP0 * dP0
    return (0.5 * d * d + dP0 * dP0) / (s * np.sqrt(np.sqrt(s)))


@njit(cache=True, error_model="numpy")
def effective_opening(xv, width):
    """Spool opening past the overlap (deadband extension): (x_e, dx_e/dx_v)."""
    if width <= 0.0:
        return xv, 1.0
    if xv > width:
        return xv - width, 1.0
    if xv < -width:
        return xv + width, 1.0
    return 0.0, 0.0


@njit(cache=True, error_model="numpy")
def supply_pressure(t, P):
    """Supply pressure at run time ``t`` [s]: Ps + A sin(2 pi f t + phase) (pump ripple extension)."""
    ps = P[IDX_PS]
    if P[IDX_RIP_A] > 0.0:
        ps += P[IDX_RIP_A] * np.sin(2.0 * np.pi * P[IDX_RIP_F] * t + P[IDX_RIP_PH])
    return ps


@njit(cache=True, error_model="numpy")
def valve_flows(xv, p1, p2, P, t=0.0):
    """Orifice flows (q1 into chamber 1, q2 out of chamber 2), eq. 3.17/3.18 corrected, with the
    valve extensions (null bias, deadband, asymmetry) and the supply extensions (droop: the supply
    sags by droop * flow drawn; ripple, :func:`supply_pressure`).

    Returns (q1, q2, dq1/dx_v, dq2/dx_v, dq1/dp1, dq2/dp2)."""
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
def leak_flow(p1, p2, P):
    """Internal leak from chamber 1 to chamber 2: laminar c (p1 - p2) plus turbulent
    c_t r(p1 - p2) (regularised square root). Returns (q_leak, dq_leak/dp1)."""
    d = p1 - p2
    q = P[IDX_LEAK] * d
    dq = P[IDX_LEAK]
    if P[IDX_LEAK_T] > 0.0:
        q += P[IDX_LEAK_T] * orifice_root(d, P[IDX_DP0])
        dq += P[IDX_LEAK_T] * orifice_root_slope(d, P[IDX_DP0])
    return q, dq


@njit(cache=True, error_model="numpy")
def chamber_volumes(xp, P):
    """V1 = Vd1 + A1 x_p, V2 = Vd2 + A2 (L - x_p), eq. 3.22/3.23 (floored at 1e-3 Vd)."""
    v1 = P[IDX_VD1] + P[IDX_AREA1] * xp
    v2 = P[IDX_VD2] + P[IDX_AREA2] * (P[IDX_L] - xp)
    v1 = max(v1, 1e-3 * P[IDX_VD1])
    v2 = max(v2, 1e-3 * P[IDX_VD2])
    return v1, v2


@njit(cache=True, error_model="numpy")
def effective_bulk_modulus(p, P):
    """beta, lowered by entrained air (extension): 1/beta_e = 1/beta + a/(p + p_atm).
    Returns (beta_e, dbeta_e/dp)."""
    beta = P[IDX_BETA]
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
    :func:`viscous_coefficient`). 1 in the reference."""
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
    """End-stop force and its slopes (dF/dx, dF/dv)."""
    if xp < 0.0:
        return -P[IDX_KSTOP] * xp - P[IDX_CSTOP] * vp, -P[IDX_KSTOP], -P[IDX_CSTOP]
    if xp > P[IDX_L]:
        return -P[IDX_KSTOP] * (xp - P[IDX_L]) - P[IDX_CSTOP] * vp, -P[IDX_KSTOP], -P[IDX_CSTOP]
    return 0.0, 0.0, 0.0


@njit(cache=True, error_model="numpy")
def viscous_coefficient(vp, P):
    """alpha2, scaled by the direction ratio moving down (extension)."""
    return P[IDX_A2F] * P[IDX_FDIR] if vp < 0.0 else P[IDX_A2F]


@njit(cache=True, error_model="numpy")
def friction_force(vp, z, xp, t, P):
    """LuGre force eq. 5.7 with z' of eq. 5.5: (F_f, z', g)."""
    sc, _ = friction_scale(xp, vp, t, P)
    g = stribeck_g(vp, P[IDX_A0] * sc, P[IDX_A1F] * sc, P[IDX_VS])
    zd = vp - P[IDX_S0] * abs(vp) * z / g
    return P[IDX_S0] * z + P[IDX_S1] * zd + viscous_coefficient(vp, P) * vp, zd, g


@njit(cache=True, error_model="numpy")
def friction_power(t, y, P):
    """Dissipation rate of the friction, F_f v - d/dt(sigma0 z^2/2) [W], at state y (>= 0 for all
    motions only inside the passivity bound)."""
    v = y[VP]
    z = y[Z]
    ff, zd, _ = friction_force(v, z, y[XP], t, P)
    return ff * v - P[IDX_S0] * z * zd


@njit(cache=True, error_model="numpy")
def plant_rhs(t, y, u, P, dydt):
    """dy/dt of the reference plant for valve command ``u`` [V] (written into ``dydt``)."""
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
    q1, q2, _, _, _, _ = valve_flows(xv, p1, p2, P, t)
    v1, v2 = chamber_volumes(xp, P)
    ql, _ = leak_flow(p1, p2, P)
    be1, _ = effective_bulk_modulus(p1, P)
    be2, _ = effective_bulk_modulus(p2, P)
    dydt[P1] = be1 / v1 * (q1 - a1 * vp - ql)
    dydt[P2] = be2 / v2 * (a2 * vp - q2 + ql)
    ff, zd, _ = friction_force(vp, z, xp, t, P)
    fs, _, _ = stop_force(xp, vp, P)
    dydt[XP] = vp
    fk = P[IDX_KSPRING] * (xp - P[IDX_XSPRING])
    dydt[VP] = (p1 * a1 - p2 * a2 - P[IDX_M] * P[IDX_G] - ff - fk + fs) / P[IDX_M]
    dydt[Z] = zd


@njit(cache=True, error_model="numpy")
def plant_jacobian(t, y, u, P, J):
    """Analytic Jacobian d(dy/dt)/dy (written into the 7x7 ``J``)."""
    for i in range(7):
        for j in range(7):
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
    a0s = P[IDX_A0] * sc
    a1s = P[IDX_A1F] * sc
    vs = P[IDX_VS]
    e = np.exp(-(vp / vs) ** 2)
    g = a0s + a1s * e
    dg_dx = (P[IDX_A0] + P[IDX_A1F] * e) * dsc
    gp = a1s * e * (-2.0 * vp / (vs * vs))
    av = abs(vp)
    sv = 1.0 if vp > 0.0 else (-1.0 if vp < 0.0 else 0.0)
    dzd_dz = -s0 * av / g
    dzd_dv = 1.0 - s0 * z * (sv * g - av * gp) / (g * g)
    dff_dz = s0 + s1 * dzd_dz
    dff_dv = s1 * dzd_dv + viscous_coefficient(vp, P)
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
    v1, v2 = chamber_volumes(xp, P)
    ql, c = leak_flow(p1, p2, P)
    be1, dbe1 = effective_bulk_modulus(p1, P)
    be2, dbe2 = effective_bulk_modulus(p2, P)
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


def rest_state(params, position: float = 0.0) -> np.ndarray:
    """Design-page rest state at ``position`` [m]: valve closed, z = 0,
    p2 = 0.45 Ps, p1 = (p2 A2 + m g)/A1."""
    p1, p2 = params.rest_pressures()
    y = np.zeros(N_STATE)
    y[XP] = position
    y[P1] = p1
    y[P2] = p2
    return y
