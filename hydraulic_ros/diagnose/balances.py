"""The plant cut into three subsystems, each predicted from the measured signals of the others.

Why cut it: with the thesis' parameters this plant stick-slips violently (bursts of
0.5-1.3 m/s, the oil a soft spring, a 0.5 kg piston). In a simulation of the whole
loop the breakaway instants are chaotic: two correct integrators differ by millimetres
after one burst, so an open-loop replay of the whole plant turns breakaway timing into
"mismatch". Each subsystem alone, driven by the measured signals of the others, is not
chaotic, and its residual is white noise at the sensor's level when the model is right:

- **valve** (eq. 3.6 with the transport delay): spool ``x_v`` from the command ``u``.
- **hydraulics** (eq. 3.17-3.23 with the flow extensions): chamber pressures from the
  measured spool and piston motion, integrated over windows whose initial pressures are
  estimated with the window (multiple shooting; the pressures' only feedback is the weak
  orifice slope, so an error in the flow model accumulates over the window). The volume
  change uses the measured position increments, exact through a burst.
- **force balance** (eq. 3.30, LuGre eq. 5.5-5.7 with the friction extensions, load
  spring, payload): ``A1 p1 - A2 p2 - m g - m x'' - F_f - F_spring`` from the measured
  pressures and motion, an equation error. The bristle state z is integrated along the
  measured velocity within segments between bursts, each segment's initial z estimated
  from its data (after a burst z depends on the burst's details, which 1 kHz samples do
  not resolve). Bursts themselves (large acceleration) are left out.

All three use the plant's own numba functions (``model/plant.py``), so an extension
added there is what the diagnosis fits.
"""
from __future__ import annotations

import functools

import numpy as np
from numba import njit, prange
from scipy.linalg import expm
from scipy.ndimage import binary_dilation
from scipy.signal import savgol_coeffs, savgol_filter

from ..model.friction import stribeck_g
from ..model.parameters import (IDX_A1F, IDX_AREA1, IDX_AREA2, IDX_G, IDX_KSPRING, IDX_LINE_R, IDX_LINE_V, IDX_LOAD_F,
                                IDX_LOAD_M, IDX_LOAD_Z, IDX_M, IDX_S0, IDX_S1, IDX_VS, IDX_XSPRING)
from ..model.plant import (chamber_volumes, coulomb_level, effective_bulk_modulus, friction_scale, leak_flow, valve_flows,
                           viscous_coefficient)

VELOCITY_WINDOW = 31  # samples of the Savitzky-Golay velocity
HOLD_WINDOW = 101  # samples of the slow velocity used for the speed while the piston (nearly) holds
ACCEL_WINDOW = 61  # samples of the Savitzky-Golay acceleration
BURST_ACCEL = 0.3  # m/s^2 (61-sample smoothed acceleration) that marks a stick-slip burst
BURST_ACCEL_SHORT = 3.0  # m/s^2 (15-sample smoothed acceleration), catches the shortest bursts
# samples left out around a burst: where the 61-sample acceleration crosses BURST_ACCEL the motion
# may have begun up to half that window earlier (a weak burst's smoothed peak barely crosses), and
# the 101-sample slow velocity reaches half its window further (measured on SMC recordings at the
# thesis' eta 1e4, chattering in stick-slip: 40 samples left a post-burst force residual of -1 to
# -8 N, block ratio 3.0 on a clean run; 50 left 2.3-2.6; this reach, 80, 1.35)
BURST_PAD = (ACCEL_WINDOW - 1) // 2 + (HOLD_WINDOW - 1) // 2
MIN_SEGMENT = 40  # samples: shorter stretches between bursts are left out
END_MARGIN = 1e-3  # m: samples this close to an end stop are left out of the force balance


# ----------------------------------------------------------------------------- valve

def valve_matrices(params, dt: float):
    """Exact ZOH transition of the two-lag valve (eq. 3.6) over the two parts of a step that a
    transport delay splits: (A_a, B_a, A_b, B_b, whole samples of delay, fraction)."""
    tau, taud = params["tau"], params["tau_d"]
    A = np.array([[0.0, 1.0], [-1.0 / (tau * taud), -(tau + taud) / (tau * taud)]])
    B = np.array([0.0, 1.0 / (tau * taud)])
    d = params["valve_delay"]
    nd = int(np.floor(d / dt + 1e-9))
    frac = d / dt - nd
    if frac < 1e-9:
        frac = 0.0

    def zoh(h):
        M = np.zeros((3, 3))
        M[:2, :2] = A * h
        M[:2, 2] = B * h
        E = expm(M)
        return E[:2, :2].copy(), E[:2, 2].copy()

    Aa, Ba = zoh(frac * dt)
    Ab, Bb = zoh((1.0 - frac) * dt)
    return Aa, Ba, Ab, Bb, nd, frac


