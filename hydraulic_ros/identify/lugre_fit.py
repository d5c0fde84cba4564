"""LuGre parameters from open-loop recordings by the momentum balance (thesis ch. V, eq. 5.4-5.7).

The friction is known at every sample from the measurements:
``F_f = p1 A1 - p2 A2 - m g - m x''`` (eq. 3.30). Differentiating the LVDT
twice is what fails on a stick-slipping rig: a slip at 1.1 V moves the piston
by tens of mm in two or three 1 ms samples, and ``m x''`` is then unresolved by
any derivative filter. The balance is therefore integrated over short windows
``[t_a, t_b]`` whose ends lie where the velocity *is* resolved (the ICI
velocity's window there is long, :mod:`.kinematics`):

    integral (p1 A1 - p2 A2 - m g) dt - m (v_b - v_a)
        = sigma0 integral z dt + sigma1 (z_b - z_a) + alpha2 (x_b - x_a)      (eq. 5.7 integrated)

The right side needs no velocity derivative either: ``integral sigma1 z' dt``
is ``sigma1`` times the change of the bristle state, which is integrated along
the measured motion with eq. 5.5 (exact exponential update with the velocity
of each 1 ms step, :func:`hydraulic_ros.model.friction.lugre_z_step`; the
velocity only enters through the Stribeck function ``g(v)`` and the step
lengths). The remaining velocity term ``m (v_b - v_a)`` is divided by the
window length (20 ms): 1 mm/s of velocity error is 0.025 N.

Parameters are found by bounded nonlinear least squares on the logarithms
(``scipy.optimize.least_squares``), each window weighted by its noise
(pressure-force noise integrated over the window, plus the inertia term's
velocity noise) and through a soft-L1 loss against the few windows that span
an unresolved slip; the steady blocks, validated by the classification, keep
a quadratic loss. After a first solution every recording's windows are scaled
by their own robust residual scale (``max(1, 1.4826 median |r|)``) and the fit
is repeated: a recording whose slips the 1 kHz samples cannot follow (a
bristle-mass resonance near the Nyquist frequency) weighs less. A recording
the model misses by more than ``MISFIT_LIMIT`` noise stds in the median window
leaves the dynamic fit (its steady blocks stay): on a plant with
sigma0 = 1e6 N/m (sqrt(sigma0/m)/2 pi = 225 Hz) the slips last one or two
samples and the bristle state integrated along 1 kHz samples is wrong after
every slip, so the whole stick phase between slips is mis-modelled (scale 5-21
for its stick-slip and breakaway recordings, with the true parameters too, and
even with the true velocity at every sample), and, only down-weighted, they
still pulled alpha1 up by 0.7-0.9 % and so alpha2 by 6-9 % through the profile;
on the shared set and the thesis rig every recording's scale is below 2.3.

The steady-sliding blocks (:mod:`.friction_segments`) pin ``alpha0`` and
``alpha2``: given ``alpha1`` and ``v_s`` the static map eq. 5.12 is linear in
them, so they are solved by weighted linear least squares inside every
evaluation (a profile fit), and the dynamic windows of the other segments
determine ``alpha1, v_s, sigma0, sigma1`` (the steady blocks stay in the
residuals: below a few ``v_s`` they inform ``alpha1`` and ``v_s`` too). Without
steady sliding at two or more velocities all six are fitted jointly to the
dynamic windows and any steady blocks.

Intervals (:meth:`FrictionProblem.intervals`): jackknife over recordings
(leave one recording out, refit warm-started): the recordings are the
independent experiments, while the windows within one recording share their
velocity-estimation and model errors, so the i.i.d. Jacobian interval would be
far too narrow. Added in quadrature: the static part's own noise propagated
(delta method) and the spread of the estimates over the analysis choices
(window 10/40 ms instead of 20 ms, local-cubic instead of local-linear
velocity), which measures the velocity-estimation error the jackknife cannot
see because it is common to all recordings.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numba import njit
from scipy.optimize import least_squares

from ..model.friction import lugre_z_step, stribeck_g
from .common import IdentificationError
from .friction_segments import DYNAMIC_LABELS, RecordingSignals

NAMES = ("alpha0", "alpha1", "alpha2", "v_s", "sigma0", "sigma1")
UNITS = ("N", "N", "N s/m", "m/s", "N/m", "N s/m")
I_A0, I_A1, I_A2, I_VS, I_S0, I_S1 = range(6)
#: physical bounds of the search (a solution at one of them is not identified)
LOWER = np.array([1e-2, 1e-2, 1e-1, 1e-5, 1e2, 1e0])
UPPER = np.array([1e4, 1e5, 1e6, 1.0, 1e9, 1e8])
#: momentum-window length [s]
WINDOW_S = 0.02
#: ratio (inertia-term noise)/(force-integral noise) allowed at a window end
END_NOISE_RATIO = 0.3
#: soft-L1 scale of the residuals [noise stds]
LOSS_SCALE = 3.0
#: a recording whose windows the model misses by more than this at the first solution (robust residual scale,
#: noise stds) is one the LuGre model on its samples cannot follow: its windows leave the fit
MISFIT_LIMIT = 4.0


@njit(cache=True, error_model="numpy")
def window_friction_integrals(v_mid, dt, z0, bounds, x_int, alpha0, alpha1, alpha2, v_s, sigma0, sigma1):
    """Integral of the LuGre force eq. 5.7 over each window ``[bounds[i], bounds[i+1]]`` [N s]:
    ``sigma0 int z dt + sigma1 (z_b - z_a) + alpha2 (x_b - x_a)``, z along eq. 5.5 (trapezoidal int z dt).

    Parameters
    ----------
    v_mid : numpy.ndarray
        Velocity per sample interval [m/s].
    dt : float
        Sample interval [s].
    z0 : float
        Bristle deflection at the start [m].
    bounds : numpy.ndarray
        Window boundaries [sample indices].
    x_int : numpy.ndarray
        Position travelled per sample [m].
    alpha0, alpha1 : float
        Coulomb and Stribeck levels [N].
    alpha2 : float
        Viscous coefficient [N s/m].
    v_s : float
        Stribeck velocity [m/s].
    sigma0 : float
        Bristle stiffness [N/m].
    sigma1 : float
        Bristle damping [N s/m].

    Returns
    -------
    numpy.ndarray
        Integral per window [N s].
    """
    m = bounds.shape[0] - 1
    out = np.empty(m)
    z = z0
    k = 0
    for i in range(m):
        a = bounds[i]
        b = bounds[i + 1]
        while k < a:  # samples before the first window
            g = stribeck_g(v_mid[k], alpha0, alpha1, v_s)
            z = lugre_z_step(z, v_mid[k], dt, sigma0, g)
            k += 1
        za = z
        iz = 0.0
        while k < b:
            g = stribeck_g(v_mid[k], alpha0, alpha1, v_s)
            zn = lugre_z_step(z, v_mid[k], dt, sigma0, g)
            iz += 0.5 * (z + zn) * dt
            z = zn
            k += 1
        out[i] = sigma0 * iz + sigma1 * (z - za) + alpha2 * (x_int[b] - x_int[a])
    return out


def soft_l1_residual(r, c):
    """Residuals ``rt`` with ``rt^2 = 2 c^2 (sqrt(1 + (r/c)^2) - 1)``: the soft-L1 loss applied to ``r`` alone
    (quadratic below ``c``, linear above), so the windows that span an unresolved slip lose their grip while
    the steady blocks keep their full weight.

    Parameters
    ----------
    r : array_like
        Residuals [1].
    c : float
        Scale where the loss turns linear [1].

    Returns
    -------
    numpy.ndarray
        Transformed residuals [1].
    """
    r = np.asarray(r, float)
    return np.sign(r) * c * np.sqrt(2.0 * (np.sqrt(1.0 + (r / c) ** 2) - 1.0))


@dataclass
class MomentumWindows:
    """The integrated momentum balance of one recording over its dynamic windows."""

    source: str
    dt: float
    v_mid: np.ndarray       # velocity of each step (n-1) [m/s]
    x_int: np.ndarray       # integral of v [m] at every sample
    bounds: np.ndarray      # window boundaries (sample indices), windows = consecutive pairs
    use: np.ndarray         # window used in the fit
    measured: np.ndarray    # integral (p1A1 - p2A2 - mg) dt - m dv over each window [N s]
    sigma: np.ndarray       # its noise std [N s]
    start_force: float      # mean driving force over the first 50 ms [N]
    start_velocity: float   # velocity at the start [m/s]
    rest_at_start: bool
    scale: float = 1.0      # residual scale of this recording (>= 1: how well the model can follow it)
    left_out: bool = False  # scale above MISFIT_LIMIT: the model cannot follow this recording, no residuals

    def initial_bristle(self, th) -> float:
        """z(0): at rest the bristles carry the net force (eq. 5.7 with v = 0), clipped to g(0)/sigma0;
        sliding, their steady deflection g(v) sgn(v)/sigma0."""
        g0 = th[I_A0] + th[I_A1]
        if self.rest_at_start:
            return float(np.clip(self.start_force, -g0, g0)) / th[I_S0]
        g = stribeck_g(self.start_velocity, th[I_A0], th[I_A1], th[I_VS])
        return float(np.sign(self.start_velocity) * g / th[I_S0])

    def model(self, th) -> np.ndarray:
        """Right side of the integrated balance over every window [N s]."""
        a0, a1, a2, vs, s0, s1 = (float(x) for x in th)
        return window_friction_integrals(self.v_mid, self.dt, self.initial_bristle(th), self.bounds, self.x_int,
                                         a0, a1, a2, vs, s0, s1)

    def residual(self, th) -> np.ndarray:
        """Window residuals in noise stds, divided by the recording's residual scale (none when left out)."""
        if self.left_out:
            return np.zeros(0)
        return ((self.model(th) - self.measured) / (self.sigma * self.scale))[self.use]

    @property
    def n_used(self) -> int:
        """Number of windows entering the fit (0 when the recording is left out)."""
        return 0 if self.left_out else int(np.sum(self.use))


