"""Adaptive stiff integrator for the plant (numba): Rodas3 with error control.

The plant is stiff: bristle damping puts a pole near -(sigma1+alpha2)/m
(-2.2e4 1/s at the default, -1.6e6 1/s at the top of the thesis' range) and
the valve poles sit near -2000 1/s. Past the LuGre passivity bound the
bristle damping also turns *negative* in the Stribeck region: at breakaway the
fast pole crosses zero and reaches +1e5..+4e5 1/s for tens of microseconds
while the piston tears loose (at sigma1 = 4e5 it then flies at up to 800 m/s
into an end stop: the model is not passive, see ``model.passivity``).

Each interval with the command held is integrated by the Rosenbrock method
Rodas3 (:func:`rodas3_step`: 4 stages, 2 new evaluations of f, order 3,
L-stable, stiffly accurate, embedded order 2) with the analytic Jacobian: one
factorisation of ``I - gamma h J`` per substep, using the plant's sparsity
(``structured_factor``), and four solves. A plant with a structural effect that changes that
sparsity or adds states (hoses, a compliant load, pressure-dependent friction:
``model.plant.plant_layout``) is factored densely instead (``dense_factor``, LU with partial
pivoting on 7 or 11 states); the workspace says which (``new_workspace``). The substep size follows the error
estimate, ``h_new = h min(4, max(0.2, 0.9 err^(-1/3)))``, carried from one
call to the next, down to ``H_MIN_FRACTION`` of the interval. (RODAS4, order
4 with 5 new f and 6 solves, was as accurate on the Radau grid and 30 %
slower on the default plant, where one substep per 1 ms control step is the
norm.) Three guards keep the estimate honest:

- ``det(I - gamma h J) <= 0`` rejects the substep: a real unstable mode faster
  than 1/(gamma h) (breakaway), which an L-stable step would damp instead of
  following while both of its embedded solutions agree;
- a substep that crosses an end stop (x_p = 0 or L, where the stop's damping
  switches on with a force jump) is cut to land on it, and the next one takes
  f and J on the side it moves to (one-sided derivative);
- the tolerances are tight on the mechanics (x_p 1e-12 m, v_p 3e-9 m/s, z
  1e-11 m, rtol 1e-7): a breakaway amplifies an error of the bristle state by
  about 1e4 into the position (measured), so that is where accuracy is bought;
  the linear, strongly damped valve states keep loose ones (they set the cost).

Accuracy against scipy Radau on the same equations: test_sim_radau_grid.

A failure is never silent: if the error test cannot be met above the minimum
substep, or the state turns non-finite, or the substep budget of one call is
spent, :func:`advance` returns a negative code, leaves ``y`` at the last
accepted substep and records the time and reason in the workspace
(:func:`failure_message`); the Python wrappers raise
:class:`~hydraulic_ros.exceptions.IntegrationError`.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..exceptions import IntegrationError
from ..model.parameters import IDX_L
from ..model.plant import (
    N_STATE, N_STATE_STRUCTURAL, STATE_NAMES, VP, XP, friction_power, plant_jacobian, plant_layout, plant_rhs, reference_jacobian,
)

@njit(cache=True, error_model="numpy")
def structured_factor(M, W):
    """Factor M = I - gamma h J using the plant's sparsity: the valve block is
    decoupled, the x_p and z rows are eliminated, leaving a 3x3 system in
    (v_p, p1, p2) whose inverse (row-major, 9 entries) goes to W[0, 0:7], W[1, 0:2]; the
    reciprocals of the valve block's determinant and of M[6, 6] to W[1, 2:4]. Returns det M.

    Pattern (row: nonzero columns): x_v: x_v, x_v'; x_v': x_v, x_v';
    x_p: x_p, v_p; v_p: x_p, v_p, p1, p2, z; p1, p2: x_v, x_p, v_p, p1, p2;
    z: v_p, z (see :func:`plant_jacobian`).

    Parameters
    ----------
    M : numpy.ndarray
        The 7 x 7 iteration matrix I - gamma h J (h [s], J in the state's units per second).
    W : numpy.ndarray
        Output (2 x 7 at least): the factor data.

    Returns
    -------
    float
        det M.
    """
    m23 = M[2, 3]
    r66 = 1.0 / M[6, 6]
    a00 = M[3, 3] - M[3, 2] * m23 - M[3, 6] * M[6, 3] * r66
    a01 = M[3, 4]
    a02 = M[3, 5]
    a10 = M[4, 3] - M[4, 2] * m23
    a11 = M[4, 4]
    a12 = M[4, 5]
    a20 = M[5, 3] - M[5, 2] * m23
    a21 = M[5, 4]
    a22 = M[5, 5]
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    inv = 1.0 / det
    w = W[0]
    w[0] = c00 * inv
    w[1] = (a02 * a21 - a01 * a22) * inv
    w[2] = (a01 * a12 - a02 * a11) * inv
    w[3] = c01 * inv
    w[4] = (a00 * a22 - a02 * a20) * inv
    w[5] = (a02 * a10 - a00 * a12) * inv
    w[6] = c02 * inv
    W[1, 0] = (a01 * a20 - a00 * a21) * inv
    W[1, 1] = (a00 * a11 - a01 * a10) * inv
    det_valve = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    W[1, 2] = 1.0 / det_valve
    W[1, 3] = r66
    # det M = det(valve block) * M[2, 2] (= 1) * M[6, 6] * det(reduced 3x3)
    return det_valve * M[6, 6] * det


@njit(cache=True, error_model="numpy")
def structured_solve(M, W, b):
    """Solve M k = b in place (b becomes k) with :func:`structured_factor`'s W.

    Parameters
    ----------
    M : numpy.ndarray
        The iteration matrix given to :func:`structured_factor`.
    W : numpy.ndarray
        Its factor data.
    b : numpy.ndarray
        Right-hand side (7), overwritten with the solution.
    """
    rdet = W[1, 2]
    k0 = (M[1, 1] * b[0] - M[0, 1] * b[1]) * rdet
    k1 = (M[0, 0] * b[1] - M[1, 0] * b[0]) * rdet
    r66 = W[1, 3]
    r0 = b[3] - M[3, 2] * b[2] - M[3, 6] * b[6] * r66
    r1 = b[4] - M[4, 0] * k0 - M[4, 2] * b[2]
    r2 = b[5] - M[5, 0] * k0 - M[5, 2] * b[2]
    w = W[0]
    k3 = w[0] * r0 + w[1] * r1 + w[2] * r2
    k4 = w[3] * r0 + w[4] * r1 + w[5] * r2
    k5 = w[6] * r0 + W[1, 0] * r1 + W[1, 1] * r2
    b[2] = b[2] - M[2, 3] * k3
    b[6] = (b[6] - M[6, 3] * k3) * r66
    b[0] = k0
    b[1] = k1
    b[3] = k3
    b[4] = k4
    b[5] = k5


@njit(cache=True, error_model="numpy")
def dense_factor(M, piv):
    """LU factorisation with partial pivoting of the n x n ``M`` in place (unit lower L below the
    diagonal, U on and above it; row k swapped with row ``piv[k]`` at step k). Returns det M (0 when
    a pivot vanishes).

    Parameters
    ----------
    M : numpy.ndarray
        n x n matrix, overwritten with its LU factors.
    piv : numpy.ndarray
        Output (n): pivot rows.

    Returns
    -------
    float
        det M.
    """
    n = M.shape[0]
    det = 1.0
    for k in range(n):
        p = k
        amax = abs(M[k, k])
        for i in range(k + 1, n):
            if abs(M[i, k]) > amax:
                amax = abs(M[i, k])
                p = i
        piv[k] = p
        if p != k:
            for j in range(n):
                tmp = M[k, j]
                M[k, j] = M[p, j]
                M[p, j] = tmp
            det = -det
        d = M[k, k]
        det *= d
        if d == 0.0:
            return 0.0
        for i in range(k + 1, n):
            lik = M[i, k] / d
            M[i, k] = lik
            if lik != 0.0:
                for j in range(k + 1, n):
                    M[i, j] -= lik * M[k, j]
    return det


@njit(cache=True, error_model="numpy")
def dense_solve(M, piv, b):
    """Solve M k = b in place (b becomes k) with :func:`dense_factor`'s LU and pivots.

    Parameters
    ----------
    M : numpy.ndarray
        LU factors of :func:`dense_factor`.
    piv : numpy.ndarray
        Its pivots.
    b : numpy.ndarray
        Right-hand side (n), overwritten with the solution.
    """
    n = M.shape[0]
    for k in range(n):
        p = int(piv[k])
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        acc = b[i]
        for j in range(i):
            acc -= M[i, j] * b[j]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= M[i, j] * b[j]
        b[i] = acc / M[i, i]


# error weights of the embedded estimate: absolute tolerances per state
# (x_v V, x_v' V/s, x_p m, v_p m/s, p1 Pa, p2 Pa, z m; structural layout: p1_port, p2_port Pa,
# x_L m, v_L m/s) and a relative one
ATOL = np.array([1e-4, 1.0, 1e-12, 3e-9, 1.0, 1.0, 1e-11])
ATOL_STRUCTURAL = np.array([1.0, 1.0, 1e-12, 3e-9])
RTOL = 1e-7
H_MIN_FRACTION = 1e-8  # smallest substep, as a fraction of the interval of one call
MAX_SUBSTEPS = 200000  # substep budget of one call (rejected ones included)

# workspace layout (one float64 array (WS_J + 2 n + 4, n) for n states):
WS_K = 0  # rows 0-3: stage increments K1..K4 (K4: the embedded error)
WS_YNEW = 5  # the substep's result
WS_YT = 6  # stage argument
WS_F0 = 7  # f(t, y) at the start of the step
WS_F = 8  # stage derivative
WS_INV = 9  # rows 9-10: reduced 3x3 inverse of structured_factor (dense: row 9 the pivots)
WS_J = 11  # rows 11 .. 11+n-1: Jacobian at the start of the step; rows 11+n .. 11+2n-1: the
# iteration matrix I - gamma h J (its LU when dense); then the last four rows:
WS_ATOL = -4  # absolute tolerances
WS_CTRL = -3  # settings and status (WC_* slots)
WS_ENERGY = -2  # friction energy account (WE_* slots)
WS_MODE = -1  # the plant layout the workspace was made for (WM_* slots)
WC_RTOL, WC_H, WC_T_FAIL, WC_REASON, WC_H_FAIL, WC_STEPS, WC_REJECTED = range(7)
WM_KIND = 0  # MODE_* below
MODE_REFERENCE, MODE_DENSE, MODE_STRUCTURAL = 0.0, 1.0, 2.0  # 7 states structured, 7 dense, 11 dense
# energy the friction has dissipated since the start [J] (trapezoid over accepted substeps of
# model.plant.friction_power), its running minimum, the last rate [W] and whether it is set
WE_DISSIPATED, WE_MIN, WE_RATE, WE_RATE_SET = range(4)
# failure codes returned by advance (and kept in WC_REASON)
FAIL_ERROR_TEST, FAIL_NONFINITE, FAIL_BUDGET = -1, -2, -3
FAILURE_TEXT = {
    FAIL_ERROR_TEST: "the error test could not be met above the minimum substep",
    FAIL_NONFINITE: "the state or its derivative became non-finite",
    FAIL_BUDGET: "the substep budget of one control step was spent",
}

R_GAMMA = 0.5  # Rodas3's gamma
REJECT_UNSTABLE = 1e300  # error value of a step whose det(I - gamma h J) < 0
STOP_LANDING = 1e-12  # m: a substep crossing an end stop must end at most this far past it


@njit(cache=True)
def new_workspace(rtol=RTOL, atol=ATOL, dense=False):
    """Scratch, tolerances and status for :func:`advance` (one per trajectory) of a plant with
    ``len(atol)`` states (7 or 11); ``dense``: factor the iteration matrix densely (a 7-state plant
    whose Jacobian leaves the structured pattern; 11 states always are; :func:`workspace_for`).

    Parameters
    ----------
    rtol : float, optional
        Relative tolerance [1].
    atol : numpy.ndarray, optional
        Absolute tolerance per state, in the state's SI unit (m, m/s, Pa, V, ...).
    dense : bool, optional
        Dense factorisation.

    Returns
    -------
    numpy.ndarray
        The workspace.
    """
    n = atol.shape[0]
    ws = np.zeros((WS_J + 2 * n + 4, n))
    for i in range(n):
        ws[WS_ATOL, i] = atol[i]
    ws[WS_CTRL, WC_RTOL] = rtol
    if n > N_STATE:
        ws[WS_MODE, WM_KIND] = MODE_STRUCTURAL
    elif dense:
        ws[WS_MODE, WM_KIND] = MODE_DENSE
    return ws


def workspace_for(params, rtol: float | None = None, atol=None) -> np.ndarray:
    """The :func:`new_workspace` of the plant ``params``: its state layout and factorisation
    (:func:`~hydraulic_ros.model.plant.plant_layout`), tolerances as :func:`tolerances`.

    Parameters
    ----------
    params : PlantParameters
        The plant.
    rtol : float, optional
        Relative tolerance [1] (None: ``RTOL``).
    atol : array_like, optional
        Absolute tolerances in the states' SI units (None: ``ATOL``).

    Returns
    -------
    numpy.ndarray
        The workspace.

    Raises
    ------
    ValueError
        If a tolerance is not finite and >= 0.
    """
    n, dense = plant_layout(params)
    return new_workspace(*tolerances(rtol, atol, n), dense)


@njit(cache=True, error_model="numpy")
def _stop_crossing(x0, x1, L):
    """Fraction of a substep from x0 to x1 to which it must be cut to land on an end stop
    (x_p = 0 or L, within ``STOP_LANDING``), or -1 (no crossing, or it landed). The end-stop force
    switches on or off there with a jump (its damping c_stop v_p); a substep across it carries an
    error proportional to the jump that an error estimate cannot resolve at any practical substep
    size. So the crossing substep is cut (linear interpolation of x_p, repeated until it lands)
    and the next one starts on the stop, with its derivative taken on the side it moves to
    (:func:`_one_sided_position`)."""
    for s in (0.0, L):
        d0 = x0 - s
        d1 = x1 - s
        side0 = d0 < 0.0 if s == 0.0 else d0 > 0.0  # stop active
        side1 = d1 < 0.0 if s == 0.0 else d1 > 0.0
        if side0 != side1 and abs(d0) > STOP_LANDING and abs(d1) > STOP_LANDING:
            return d0 / (d0 - d1)
    return -1.0


@njit(cache=True, error_model="numpy")
def _one_sided_position(x, v, L):
    """x_p at which to evaluate f and J at the start of a substep: on an end stop (within
    ``STOP_LANDING``) the position just past it in the direction of motion (the one-sided
    derivative of the motion that crosses it), else x itself."""
    for s in (0.0, L):
        if abs(x - s) <= STOP_LANDING and v != 0.0:
            return s + (2.0 * STOP_LANDING if v > 0.0 else -2.0 * STOP_LANDING)
    return x


def _make_stepper(n: int, dense: bool):
    """The Rodas3 step and :func:`advance` compiled for a plant of ``n`` states whose iteration
    matrix is factored densely (``dense``) or with the reference plant's sparsity. ``n`` and
    ``dense`` are compile-time constants of the closures (the reference plant's loops and workspace
    rows stay fixed-size, as fast as a 7-state-only integrator)."""
    m0 = WS_J + n  # first row of the iteration matrix

    @njit(cache=True, error_model="numpy")
    def factor(ws, gh):
        """M = I - gh J into the workspace (structured: the entries the structured factorisation
        reads, the plant's sparsity pattern; dense: all), factored; returns det M."""
        J = ws[WS_J:WS_J + n]
        M = ws[m0:m0 + n]
        if dense:
            for i in range(n):
                for j in range(n):
                    M[i, j] = -gh * J[i, j]
                M[i, i] += 1.0
            return dense_factor(M, ws[WS_INV])
        for i in range(n):
            M[i, i] = 1.0 - gh * J[i, i]
        for i, j in ((0, 1), (1, 0), (2, 3), (3, 2), (3, 4), (3, 5), (3, 6), (4, 0), (4, 2), (4, 3), (4, 5),
                     (5, 0), (5, 2), (5, 3), (5, 4), (6, 3)):
            M[i, j] = -gh * J[i, j]
        return structured_factor(M, ws[WS_INV:WS_INV + 2])

    @njit(cache=True, error_model="numpy")
    def solve(ws, b):
        if dense:
            dense_solve(ws[m0:m0 + n], ws[WS_INV], b)
        else:
            structured_solve(ws[m0:m0 + n], ws[WS_INV:WS_INV + 2], b)

    @njit(cache=True, error_model="numpy")
    def error_norm(y, ynew, e, atol, rtol):
        err = 0.0
        for i in range(n):
            sk = atol[i] + rtol * max(abs(y[i]), abs(ynew[i]))
            r = e[i] / sk
            err += r * r
        return np.sqrt(err / n)

    @njit(cache=True, error_model="numpy")
    def rodas3_step(t, y, u, h, P, ws, ynew):
        """One Rodas3 step of size h from (t, y) with u held (J and f(t, y) in ws); result in ynew.

        Rodas3 (Sandu et al., Atmospheric Environment 31(20), 1997; coefficients as in KPP's
        Rosenbrock integrator): 4 stages of which 2 need a new f, order 3, L-stable, stiffly
        accurate, embedded order 2, gamma = 1/2. In the form ``(I - gamma h J) K_i = gamma h (f(Y_i)
        + sum_j C_ij K_j / h)``, ``Y_2 = y``, ``Y_3 = y + 2 K_1``, ``Y_4 = Y_3 + K_3``, ``y_new = Y_4 +
        K_4``; K_4 is the error estimate. Returns its weighted RMS norm (``REJECT_UNSTABLE`` when
        det(I - gamma h J) <= 0). The plant is taken as autonomous over the step (df/dt = 0; only the
        time-dependent extensions: drift, ripple)."""
        gh = R_GAMMA * h
        if not (factor(ws, gh) > 0.0):
            return REJECT_UNSTABLE
        k1 = ws[WS_K]
        k2 = ws[WS_K + 1]
        k3 = ws[WS_K + 2]
        k4 = ws[WS_K + 3]
        yt = ws[WS_YT]
        f0 = ws[WS_F0]
        f = ws[WS_F]
        ih = 1.0 / h
        for i in range(n):
            k1[i] = gh * f0[i]
        solve(ws, k1)
        for i in range(n):
            k2[i] = gh * (f0[i] + 4.0 * k1[i] * ih)
        solve(ws, k2)
        for i in range(n):
            yt[i] = y[i] + 2.0 * k1[i]
        plant_rhs(t + h, yt, u, P, f)
        for i in range(n):
            k3[i] = gh * (f[i] + (k1[i] - k2[i]) * ih)
        solve(ws, k3)
        for i in range(n):
            yt[i] = y[i] + 2.0 * k1[i] + k3[i]
        plant_rhs(t + h, yt, u, P, f)
        for i in range(n):
            k4[i] = gh * (f[i] + (k1[i] - k2[i] - (8.0 / 3.0) * k3[i]) * ih)
        solve(ws, k4)
        for i in range(n):
            ynew[i] = yt[i] + k4[i]
        return error_norm(y, ynew, k4, ws[WS_ATOL], ws[WS_CTRL, WC_RTOL])

    @njit(cache=True, error_model="numpy")
    def advance(t, y, u, dt, n_sub, P, ws):
        """Advance y from t over dt with u held (in place).

        Rodas3 substeps of at most dt/n_sub, sized by the error controller
        ``h_new = h min(4, max(0.2, 0.9 err^(-1/3)))`` (the size proposed by the last
        accepted substep is carried in the workspace to the next call). A substep is
        rejected and retried smaller (same Jacobian) when its error estimate exceeds
        1 or is not finite, when ``det(I - gamma h J) <= 0`` (an unstable mode faster
        than 1/(gamma h), which the L-stable step would damp instead of following:
        breakaway past the LuGre passivity bound), and when it crosses an end stop
        (it is cut to land on it). Returns the number of accepted substeps (> 0), or a
        negative ``FAIL_*`` code; then y holds the last accepted state and the
        workspace the time (``WC_T_FAIL``) and substep (``WC_H_FAIL``) of the failure."""
        h_max = dt / n_sub
        h_min = dt * H_MIN_FRACTION
        ctrl = ws[WS_CTRL]
        energy = ws[WS_ENERGY]
        h = ctrl[WC_H]
        if not (h > 0.0) or h > h_max:
            h = h_max
        stroke = P[IDX_L]
        tt = 0.0
        steps = 0
        tried = 0
        ynew = ws[WS_YNEW]
        fresh = True
        while tt < dt * (1.0 - 1e-12):
            if fresh:
                ye = ws[WS_YT]  # start of the substep, on the side of an end stop it moves to
                for i in range(n):
                    ye[i] = y[i]
                ye[XP] = _one_sided_position(y[XP], y[VP], stroke)
                if dense:
                    plant_jacobian(t + tt, ye, u, P, ws[WS_J:WS_J + n])
                else:  # the structured layout: no structural terms (model.plant.plant_layout)
                    reference_jacobian(t + tt, ye, u, P, ws[WS_J:WS_J + n])
                plant_rhs(t + tt, ye, u, P, ws[WS_F0])
                fresh = False
            tried += 1
            last = tt + h >= dt * (1.0 - 1e-9)
            hs = dt - tt if last else h
            err = rodas3_step(t + tt, y, u, hs, P, ws, ynew)
            # a substep across an end stop is cut to land on it, whatever its error estimate said
            # (the estimate of a substep across the force jump means nothing)
            theta = _stop_crossing(y[XP], ynew[XP], stroke) if np.isfinite(ynew[XP]) else -1.0
            landing = theta >= 0.0
            ok = err <= 1.0 and not landing  # False for NaN too
            if landing:
                h = hs * min(theta, 0.999999)  # may go below h_min: it only places the end on the stop
            elif not ok and np.isfinite(err):
                h = hs * max(0.2, 0.9 * err ** (-1.0 / 3.0))
            elif not ok:
                h = hs * 0.25
            if not ok:
                fail = 0
                if h < h_min and not landing:
                    fail = FAIL_ERROR_TEST
                    for i in range(n):
                        if not np.isfinite(ynew[i]):
                            fail = FAIL_NONFINITE
                elif tried >= MAX_SUBSTEPS:
                    fail = FAIL_BUDGET
                if fail != 0:
                    ctrl[WC_T_FAIL] = t + tt
                    ctrl[WC_H_FAIL] = hs
                    ctrl[WC_REASON] = fail
                    return fail
                ctrl[WC_REJECTED] += 1
                continue
            if energy[WE_RATE_SET] == 0.0:
                energy[WE_RATE] = friction_power(t + tt, y, P)
                energy[WE_RATE_SET] = 1.0
            rate = friction_power(t + tt + hs, ynew, P)
            energy[WE_DISSIPATED] += 0.5 * hs * (energy[WE_RATE] + rate)
            energy[WE_RATE] = rate
            energy[WE_MIN] = min(energy[WE_MIN], energy[WE_DISSIPATED])
            for i in range(n):
                y[i] = ynew[i]
            tt += hs
            steps += 1
            fresh = True
            fac = 4.0 if err < 1e-6 else min(4.0, max(0.2, 0.9 * err ** (-1.0 / 3.0)))
            if not last or hs >= h:  # a step cut short to land on dt says nothing about the next size
                h = min(hs * fac, h_max)
        ctrl[WC_H] = h
        ctrl[WC_STEPS] += steps
        return steps

    return rodas3_step, advance


rodas3_reference, advance_reference = _make_stepper(N_STATE, False)
_, advance_dense = _make_stepper(N_STATE, True)
_, advance_structural = _make_stepper(N_STATE_STRUCTURAL, True)


@njit(cache=True, error_model="numpy")
def advance(t, y, u, dt, n_sub, P, ws):
    """Advance y from t over dt with u held (in place), with the stepper of the workspace's plant
    layout (:func:`new_workspace`): see the steppers' :func:`_make_stepper` ``advance``. Returns the
    number of accepted substeps (> 0), or a negative ``FAIL_*`` code (y then holds the last accepted
    state and the workspace the time and reason).

    Parameters
    ----------
    t : float
        Run time at the start [s].
    y : numpy.ndarray
        Plant state (SI units), advanced in place.
    u : float
        Valve command [V].
    dt : float
        Interval [s].
    n_sub : int
        Substeps to start with.
    P : numpy.ndarray
        Parameter array (``PlantParameters.to_array()``, SI units).
    ws : numpy.ndarray
        Workspace of the plant's layout.

    Returns
    -------
    int
        Accepted substeps, or a negative ``FAIL_*`` code.

    Raises
    ------
    ValueError
        If ``y`` and ``ws`` are made for different layouts.
    """
    if y.shape[0] != ws.shape[1]:
        raise ValueError("advance: the state and the workspace are made for different plant layouts")
    kind = ws[WS_MODE, WM_KIND]
    if kind == MODE_REFERENCE:
        return advance_reference(t, y, u, dt, n_sub, P, ws)
    if kind == MODE_DENSE:
        return advance_dense(t, y, u, dt, n_sub, P, ws)
    return advance_structural(t, y, u, dt, n_sub, P, ws)


@njit(cache=True)
def friction_dissipation(ws):
    """Energy the friction has dissipated since the workspace was made [J]: the work done against
    friction minus the change of the bristle storage sigma0 z^2/2 (negative: it released energy).

    Parameters
    ----------
    ws : numpy.ndarray
        The workspace.

    Returns
    -------
    float
        Dissipated energy [J].
    """
    return ws[WS_ENERGY, WE_DISSIPATED]


def failure_message(ws, y) -> str:
    """One line naming the time, substep, reason and state of a failed :func:`advance`.

    Parameters
    ----------
    ws : numpy.ndarray
        Workspace of the failed :func:`advance`.
    y : numpy.ndarray
        Last accepted state (SI units).

    Returns
    -------
    str
        The message (time [s], state in SI units).
    """
    ctrl = ws[WS_CTRL]
    state = ", ".join(f"{n}={v:.6g}" for n, v in zip(STATE_NAMES, y))
    reason = FAILURE_TEXT.get(int(ctrl[WC_REASON]), "unknown failure")
    return (f"simulation failed at t = {ctrl[WC_T_FAIL]:.6f} s: {reason} (substep {ctrl[WC_H_FAIL]:.3g} s, "
            f"rtol {ctrl[WC_RTOL]:g}); state {state}")


def integration_error(ws, y) -> IntegrationError:
    """The :class:`IntegrationError` of a failed :func:`advance` (time and last accepted state).

    Parameters
    ----------
    ws : numpy.ndarray
        Workspace of the failed :func:`advance`.
    y : numpy.ndarray
        Last accepted state (SI units).

    Returns
    -------
    IntegrationError
        With ``t`` [s] and ``state``.
    """
    t = float(ws[WS_CTRL, WC_T_FAIL])
    return IntegrationError(failure_message(ws, y), t=t, state=np.array(y, dtype=float))


def integrator_stats(ws) -> dict:
    """Accepted and rejected substeps so far (``substeps``, ``rejected_substeps``), the energy the
    friction dissipated (``friction_dissipated_j``) and its minimum over the run
    (``friction_dissipated_min_j``, < 0: the friction released energy) [J].

    Parameters
    ----------
    ws : numpy.ndarray
        The workspace.

    Returns
    -------
    dict
        The counts and energies [J].
    """
    ctrl = ws[WS_CTRL]
    energy = ws[WS_ENERGY]
    return {"substeps": int(ctrl[WC_STEPS]), "rejected_substeps": int(ctrl[WC_REJECTED]),
            "friction_dissipated_j": float(energy[WE_DISSIPATED]),
            "friction_dissipated_min_j": float(energy[WE_MIN])}


def tolerances(rtol: float | None = None, atol=None, n: int = N_STATE) -> tuple[float, np.ndarray]:
    """Validated (rtol, atol[n]) for :func:`new_workspace` of a plant with ``n`` states (7 or 11);
    None keeps the defaults. A 7-entry ``atol`` for an 11-state plant is completed with
    :data:`ATOL_STRUCTURAL`.

    Parameters
    ----------
    rtol : float, optional
        Relative tolerance [1].
    atol : array_like, optional
        Absolute tolerances in the states' SI units (a scalar, 7 or ``n`` entries).
    n : int, optional
        Number of states.

    Returns
    -------
    tuple
        (rtol [1], atol (n,) [state units]).

    Raises
    ------
    ValueError
        If a tolerance is not finite and >= 0, or ``atol`` does not broadcast to ``n`` entries.
    """
    r = RTOL if rtol is None else float(rtol)
    full = np.concatenate([ATOL, ATOL_STRUCTURAL])[:n]
    if atol is None:
        a = full
    else:
        a = np.asarray(atol, dtype=float)
        if a.ndim == 1 and a.shape[0] == N_STATE and n > N_STATE:
            a = np.concatenate([a, ATOL_STRUCTURAL])
        a = np.broadcast_to(a, (n,)).copy()
    if not (np.isfinite(r) and r >= 0.0) or not (np.all(np.isfinite(a)) and np.all(a >= 0.0)):
        raise ValueError(f"integrator tolerances must be finite and >= 0 (rtol {r!r}, atol {a.tolist()!r})")
    return r, a


class PlantSimulator:
    """Stateful plant for step-by-step use (plant_sim node, device emulator).

    ``sim = PlantSimulator(params, position=0.05); sim.step(u, 1e-3)`` advances
    the true state with the command held; ``sim.state`` is the 7-vector
    ``(x_v, x_v', x_p, v_p, p1, p2, z)``, or the 11-vector with the port pressures and the load
    of a structural plant (``model.plant.plant_layout``; :meth:`sensor_pressures` are the pressures
    the sensors see). A valve transport delay in the
    parameters is applied to the command history here. ``rtol``/``atol`` set the
    error test (defaults ``RTOL``, ``ATOL``). :meth:`step` raises
    :class:`~hydraulic_ros.exceptions.IntegrationError` when the step cannot be
    computed to that tolerance: the error carries the last accepted substep
    (``error.state`` at ``error.t``), and the simulator itself is rolled back to
    the start of the failed step (``sim.t``, ``sim.state`` unchanged), so no
    part of an uncomputable step is ever used. A caller may then try another
    command from there (plant_sim retries with the valve at 0 V).
    """

    def __init__(self, params, position: float = 0.0, state=None, n_sub: int = 1, t0: float = 0.0,
                 rtol: float | None = None, atol=None):
        from ..model.plant import rest_state, state_in_layout

        self.params = params
        self.P = params.to_array()
        self.state = state_in_layout(params, state) if state is not None else rest_state(params, position)
        self.t = float(t0)
        self.n_sub = int(n_sub)
        self._tolerances = (rtol, atol)
        self._ws = workspace_for(params, rtol, atol)
        self._delay = float(params["valve_delay"])
        self._u_hist: list[tuple[float, float]] = []

    def set_parameters(self, params, u_held: float = 0.0) -> None:
        """Run-time parameter change (plant_sim): ``params`` from the next :meth:`step` on, state kept.
        A changed ``valve_delay`` takes effect at once; where no command history was kept (the delay
        was 0), the command held before the change (``u_held``) fills the delay line. A change of the
        state layout (a hose or a compliant load switched on or off) carries the state over
        (``model.plant.state_in_layout``: new slots at equilibrium) with a new integrator workspace."""
        from ..model.plant import state_in_layout

        if plant_layout(params) != plant_layout(self.params):
            self.state = state_in_layout(params, self.state)
            self._ws = workspace_for(params, *self._tolerances)
        self.params, self.P = params, params.to_array()
        self._delay = float(params["valve_delay"])
        if self._delay > 0.0 and not self._u_hist:
            self._u_hist.append((float("-inf"), float(u_held)))

    def sensor_pressures(self) -> tuple[float, float]:
        """The true pressures at the pressure sensors [Pa]: the valve ports' behind a hose
        (``line_resistance`` > 0), else the chambers'."""
        from ..model.plant import pressure_sensor_slots

        i1, i2 = pressure_sensor_slots(self.P, self.state.shape[0])
        return float(self.state[i1]), float(self.state[i2])

    def step(self, u: float, dt: float) -> np.ndarray:
        """Advance the plant by one sample with the valve command held.

        Parameters
        ----------
        u : float
            Valve command [V] (a non-finite command is taken as 0 V); with ``valve_delay`` > 0 the
            command in force is the one given ``valve_delay`` [s] earlier.
        dt : float
            Sample interval [s].

        Returns
        -------
        numpy.ndarray
            The plant state after the step (SI units, the layout of ``model.plant``; the simulator's own
            array, not a copy).

        Raises
        ------
        IntegrationError
            If the integrator cannot meet its tolerance; the failed step is not taken.
        """
        u = float(u)
        if not np.isfinite(u):
            u = 0.0
        if self._delay > 0.0:
            self._u_hist.append((self.t, u))
            # command in force at t - delay (held between samples)
            t_eff = self.t - self._delay
            u_eff = 0.0
            for ts, us in self._u_hist:
                if ts <= t_eff + 1e-12:
                    u_eff = us
                else:
                    break
            while len(self._u_hist) > 2 and self._u_hist[1][0] <= t_eff:
                self._u_hist.pop(0)
            u = u_eff
        start = self.state.copy()
        if advance(self.t, self.state, u, float(dt), self.n_sub, self.P, self._ws) < 0:
            err = integration_error(self._ws, self.state)
            self.state[:] = start  # the failed step is not taken
            if self._delay > 0.0:
                self._u_hist.pop()
            raise err
        self.t += dt
        return self.state