@njit(cache=True)
def _valve_kernel(Aa, Ba, Ab, Bb, nd, u, umax, x0, out):
    x = x0.copy()
    n = u.shape[0]
    for k in range(n):
        out[k] = x[0]
        i_new = k - nd
        u_new = u[max(i_new, 0)]
        u_old = u[max(i_new - 1, 0)]
        u_new = min(max(u_new, -umax), umax)
        u_old = min(max(u_old, -umax), umax)
        y0 = Aa[0, 0] * x[0] + Aa[0, 1] * x[1] + Ba[0] * u_old
        y1 = Aa[1, 0] * x[0] + Aa[1, 1] * x[1] + Ba[1] * u_old
        x[0] = Ab[0, 0] * y0 + Ab[0, 1] * y1 + Bb[0] * u_new
        x[1] = Ab[1, 0] * y0 + Ab[1, 1] * y1 + Bb[1] * u_new


def valve_prediction(params, u, x_v0: float, dt: float) -> np.ndarray:
    """Spool x_v [V] predicted from the command u over the whole recording (the valve is linear
    and fast: its start error dies within a few ms)."""
    Aa, Ba, Ab, Bb, nd, _ = valve_matrices(params, dt)
    out = np.empty(len(u))
    _valve_kernel(Aa, Ba, Ab, Bb, nd, np.ascontiguousarray(u, float), float(params["u_max"]),
                  np.array([float(x_v0), 0.0]), out)
    return out


# ----------------------------------------------------------------------------- hydraulics

@njit(cache=True)
def port_flows(xv, p1, p2, P, t):
    """:func:`~hydraulic_ros.model.plant.valve_flows` of chambers behind hoses (``line_resistance`` R):
    the orifices see the port pressures ``p1 + R q1``, ``p2 - R q2`` (the hose quasi-static: its own
    volume's lag, a few ms, is not resolved by 1 kHz samples), found by fixed-point iteration (the
    contraction factor ``R dq/dp`` is about 0.01 at the thesis' sizes); R = 0: the chambers' flows."""
    q1, q2, a, b, dq1dp1, dq2dp2 = valve_flows(xv, p1, p2, P, t)
    r = P[IDX_LINE_R]
    if r > 0.0:
        for _ in range(3):
            q1, q2, a, b, dq1dp1, dq2dp2 = valve_flows(xv, p1 + r * q1, p2 - r * q2, P, t)
    return q1, q2, a, b, dq1dp1, dq2dp2


@njit(cache=True)
def _chamber_rates(P, xv, x, v, p1, p2, t):
    """(p1', p2') and their 2x2 Jacobian with respect to (p1, p2)."""
    q1, q2, _, _, dq1dp1, dq2dp2 = valve_flows(xv, p1, p2, P, t)
    v1, v2 = chamber_volumes(x, P)
    ql, c = leak_flow(p1, p2, P, t)
    be1, dbe1 = effective_bulk_modulus(p1, P, t)
    be2, dbe2 = effective_bulk_modulus(p2, P, t)
    n1 = q1 - P[IDX_AREA1] * v - ql
    n2 = P[IDX_AREA2] * v - q2 + ql
    d1 = be1 / v1 * n1
    d2 = be2 / v2 * n2
    j11 = dbe1 * n1 / v1 + be1 / v1 * (dq1dp1 - c)
    j12 = be1 / v1 * c
    j21 = be2 / v2 * c
    j22 = dbe2 * n2 / v2 + be2 / v2 * (-dq2dp2 - c)
    return d1, d2, j11, j12, j21, j22


@njit(cache=True)
def _store_sample(out, sens, w, i, p1, p2, s11, s12, s21, s22):
    """Window w's sample i: the two pressures [Pa] and their 2x2 sensitivity to the start pressures."""
    out[w, i, 0] = p1
    out[w, i, 1] = p2
    sens[w, i, 0, 0] = s11
    sens[w, i, 0, 1] = s12
    sens[w, i, 1, 0] = s21
    sens[w, i, 1, 1] = s22


@njit(cache=True)
def _sensitivity_step(s11, s12, s21, s22, h, a11, a12, a21, a22):
    """The sensitivity matrix S after an explicit step h [s] of S' = A S (A: the rates' Jacobian)."""
    return (s11 + h * (a11 * s11 + a12 * s21), s12 + h * (a11 * s12 + a12 * s22),
            s21 + h * (a21 * s11 + a22 * s21), s22 + h * (a21 * s12 + a22 * s22))


@njit(cache=True, parallel=True)
def hydraulic_kernel(P, xv, x, t_start, dt, starts, length, n_sub, p0, out, sens):
    """Chamber pressures of each window from p0[w] (true, Pa), driven by the measured spool x_v and
    the (true) piston position x; linear interpolation of both within a sample (the volume change
    per sample is exactly the measured increment). Midpoint rule, ``n_sub`` substeps per sample.
    ``out[w, i, :]`` = (p1, p2) at sample starts[w] + i; ``sens[w, i, :, :]`` = d(p1, p2)/d p0."""
    h = dt / n_sub
    for w in prange(starts.shape[0]):
        s = starts[w]
        p1 = p0[w, 0]
        p2 = p0[w, 1]
        s11, s12, s21, s22 = 1.0, 0.0, 0.0, 1.0
        for i in range(length):
            k = s + i
            _store_sample(out, sens, w, i, p1, p2, s11, s12, s21, s22)
            if i == length - 1:
                break
            v = (x[k + 1] - x[k]) / dt
            for j in range(n_sub):
                f = (j + 0.5) / n_sub
                xvm = xv[k] + f * (xv[k + 1] - xv[k])
                xm = x[k] + f * (x[k + 1] - x[k])
                tm = t_start + (k + f) * dt
                fa = j / n_sub
                xva = xv[k] + fa * (xv[k + 1] - xv[k])
                xa = x[k] + fa * (x[k + 1] - x[k])
                d1, d2, a11, a12, a21, a22 = _chamber_rates(P, xva, xa, v, p1, p2, tm - 0.5 * h)
                pm1 = p1 + 0.5 * h * d1
                pm2 = p2 + 0.5 * h * d2
                d1, d2, a11, a12, a21, a22 = _chamber_rates(P, xvm, xm, v, pm1, pm2, tm)
                p1 += h * d1
                p2 += h * d2
                s11, s12, s21, s22 = _sensitivity_step(s11, s12, s21, s22, h, a11, a12, a21, a22)