def momentum_windows(sig: RecordingSignals, segments, window_s: float = WINDOW_S, d_ps: float = 0.0):
    """Windows of the integrated balance over the dynamic segments (transient, pre-sliding, stick-slip).

    Parameters
    ----------
    sig : RecordingSignals
        The recording's signals.
    segments : list of FrictionSegment
        Its labelled segments.
    window_s : float, optional
        Window length [s].
    d_ps : float, optional
        Pre-sliding distance [m]: a recording that starts moving uses windows only after 3 of it.

    Returns
    -------
    MomentumWindows
        The windows, measured integrals [N s] and their noise [N s].
    """
    dt = sig.dt
    n = sig.t.size
    v = sig.velocity.v
    nT = max(int(round(window_s / dt)), 2)
    f_noise = sig.force_noise * np.sqrt(nT) * dt
    good = sig.velocity.v_std * sig.mass <= END_NOISE_RATIO * f_noise
    bounds = [0]
    k = nT
    while k < n:
        if good[k]:
            bounds.append(k)
            k += nT
        else:
            k += 1
    b = np.asarray(bounds, dtype=np.int64)
    if b.size < 2:
        return None
    v_mid = 0.5 * (v[1:] + v[:-1])
    x_int = np.concatenate(([0.0], np.cumsum(v_mid) * dt))
    f = sig.force
    cf = np.concatenate(([0.0], np.cumsum(0.5 * (f[1:] + f[:-1])))) * dt
    measured = cf[b[1:]] - cf[b[:-1]] - sig.mass * (v[b[1:]] - v[b[:-1]])
    nw = np.diff(b)
    sigma = np.sqrt((sig.force_noise * dt) ** 2 * nw + sig.mass ** 2 * (sig.velocity.v_std[b[1:]] ** 2 +
                                                                            sig.velocity.v_std[b[:-1]] ** 2))
    dyn = np.zeros(n, bool)
    for s in segments:
        if s.label in DYNAMIC_LABELS:
            dyn[s.i0:s.i1 + 1] = True
    # a window is used when all its samples belong to dynamic segments
    cd = np.concatenate(([0], np.cumsum(~dyn)))
    use = (cd[b[1:] + 1] - cd[b[:-1]]) == 0
    k50 = min(max(int(round(0.05 / dt)), 1), n - 1)
    v0 = float(np.mean(v[:k50]))
    # at rest at the start: the first segment is "at rest", or the first 50 ms move less than the noise allows
    rest = bool(segments and segments[0].label == "at rest" and segments[0].i0 == 0) or \
        abs(x_int[k50]) < max(20.0 * sig.velocity.noise_x, 2e-5)
    if not rest and d_ps > 0:  # started while moving: z(0) is only known once the bristles have saturated
        travel = x_int * np.sign(v0)
        use &= travel[b[:-1]] >= 3.0 * d_ps
    return MomentumWindows(sig.source, dt, v_mid, x_int, b, use, measured, sigma,
                           float(np.mean(f[:max(int(0.05 / dt), 1)])), v0, bool(rest))