@njit(cache=True)
def _line_rates(P, xv, x, v, p1, p2, pp1, pp2, t):
    """Chamber pressure rates behind the hoses: the hose flows ``(pp1 - p1)/R`` into chamber 1 and
    ``(p2 - pp2)/R`` out of chamber 2 in place of the valve's; and the rates' slopes d/dp1, d/dp2 with
    the ports at their quasi-static balance (they follow the chambers within ``R V_h / beta``, a few
    samples): the orifice's slope seen through the hose, ``q'/(1 - R q')`` (chamber 1) and
    ``q'/(1 + R q')`` (chamber 2). With the ports held fixed instead, a start offset would seem to
    die out at the hose's rate ``beta / (R V)`` (tens per second) while it persists."""
    r = P[IDX_LINE_R]
    v1, v2 = chamber_volumes(x, P)
    ql, c = leak_flow(p1, p2, P, t)
    be1, _ = effective_bulk_modulus(p1, P, t)
    be2, _ = effective_bulk_modulus(p2, P, t)
    _, _, _, _, dq1dp1, dq2dp2 = valve_flows(xv, pp1, pp2, P, t)
    s1 = dq1dp1 / (1.0 - r * dq1dp1)
    s2 = dq2dp2 / (1.0 + r * dq2dp2)
    d1 = be1 / v1 * ((pp1 - p1) / r - P[IDX_AREA1] * v - ql)
    d2 = be2 / v2 * (P[IDX_AREA2] * v - (p2 - pp2) / r + ql)
    return d1, d2, be1 / v1 * (s1 - c), be1 / v1 * c, be2 / v2 * c, be2 / v2 * (-s2 - c)


LINE_NEGLIGIBLE = 1e6
"""Hose resistance [Pa s/m^3] below which the balances replay no hose: its drop ``R q`` at full flow
(1e-4 m^3/s) is 100 Pa, a twentieth of the pressure sensors' noise; below it the hose replay's
substep count grows without bound (the chambers' coefficient ``(f - 1) / R`` loses its digits)."""
MAX_LINE_SUBSTEPS = 10000  # more substeps per sample than this: the hose replay refuses (raises)
LINE_STEP = 0.4  # the chambers' effective hose rate times a substep stays below this (explicit midpoint)


@njit(cache=True)
def _ramp_fraction(u):
    """How far a first-order lag of rate k has followed a ramp after a time T, as a fraction of the
    ramp (u = k T): ``1 - (1 - exp(-u)) / u`` (0 for a slow lag, 1 for a fast one)."""
    if u < 1e-6:
        return 0.5 * u
    return 1.0 - (1.0 - np.exp(-u)) / u


@njit(cache=True)
def _lag_to_ramp(y0, target0, target1, u):
    """A first-order lag's value after a time T (``u`` = rate times T) from ``y0``, its target moving
    linearly from ``target0`` to ``target1``: ``target1 - (target1 - target0) (1 - e^-u) / u +
    (y0 - target0) e^-u`` (exact)."""
    e = np.exp(-u)
    return target1 - (target1 - target0) * (1.0 - _ramp_fraction(u)) + (y0 - target0) * e


@njit(cache=True)
def _port_follow(P, xv, pp1, pp2, t, T):
    """The ports' rates of relaxation [1/s] and how far each port follows a change of its chamber's
    pressure within a time T [s]: the hose volume V_h charges at ``beta / V_h (1/R - q1')`` (port 1;
    ``1/R + q2'`` port 2, with q' the orifice's slope at the port), towards the quasi-static share
    ``1 / (1 - R q1')`` (``1 / (1 + R q2')``) of the chamber's change."""
    r = P[IDX_LINE_R]
    _, _, _, _, dq1, dq2 = valve_flows(xv, pp1, pp2, P, t)
    be, _ = effective_bulk_modulus(0.5 * (pp1 + pp2), P, t)
    k1 = be / P[IDX_LINE_V] * (1.0 / r - dq1)
    k2 = be / P[IDX_LINE_V] * (1.0 / r + dq2)
    return k1, k2, _ramp_fraction(k1 * T) / (1.0 - r * dq1), _ramp_fraction(k2 * T) / (1.0 + r * dq2)


@njit(cache=True)
def _line_substeps(P, xv, v1, v2, pp1, pp2, t, dt):
    """Substeps per sample of :func:`hydraulic_line_kernel`: the chambers see the hose through the
    coefficient ``(f - 1) / R`` (f: :func:`_port_follow`'s share over the half substep), from ``-1/R``
    (the port held: stiff for a short hose) to the orifice's slope seen through the hose (the port
    quasi-static: the valve's own stiffness); the rate ``beta / V`` times that coefficient times the
    substep stays below :data:`LINE_STEP`."""
    r = P[IDX_LINE_R]
    be, _ = effective_bulk_modulus(max(pp1, pp2), P, t)
    n = 1
    for _ in range(2):
        _, _, f1, f2 = _port_follow(P, xv, pp1, pp2, t, 0.5 * dt / n)
        lam = be * max(abs(f1 - 1.0) / v1, abs(f2 - 1.0) / v2) / r
        n = max(n, int(dt * lam / LINE_STEP) + 1)
    if n > MAX_LINE_SUBSTEPS:
        raise ValueError("hose replay: more than MAX_LINE_SUBSTEPS substeps per sample (resistance below LINE_NEGLIGIBLE?)")
    return n


@njit(cache=True, parallel=True)
def hydraulic_line_kernel(P, xv, x, t_start, dt, starts, length, p0, pp0, out, sens):
    """:func:`hydraulic_kernel` for chambers behind hoses (``line_resistance`` R, ``line_volume`` V_h):
    the state adds the two port pressures. Each substep is a split: the chambers fill through the hoses
    (midpoint rule); each port is a first-order lag (rate from :func:`_port_follow`) towards its
    quasi-static value (:func:`port_flows`: the orifice passes what the hose passes), which moves
    linearly over the substep as the chambers and the spool do (:func:`_lag_to_ramp`, exact), both at
    the midpoint the chambers' rates are taken at and at the substep's end (a port held fixed at the
    midpoint would cut the chambers' net flow by half the step's hose rate, a 10 % error at 1 kHz and
    these sizes, and take the valve's flow from the previous substep).
    Substeps: :func:`_line_substeps`. ``p0``: the chambers' start pressures, ``pp0``: the ports' (the
    sensors read the ports, so a window starts from what they read). ``out`` is what the sensors read:
    the ports. ``sens`` is the chambers' sensitivity to their start pressures (for the start
    correction)."""
    r = P[IDX_LINE_R]
    for w in prange(starts.shape[0]):
        s = starts[w]
        p1 = p0[w, 0]
        p2 = p0[w, 1]
        pp1 = pp0[w, 0]
        pp2 = pp0[w, 1]
        s11, s12, s21, s22 = 1.0, 0.0, 0.0, 1.0
        q1, q2, _, _, _, _ = port_flows(xv[s], p1, p2, P, t_start + s * dt)
        tq1 = p1 + r * q1  # the ports' quasi-static values at the present chamber pressures and spool
        tq2 = p2 - r * q2
        for i in range(length):
            k = s + i
            _store_sample(out, sens, w, i, pp1, pp2, s11, s12, s21, s22)
            if i == length - 1:
                break
            v = (x[k + 1] - x[k]) / dt
            v1, v2 = chamber_volumes(min(x[k], x[k + 1]), P)
            n_sub = _line_substeps(P, xv[k], v1, v2, pp1, pp2, t_start + k * dt, dt)
            h = dt / n_sub
            for j in range(n_sub):
                f0 = j / n_sub
                t = t_start + (k + f0) * dt
                xa = x[k] + f0 * (x[k + 1] - x[k])
                xva = xv[k] + f0 * (xv[k + 1] - xv[k])
                xvm = xv[k] + (f0 + 0.5 / n_sub) * (xv[k + 1] - xv[k])
                xve = xv[k] + (f0 + 1.0 / n_sub) * (xv[k + 1] - xv[k])
                k1, k2, _, _ = _port_follow(P, xva, pp1, pp2, t, 0.5 * h)
                d1, d2, a11, a12, a21, a22 = _line_rates(P, xva, xa, v, p1, p2, pp1, pp2, t)
                pm1 = p1 + 0.5 * h * d1
                pm2 = p2 + 0.5 * h * d2
                q1, q2, _, _, _, _ = port_flows(xvm, pm1, pm2, P, t + 0.5 * h)
                mp1 = _lag_to_ramp(pp1, tq1, pm1 + r * q1, 0.5 * h * k1)
                mp2 = _lag_to_ramp(pp2, tq2, pm2 - r * q2, 0.5 * h * k2)
                d1, d2, a11, a12, a21, a22 = _line_rates(P, xvm, xa + 0.5 * h * v, v, pm1, pm2, mp1, mp2,
                                                         t + 0.5 * h)
                p1 += h * d1
                p2 += h * d2
                s11, s12, s21, s22 = _sensitivity_step(s11, s12, s21, s22, h, a11, a12, a21, a22)
                # the ports follow their quasi-static values, which moved from tq to the new ones
                q1, q2, _, _, _, _ = port_flows(xve, p1, p2, P, t + h)
                e1 = p1 + r * q1
                e2 = p2 - r * q2
                pp1 = _lag_to_ramp(pp1, tq1, e1, h * k1)
                pp2 = _lag_to_ramp(pp2, tq2, e2, h * k2)
                tq1, tq2 = e1, e2