@dataclass
class SteadyBlocks:
    """Points of the static map: velocity [m/s], friction [N], its std [N], recording index."""

    velocity: np.ndarray
    friction: np.ndarray
    se: np.ndarray
    group: np.ndarray

    @classmethod
    def from_segments(cls, segments_per_recording):
        """Map points of the steady segments of several recordings.

        Parameters
        ----------
        segments_per_recording : sequence of list of FrictionSegment
            Segments of each recording; the recording index becomes ``group``.

        Returns
        -------
        SteadyBlocks
            Velocity [m/s], friction [N] and its std [N] of every steady block (empty when there is none).
        """
        rows = [(b[2], b[3], b[4], g) for g, segs in enumerate(segments_per_recording) for s in segs
                if s.label == "steady" for b in s.blocks]
        if not rows:
            return cls(np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0, int))
        a = np.array(rows, float)
        return cls(a[:, 0], a[:, 1], a[:, 2], a[:, 3].astype(int))

    def subset(self, keep_groups) -> "SteadyBlocks":
        """The blocks of the recordings (``group`` indices) in ``keep_groups``."""
        m = np.isin(self.group, list(keep_groups))
        return SteadyBlocks(self.velocity[m], self.friction[m], self.se[m], self.group[m])

    @property
    def n(self) -> int:
        """Number of map points."""
        return int(self.velocity.size)

    def stribeck_part(self, a1, vs):
        """Stribeck term of eq. 5.12 at the blocks' velocities.

        Parameters
        ----------
        a1 : float
            alpha1 [N].
        vs : float
            Stribeck velocity v_s [m/s].

        Returns
        -------
        numpy.ndarray
            ``alpha1 exp(-(v/v_s)^2) sgn(v)`` [N].
        """
        return a1 * np.exp(-(self.velocity / vs) ** 2) * np.sign(self.velocity)

    def linear_fit(self, a1, vs):
        """(alpha0, alpha2), covariance, chi2/dof of eq. 5.12 with alpha1, v_s given (weighted linear LSQ)."""
        X = np.column_stack([np.sign(self.velocity), self.velocity]) / self.se[:, None]
        y = (self.friction - self.stribeck_part(a1, vs)) / self.se
        coef, *_ = np.linalg.lstsq(X, y, rcond=None)
        r = y - X @ coef
        dof = max(self.n - 2, 1)
        chi2 = float(r @ r) / dof
        cov = np.linalg.pinv(X.T @ X) * max(chi2, 1.0)
        return coef, cov, chi2

    def residual(self, th):
        """Map residuals of eq. 5.12 in the blocks' standard errors.

        Parameters
        ----------
        th : array_like
            Parameter vector in ``NAMES`` order (alpha0, alpha1 [N], alpha2 [N s/m], v_s [m/s], sigma0 [N/m], sigma1 [N s/m]).

        Returns
        -------
        numpy.ndarray
            ``(model - friction) / se`` per block [1].
        """
        model = th[I_A0] * np.sign(self.velocity) + th[I_A2] * self.velocity + self.stribeck_part(th[I_A1], th[I_VS])
        return (model - self.friction) / self.se