@njit(cache=True, parallel=True)
def window_residuals(meas, out, sens, gain, offset, noise, prior, res):
    """Measured minus predicted pressures per window, each window's initial (true) pressures
    corrected by generalised least squares on the window (linearised with ``sens``): the residual and
    the two sensitivity columns are whitened by each channel's noise model before the 2x2 normal
    equations are formed, as the chi-square statistics whiten them (with ordinary least squares
    under correlated noise the start correction would leave structure that a candidate could take
    up). ``noise[c] = (rho, theta, marginal, innovation)``: the channel's ARMA(1,1) innovations
    filter (:meth:`.noise.ChannelNoise.arma`; rho 0: white, innovation = marginal); ``prior[w, c]``: the
    inverse variance [1/Pa^2] of window w's start estimate of channel c. ``res`` (nw, L, 2) is written."""
    nw, L = out.shape[0], out.shape[1]
    for w in prange(nw):
        a11 = prior[w, 0]
        a22 = prior[w, 1]
        a12 = 0.0
        b1 = 0.0
        b2 = 0.0
        for c in range(2):
            rho, theta, marg, inn = noise[c, 0], noise[c, 1], noise[c, 2], noise[c, 3]
            er = 0.0
            e1 = 0.0
            e2 = 0.0
            pr = 0.0
            p1 = 0.0
            p2 = 0.0
            for i in range(L):
                r = meas[w, i, c] - (gain[c] * out[w, i, c] + offset[c])
                res[w, i, c] = r
                s1 = gain[c] * sens[w, i, c, 0]
                s2 = gain[c] * sens[w, i, c, 1]
                if i == 0:
                    er = r * inn / marg
                    e1 = s1 * inn / marg
                    e2 = s2 * inn / marg
                else:
                    er = r - rho * pr + theta * er
                    e1 = s1 - rho * p1 + theta * e1
                    e2 = s2 - rho * p2 + theta * e2
                pr, p1, p2 = r, s1, s2
                ww = 1.0 / (inn * inn)
                a11 += ww * e1 * e1
                a12 += ww * e1 * e2
                a22 += ww * e2 * e2
                b1 += ww * e1 * er
                b2 += ww * e2 * er
        det = a11 * a22 - a12 * a12
        d1 = (a22 * b1 - a12 * b2) / det
        d2 = (a11 * b2 - a12 * b1) / det
        for i in range(L):
            for c in range(2):
                res[w, i, c] -= gain[c] * (sens[w, i, c, 0] * d1 + sens[w, i, c, 1] * d2)


# ----------------------------------------------------------------------------- force balance

@njit(cache=True)
def _force_segment(P, x, v, speed, a, p1, p2, t_start, dt, k0, k1, z0, res, jac, zs):
    """One pass over samples k0..k1-1 (one segment): z along v from z0; residual and d res / d z0."""
    a1 = P[IDX_AREA1]
    a2 = P[IDX_AREA2]
    m = P[IDX_M]
    s0 = P[IDX_S0]
    s1 = P[IDX_S1]
    z = z0
    sz = 1.0
    for k in range(k0, k1):
        sc, _ = friction_scale(x[k], v[k], t_start + k * dt, P)
        a0, _ = coulomb_level(p1[k], p2[k], P)
        g = stribeck_g(v[k], a0 * sc, P[IDX_A1F] * sc, P[IDX_VS])
        av = speed[k]
        zd = v[k] - s0 * av * z / g
        ff = s0 * z + s1 * zd + viscous_coefficient(v[k], P, t_start + k * dt) * v[k]
        fk = P[IDX_KSPRING] * (x[k] - P[IDX_XSPRING])
        res[k] = p1[k] * a1 - p2[k] * a2 - m * P[IDX_G] - m * a[k] - ff - fk
        jac[k] = -(s0 - s1 * s0 * av / g) * sz
        zs[k] = z
        # exact step of z' = v - (s0 |v| / g) z with v held over the sample
        r = s0 * av / g
        if r * dt < 1e-12:
            z = z + v[k] * dt
        else:
            e = np.exp(-r * dt)
            zss = v[k] / r
            z = zss + (z - zss) * e
            sz = sz * e


@njit(cache=True)
def chambers_from_ports(P, x_v, pp1, pp2, out1, out2):
    """Chamber pressures [Pa] behind the hoses from the measured port pressures and spool, sample by
    sample: ``pp1 - R q1``, ``pp2 + R q2`` with :func:`port_flows`'s flows (the force balance reads the
    chambers)."""
    r = P[IDX_LINE_R]
    for k in range(pp1.shape[0]):
        q1, q2, _, _, _, _ = valve_flows(x_v[k], pp1[k], pp2[k], P, 0.0)
        out1[k] = pp1[k] - r * q1
        out2[k] = pp2[k] + r * q2


@njit(cache=True)
def chambers_behind_hoses(P, x, v, pp1, pp2, t_start, dt, c0, out1, out2):
    """Chamber pressures [Pa] behind the hoses from the measured port pressures, sample by sample: each
    chamber fills through its hose, ``p1' = beta/V1 ((pp1 - p1)/R - A1 v - q_leak)`` and
    ``p2' = beta/V2 (A2 v - (p2 - pp2)/R + q_leak)``, a stable lag of ``R V / beta`` (tens of ms)
    behind the port, integrated exactly over each sample (the port at the sample's midpoint). It needs
    no valve model, and it keeps the chambers' lag during a valve step, which the quasi-static drop
    (:func:`chambers_from_ports`) does not. ``x``, ``v``: piston position [m] and velocity [m/s];
    ``c0``: the chambers at the first sample; a port sample that is not finite (a spike left out)
    holds the previous one."""
    r = P[IDX_LINE_R]
    p1 = c0[0]
    p2 = c0[1]
    d1 = pp1[0]
    d2 = pp2[0]
    n = x.shape[0]
    for k in range(n):
        out1[k] = p1
        out2[k] = p2
        if k == n - 1:
            break
        t = t_start + k * dt
        if np.isfinite(pp1[k]) and np.isfinite(pp1[k + 1]):
            d1 = 0.5 * (pp1[k] + pp1[k + 1])
        if np.isfinite(pp2[k]) and np.isfinite(pp2[k + 1]):
            d2 = 0.5 * (pp2[k] + pp2[k + 1])
        v1, v2 = chamber_volumes(x[k], P)
        be1, _ = effective_bulk_modulus(p1, P, t)
        be2, _ = effective_bulk_modulus(p2, P, t)
        ql, _ = leak_flow(p1, p2, P, t)
        vk = 0.5 * (v[k] + v[k + 1])
        g1 = d1 - r * (P[IDX_AREA1] * vk + ql)
        g2 = d2 + r * (P[IDX_AREA2] * vk + ql)
        p1 = g1 + (p1 - g1) * np.exp(-dt * be1 / (v1 * r))
        p2 = g2 + (p2 - g2) * np.exp(-dt * be2 / (v2 * r))


def load_coupling_force(P, x, v, a, dt: float) -> np.ndarray:
    """What a load on a compliant coupling adds to a rigid model's force-balance residual, per sample
    [N]: ``m_L (a_L - a)``. The rigid model's residual is ``p1 A1 - p2 A2 - m g - m a - F_f``; the
    true piston carries ``m - m_L`` and feels the coupling force ``F_c = m_L (a_L + g)``, so the
    residual is ``m_L (a_L - a_p)`` (with ``a`` the model's piston acceleration standing for
    ``a_p``). The load is driven by the piston's position: ``x_L'' = w^2 (x - x_L) + 2 zeta w (v -
    v_L) - g`` integrated exactly for inputs linear over each sample (first-order hold) from its
    sagged rest at the first sample. A piston acceleration sampled at 1 kHz would not do: stick-slip
    puts content above the Nyquist frequency into it, and the coupling's resonance (gain
    ``1/(2 zeta)``, over 100 for light damping) amplifies any error there; the position carries the
    few tens of hertz that drive the load. ``x``, ``v``, ``a``: piston position [m], velocity [m/s],
    acceleration [m/s^2] per sample."""
    m_l = P[IDX_LOAD_M]
    if m_l <= 0.0:
        return np.zeros_like(x)
    w = 2.0 * np.pi * P[IDX_LOAD_F]
    c = 2.0 * P[IDX_LOAD_Z] * w
    phi, g1, g2 = _coupling_hold_matrices(float(w), float(c), float(dt))
    u = np.stack([x, v, np.full_like(x, P[IDX_G])], axis=1)
    xl = _first_order_hold(np.ascontiguousarray(phi), np.ascontiguousarray(g1 - g2), np.ascontiguousarray(g2),
                           np.ascontiguousarray(u), np.array([x[0] - P[IDX_G] / (w * w), v[0]]))
    a_l = w * w * (x - xl[:, 0]) + c * (v - xl[:, 1]) - P[IDX_G]
    return m_l * (a_l - a)


@functools.lru_cache(maxsize=256)
def _coupling_hold_matrices(w: float, c: float, dt: float):
    """The coupling's discrete first-order-hold matrices (phi, g1, g2) for ``x_L'' = w^2 (x - x_L) +
    c (v - v_L) - g`` over one sample ``dt`` (block matrix exponential); cached: a diagnosis asks for
    the same coupling hundreds of times (the load's frequency scan, the fits' Jacobians). Shared
    arrays: read them, never write them."""
    A = np.array([[0.0, 1.0], [-w * w, -c]])
    B = np.array([[0.0, 0.0, 0.0], [w * w, c, -1.0]])  # inputs (x, v, g)
    M = np.zeros((8, 8))
    M[:2, :2] = A * dt
    M[:2, 2:5] = B * dt
    M[2:5, 5:8] = np.eye(3)
    F = expm(M)
    phi, g1, g2 = F[:2, :2].copy(), F[:2, 2:5].copy(), F[:2, 5:8].copy()
    for arr in (phi, g1, g2):
        arr.flags.writeable = False  # a write would change every later caller's coupling
    return phi, g1, g2