class FrictionProblem:
    """The least-squares problem: which parameters are free, fixed or profiled from the steady blocks.

    Parameters
    ----------
    windows : list of MomentumWindows
        One per recording (``None`` entries allowed: nothing usable).
    blocks : SteadyBlocks
    free : sequence of int
        Indices (NAMES) fitted by nonlinear least squares.
    fixed : ndarray
        Full parameter vector supplying every parameter that is neither free nor profiled.
    profile_static : bool
        Solve alpha0, alpha2 from the steady blocks inside every evaluation.
    """

    def __init__(self, windows, blocks: SteadyBlocks, free, fixed, profile_static: bool):
        self.windows = windows
        self.blocks = blocks
        self.free = list(free)
        self.fixed = np.asarray(fixed, float).copy()
        self.profile_static = profile_static

    def theta(self, q) -> np.ndarray:
        """Full parameter vector of the log-parameters ``q``.

        Parameters
        ----------
        q : array_like
            Natural logarithms of the free parameters (of their SI values).

        Returns
        -------
        numpy.ndarray
            Parameter vector in ``NAMES`` order (SI units): free ones ``exp(q)``, fixed ones from
            ``fixed``, alpha0 [N] and alpha2 [N s/m] profiled from the blocks when ``profile_static``.
        """
        th = self.fixed.copy()
        th[self.free] = np.exp(q)
        if self.profile_static:
            coef, _, _ = self.blocks.linear_fit(th[I_A1], th[I_VS])
            th[I_A0] = max(coef[0], LOWER[I_A0])
            th[I_A2] = max(coef[1], LOWER[I_A2])
        return th

    def residual(self, q, groups=None) -> np.ndarray:
        """Stacked residuals [1] of the momentum windows and the steady blocks (non-finite ones set to 1e6).

        Parameters
        ----------
        q : array_like
            Log-parameters, as for :meth:`theta`.
        groups : collection of int, optional
            Recording indices whose windows enter (None: all).

        Returns
        -------
        numpy.ndarray
            Residuals in noise standard deviations.
        """
        th = self.theta(q)
        parts = [self.dynamic_residual(th, groups)]
        if self.blocks.n:  # profiled: alpha0, alpha2 fit them best, and the low-velocity ones still inform alpha1, v_s
            parts.append(self.blocks.residual(th))
        r = np.concatenate(parts)
        if not np.all(np.isfinite(r)):
            r = np.where(np.isfinite(r), r, 1e6)
        return r

    def solve(self, q0, groups=None, max_nfev=None):
        """Bounded least squares over the log-parameters (``LOWER``/``UPPER`` in SI units).

        Parameters
        ----------
        q0 : array_like
            Starting log-parameters (clipped into the bounds).
        groups : collection of int, optional
            Recording indices whose windows enter (None: all).
        max_nfev : int, optional
            Limit of residual evaluations (None: scipy's default).

        Returns
        -------
        scipy.optimize.OptimizeResult
            ``x`` are the fitted log-parameters; pass them to :meth:`theta`.
        """
        lb = np.log(LOWER[self.free])
        ub = np.log(UPPER[self.free])
        q0 = np.clip(q0, lb + 1e-9, ub - 1e-9)
        return least_squares(lambda q: self.residual(q, groups), q0, bounds=(lb, ub), x_scale=1.0, max_nfev=max_nfev)

    def thinned(self, every: int) -> "FrictionProblem":
        """The same problem on every ``every``-th window (a cheap first search from far starts)."""
        wins = []
        for w in self.windows:
            if w is None:
                wins.append(None)
                continue
            keep = np.zeros(w.use.size, bool)
            keep[::every] = True
            wins.append(replace(w, use=w.use & keep))
        return FrictionProblem(wins, self.blocks, self.free, self.fixed, self.profile_static)

    def best_of(self, starts, progress=None, thin: int = 5):
        """Solve from several starts on a thinned problem, the lowest cost wins; then solve in full from it."""
        coarse = self.thinned(thin) if len(starts) > 1 else self
        best = None
        for i, th0 in enumerate(starts):
            sol = coarse.solve(np.log(np.asarray(th0, float)[self.free]))
            if progress:
                progress(f"start {i + 1}/{len(starts)}: cost {sol.cost:.6g}")
            if best is None or sol.cost < best.cost:
                best = sol
        if coarse is not self:
            best = self.solve(best.x)
        if best is None or best.fun.size <= len(self.free):
            raise IdentificationError(f"too few usable momentum windows ({0 if best is None else best.fun.size}) "
                                      f"for {len(self.free)} friction parameters")
        return best

    def rescale(self, q) -> None:
        """Per-recording residual scale: ``max(1, 1.4826 median |r|)`` of its windows at ``q`` (a recording whose
        slips the 1 kHz samples cannot follow weighs less instead of dragging the steady blocks' fit); a
        recording whose scale exceeds ``MISFIT_LIMIT`` is left out, as long as the others keep more residuals
        than there are free parameters."""
        th = self.theta(q)
        live = [w for w in self.windows if w is not None and w.n_used]
        for w in live:
            w.scale = 1.0
            w.scale = max(1.0, 1.4826 * float(np.median(np.abs(w.residual(th)))))
        kept = sum(w.n_used for w in live if w.scale <= MISFIT_LIMIT) + self.blocks.n
        if kept > len(self.free):
            for w in live:
                w.left_out = w.scale > MISFIT_LIMIT

    def groups(self):
        """Recordings that contribute residuals (windows or steady blocks)."""
        gs = {g for g, w in enumerate(self.windows) if w is not None and w.n_used > 0}
        return sorted(gs | set(self.blocks.group.tolist()))

    def dynamic_residual(self, th, groups=None) -> np.ndarray:
        """Window residuals through the soft-L1 loss (as residuals whose square is the loss)."""
        parts = [w.residual(th) for g, w in enumerate(self.windows)
                 if w is not None and (groups is None or g in groups)]
        r = np.concatenate(parts) if parts else np.zeros(0)
        return soft_l1_residual(r, LOSS_SCALE)

    def jackknife(self, q_hat, progress=None):
        """Leave-one-recording-out replicates of the full parameter vector (rows), or None (< 3 recordings).

        When alpha0, alpha2 are profiled from the steady blocks, the blocks all stay: each steady velocity
        level often comes from one recording alone, which a jackknife over recordings cannot judge; their
        noise (scaled by the linear fit's chi2/dof) is propagated by :meth:`static_propagation` instead."""
        gs = self.groups()
        G = len(gs)
        if G < 3:
            return None
        reps = []
        for i, g in enumerate(gs):
            keep = set(gs) - {g}
            saved = self.blocks
            if not self.profile_static and self.blocks.n:
                self.blocks = self.blocks.subset(keep)
            try:
                sol = self.solve(q_hat, groups=keep, max_nfev=50)
                reps.append(self.theta(sol.x))
            finally:
                self.blocks = saved
            if progress:
                progress(f"jackknife {i + 1}/{G}")
        return np.array(reps)

    def jacobian_cov(self, sol, rcond: float = 1e-10) -> np.ndarray:
        """i.i.d. covariance of log(free parameters) from the Jacobian at the optimum, by SVD: a direction
        the residuals do not feel (singular value below ``rcond`` of the largest) has infinite variance,
        so a parameter that never moved from its start value is not mistaken for a determined one."""
        J = np.atleast_2d(sol.jac)
        dof = max(J.shape[0] - J.shape[1], 1)
        s2 = float(np.sum(sol.fun ** 2)) / dof
        _, S, Vt = np.linalg.svd(J, full_matrices=False)
        smax = float(S[0]) if S.size else 0.0
        ok = S > rcond * smax
        V = Vt.T
        inv = np.zeros_like(S)
        inv[ok] = 1.0 / S[ok] ** 2
        cov = (V * inv) @ V.T
        # a parameter with a share in an unfelt direction is not determined at all
        null_share = np.sum(V[:, ~ok] ** 2, axis=1)
        var = np.diag(cov).copy()
        var[null_share > 1e-6] = np.inf
        cov[np.diag_indices_from(cov)] = var
        return cov * s2

    def static_propagation(self, q_hat) -> np.ndarray:
        """Std of log(parameters) caused by the steady blocks' noise through the profiled alpha0, alpha2."""
        out = np.zeros(6)
        if not self.profile_static:
            return out
        th = self.theta(q_hat)
        _, cov_s, _ = self.blocks.linear_fit(th[I_A1], th[I_VS])
        out[I_A0] = np.sqrt(cov_s[0, 0]) / th[I_A0]
        out[I_A2] = np.sqrt(cov_s[1, 1]) / th[I_A2]

        def dyn(t):
            return self.dynamic_residual(t)

        # the dynamic parameters' response to alpha0, alpha2 (delta method, finite differences in log space)
        h = 1e-4
        r0 = dyn(th)
        J = []
        for i in self.free:
            t = th.copy()
            t[i] *= np.exp(h)
            J.append((dyn(t) - r0) / h)
        Js = []
        for i in (I_A0, I_A2):
            t = th.copy()
            t[i] *= 1.0 + h
            Js.append((dyn(t) - r0) / (h * th[i]))
        S = -np.linalg.pinv(np.column_stack(J)) @ np.column_stack(Js)  # d log(free) / d(alpha0, alpha2)
        out[self.free] = np.sqrt(np.clip(np.diag(S @ cov_s @ S.T), 0.0, None))
        return out