@njit(cache=True)
def _first_order_hold(phi, g0, g1, u, s0):
    """States of ``s' = A s + B u`` at the samples, ``u`` linear over each sample: ``s[k+1] = phi s[k]
    + g0 u[k] + g1 u[k+1]`` (the discrete matrices from the block matrix exponential)."""
    n = u.shape[0]
    out = np.empty((n, 2))
    s1 = s0[0]
    s2 = s0[1]
    for k in range(n):
        out[k, 0] = s1
        out[k, 1] = s2
        if k == n - 1:
            break
        n1 = phi[0, 0] * s1 + phi[0, 1] * s2
        n2 = phi[1, 0] * s1 + phi[1, 1] * s2
        for j in range(u.shape[1]):
            n1 += g0[0, j] * u[k, j] + g1[0, j] * u[k + 1, j]
            n2 += g0[1, j] * u[k, j] + g1[1, j] * u[k + 1, j]
        s1 = n1
        s2 = n2
    return out


Z_STEP_TOL = 1e-9  # Gauss-Newton step on a segment's initial bristle state, of its range g/sigma0, counted as converged


@njit(cache=True, parallel=True)
def force_kernel(P, x, v, speed, a, p1, p2, t_start, dt, seg_start, seg_stop, n_iter, res, zs):
    """Force-balance residual [N] on the segments [seg_start[s], seg_stop[s]), each segment's initial
    bristle state fitted (Gauss-Newton, at most ``n_iter`` steps, from the quasi-static z of its first
    sample, until a step is below ``Z_STEP_TOL`` of the bristle's range: the residual is nearly linear in
    the initial state, and one step lands within 1e-12 N of eight on the generator's recordings);
    segments in parallel. Samples outside every segment are not written."""
    n_seg = seg_start.shape[0]
    jac = np.zeros(x.shape[0])
    for s in prange(n_seg):
        k0, k1 = seg_start[s], seg_stop[s]
        sc, _ = friction_scale(x[k0], v[k0], t_start + k0 * dt, P)
        a0, _ = coulomb_level(p1[k0], p2[k0], P)
        g = stribeck_g(v[k0], a0 * sc, P[IDX_A1F] * sc, P[IDX_VS])
        f = (p1[k0] * P[IDX_AREA1] - p2[k0] * P[IDX_AREA2] - P[IDX_M] * P[IDX_G]
             - P[IDX_KSPRING] * (x[k0] - P[IDX_XSPRING]) - (P[IDX_S1] + viscous_coefficient(v[k0], P, t_start + k0 * dt)) * v[k0])
        zmax = g / P[IDX_S0]
        z0 = min(max(f / P[IDX_S0], -zmax), zmax)
        _force_segment(P, x, v, speed, a, p1, p2, t_start, dt, k0, k1, z0, res, jac, zs)
        for it in range(n_iter):
            num = 0.0
            den = 0.0
            for k in range(k0, k1):
                num += jac[k] * res[k]
                den += jac[k] * jac[k]
            step = num / den if den > 0.0 else 0.0
            # converged (the residual is nearly linear in z0: one step usually lands): the residual in hand is final
            if abs(step) <= Z_STEP_TOL * zmax:
                break
            z0 -= step
            _force_segment(P, x, v, speed, a, p1, p2, t_start, dt, k0, k1, z0, res, jac, zs)


# ----------------------------------------------------------------------------- kinematics

SPEED_NOISE_FACTOR = 3.0  # |v| below this many velocity-noise stds: the piston (nearly) holds
CREEP_SPEED = 2e-3  # m/s: below it the piston creeps in presliding (transients of (sigma1+alpha2)/sigma0 ~ 0.3 s)


class Kinematics:
    """Smoothed position, velocity and acceleration of a (true) piston position series.

    The force balance's velocity ``vf``: where the piston (nearly) holds, position noise differentiated
    is most of the 31-sample velocity (0.1 mm/s at 5 um of noise), and in presliding the bristle
    damping turns it into force (sigma1 z' with z' ~ v: 1e4 N s/m x 0.03 mm/s over a 50 ms block is
    0.3 N, half the pressure noise's share), and the LuGre decay term ``sigma0 |v| z / g`` rectifies it
    (the estimated bristle deflection would relax by about 1 % per second of holding, the true one does
    not). Below ``SPEED_NOISE_FACTOR`` noise levels the force balance therefore uses a 101-sample
    velocity (a sixth of the noise), blended into the 31-sample one up to twice that level."""

    def __init__(self, y, dt: float, position_noise: float | None = None, lag: float = 0.0, order: int = 1,
                 x=None):
        """``y``: the measured position; ``lag``, ``order``: a sensor lag 1/(lag s + 1)^order undone on
        the smoothed derivatives (x = y + tau y' or y + 2 tau y' + tau^2 y'': the derivatives of a
        smoothed y, so no noise is amplified); ``x``: the per-sample true position for the hydraulic
        balance (default y)."""
        from .noise import white_noise_std

        y = np.asarray(y, float)
        self.x = np.ascontiguousarray(replay_position(y if x is None else x, dt), float)
        c1, c2 = (lag, 0.0) if order == 1 else (2.0 * lag, lag * lag)
        xs = savgol_filter(y, VELOCITY_WINDOW, 2)
        v = savgol_filter(y, VELOCITY_WINDOW, 2, deriv=1, delta=dt)
        a = savgol_filter(y, ACCEL_WINDOW, 2, deriv=2, delta=dt)
        slow = savgol_filter(y, HOLD_WINDOW, 2, deriv=1, delta=dt)
        # the lag undone on the smoothed signals, each correction from the smoothest derivative
        # available (the 61-sample acceleration: its noise times the bristle damping stays ~0.2 N)
        self.xs = xs + c1 * v + c2 * a
        self.v = v + c1 * a
        self.a = a
        slow = slow + c1 * a
        sx = white_noise_std(y) if position_noise is None else position_noise
        c = savgol_coeffs(VELOCITY_WINDOW, 2, deriv=1, delta=dt)
        self.velocity_noise = float(sx * np.sqrt(np.sum(c ** 2)))
        lim = max(SPEED_NOISE_FACTOR * self.velocity_noise, CREEP_SPEED)
        w = np.clip((np.abs(v) - lim) / lim, 0.0, 1.0)  # the blend from the measurement: same for every lag
        self.vf = np.ascontiguousarray(w * self.v + (1.0 - w) * slow)
        self.speed = np.abs(self.vf)


REPLAY_SMOOTHING = 21  # samples of the cubic smoother of the position the hydraulic replay integrates


def replay_position(x, dt: float) -> np.ndarray:
    """The position the hydraulic replay takes its volume change from: the measured (true) position
    smoothed (cubic, :data:`REPLAY_SMOOTHING` samples) in smooth motion, the samples themselves in a
    stick-slip burst (where only the increments are exact; blend as :func:`.sensors.position_from_lagged`).

    Why smoothed: the replay's volume change per sample is ``A dx``, so the position noise enters the
    pressure residual as ``beta A / V`` times it (about 100 Pa of white noise at 5 um), in proportion
    to ``beta``; judged against correlated pressure noise (whose innovations are small) that term
    pulls the calibration's ``beta`` low, an errors-in-variables bias (measured: beta 15 % low on a
    clean recording with AR(1) pressure noise of pole 0.95). Smoothed, the term is a fifth of it."""
    from .sensors import BURST_BLEND

    x = np.asarray(x, float)
    smooth = savgol_filter(x, REPLAY_SMOOTHING, 3)
    acc = np.abs(savgol_filter(x, 15, 2, deriv=2, delta=dt))
    w = np.clip((acc - BURST_BLEND) / BURST_BLEND, 0.0, 1.0)
    w = np.maximum(w, np.convolve(w, np.ones(REPLAY_SMOOTHING) / REPLAY_SMOOTHING, mode="same"))
    return w * x + (1.0 - w) * smooth


def burst_mask(x_p, dt: float, stroke: float) -> np.ndarray:
    """True where the force balance cannot be trusted: stick-slip bursts (large acceleration)
    with their smoothing reach, and near the end stops."""
    a_long = savgol_filter(x_p, 61, 2, deriv=2, delta=dt)
    a_short = savgol_filter(x_p, 15, 2, deriv=2, delta=dt)
    pad = np.ones(2 * BURST_PAD + 1, dtype=bool)
    bad = binary_dilation((np.abs(a_long) > BURST_ACCEL) | (np.abs(a_short) > BURST_ACCEL_SHORT), pad)
    bad |= (x_p < END_MARGIN) | (x_p > stroke - END_MARGIN)
    bad[:BURST_PAD] = True
    bad[-BURST_PAD:] = True
    return bad


def segment_bounds(seg: np.ndarray, n_seg: int) -> tuple[np.ndarray, np.ndarray]:
    """(start, stop) sample indices of each segment of a segment-id array (ids 0..n_seg-1, contiguous)."""
    idx = np.flatnonzero(seg >= 0)
    ids = seg[idx]
    starts = np.full(n_seg, -1, dtype=np.int64)
    stops = np.full(n_seg, -1, dtype=np.int64)
    first = np.r_[True, ids[1:] != ids[:-1]]
    last = np.r_[ids[1:] != ids[:-1], True]
    starts[ids[first]] = idx[first]
    stops[ids[last]] = idx[last] + 1
    return starts, stops


def segments(bad: np.ndarray, cuts=(), min_len: int = MIN_SEGMENT) -> tuple[np.ndarray, int]:
    """Segment id per sample (-1: left out) for the runs of good samples, also cut at ``cuts``
    (sample indices, e.g. the start of the validation span); runs shorter than ``min_len`` dropped."""
    good = ~bad
    n = good.size
    seg = -np.ones(n, dtype=np.int64)
    edge = np.zeros(n, dtype=bool)
    edge[0] = good[0]
    edge[1:] = good[1:] & ~good[:-1]
    for c in cuts:
        if 0 < c < n and good[c]:
            edge[c] = True
    starts = list(np.flatnonzero(edge))
    k = 0
    for i, s in enumerate(starts):
        e = starts[i + 1] if i + 1 < len(starts) else n
        run = np.flatnonzero(~good[s:e])
        stop = s + (run[0] if run.size else e - s)
        if stop - s >= min_len:
            seg[s:stop] = k
            k += 1
    return seg, k
