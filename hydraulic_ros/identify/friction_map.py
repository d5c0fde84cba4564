"""Static friction map (thesis 5.2.2, figure 5.5, table 5.1).

From any number of open-loop valve-step recordings:

1. split each recording at valve-command changes; in each constant-command
   window drop the transient and test the rest for steady motion: velocity
   from a Savitzky-Golay derivative (window sized so the LVDT noise gives
   < 5 % velocity error), steady when the velocity stays within a band around
   its median (acceleration ~ 0) for at least ``min_steady_s``;
2. windows where the piston moves on average but the velocity oscillates far
   beyond the noise or stops intermittently are **stick-slip** (below and near
   the Stribeck velocity, negative friction slope): they are reported and
   excluded;
3. friction per steady segment ``F = p1 A1 - p2 A2 - m g`` (eq. 5.4), averaged;
   velocity = slope of a line through ``x_p``;
4. ``alpha0, alpha1, alpha2, v_s`` of eq. 5.12 by bounded nonlinear least
   squares (eq. 5.13, ``scipy.optimize.least_squares``), standard errors from
   the Jacobian.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .common import (IdentificationError, IdentResult, constant_runs, driving_force, lsq_stderr, noise_std,
                     sg_derivative, sg_smooth)


@dataclass
class Segment:
    source: str
    t_start: float
    t_end: float
    u: float
    velocity: float
    friction: float
    friction_se: float
    kind: str  # "steady" | "stick-slip" | "unsteady" | "at rest"
    reason: str = ""


def stribeck(v, alpha0, alpha1, alpha2, v_s):
    """eq. 5.12: (alpha0 + alpha1 exp(-(v/v_s)^2)) sgn(v) + alpha2 v"""
    return (alpha0 + alpha1 * np.exp(-(v / v_s) ** 2)) * np.sign(v) + alpha2 * v


def _velocity_window(v_abs, sigma_x, dt, rel=0.05, lo=0.02, hi=0.4):
    """SG window (s) so that the first-derivative noise std is ``rel*|v|``: sigma_x sqrt(12/N^3)/dt."""
    if v_abs <= 0:
        return hi
    n = (sigma_x * np.sqrt(12.0) / (rel * v_abs * dt)) ** (2.0 / 3.0)
    return float(np.clip(n * dt, lo, hi))


def find_segments(rec, params, settle_s: float = 0.25, min_steady_s: float = 0.3, v_min: float = 2e-5,
                  band: float = 0.08, stop_fraction: float = 0.05, f_band: float = 0.01):
    """Classify every constant-command window of ``rec`` (see module doc); returns [Segment]."""
    dt = rec.dt
    F = driving_force(rec, params)
    sigma_x = max(noise_std(rec.x_p), 1e-9)
    sigma_f = max(noise_std(F), 1e-9)
    segs = []
    n_min = int(round((settle_s + min_steady_s) / dt))
    L = params["stroke"]
    for i0, i1 in constant_runs(rec.u, n_min):
        j0 = i0 + int(round(settle_s / dt))
        t, x = rec.t[j0:i1], rec.x_p[j0:i1]
        # discard the part pressed against an end stop
        inside = (x > 0.002) & (x < L - 0.002)
        if inside.sum() < int(min_steady_s / dt):
            continue
        k_in = np.flatnonzero(inside)
        a, b = k_in[0], k_in[-1] + 1
        t, x = t[a:b], x[a:b]
        f = F[j0 + a:j0 + b]
        u0 = float(rec.u[i0])
        v_mean = float(np.polyfit(t - t[0], x, 1)[0])
        seg_kw = dict(source=rec.source, t_start=float(t[0]), t_end=float(t[-1]), u=u0)
        if abs(v_mean) < v_min:
            segs.append(Segment(**seg_kw, velocity=v_mean, friction=float(f.mean()), friction_se=float("nan"),
                                kind="at rest", reason=f"|v| = {abs(v_mean):.2g} m/s < {v_min:g} m/s"))
            continue
        w_s = _velocity_window(abs(v_mean), sigma_x, dt, hi=min(0.4, 0.25 * (t[-1] - t[0])))
        v = sg_derivative(x, dt, window_s=w_s, polyorder=2)
        # noise std of this derivative (SG, quadratic = linear fit for the slope at the centre)
        nw = max(int(round(w_s / dt)), 3)
        sv_noise = sigma_x * np.sqrt(12.0 / nw ** 3) / dt
        # short-window velocity shows stick phases that a long window blurs
        v_fast = sg_derivative(x, dt, window_s=0.02, polyorder=2)
        sv_fast = sigma_x * np.sqrt(12.0 / 20 ** 3) / dt
        stopped = np.mean(np.abs(v_fast) < 0.2 * abs(v_mean) + 3 * sv_fast) if abs(v_mean) > 6 * sv_fast else 0.0
        osc = float(np.std(v))
        excess = osc / max(abs(v_mean), 1e-12)
        if (excess > 0.25 and osc > 4 * sv_noise) or stopped > stop_fraction:
            why = (f"velocity oscillates {excess * 100:.0f} % of its mean" if excess > 0.25
                   else f"stops {stopped * 100:.0f} % of the time")
            segs.append(Segment(**seg_kw, velocity=v_mean, friction=float(f.mean()), friction_se=float("nan"),
                                kind="stick-slip", reason=why))
            continue
        med = float(np.median(v[len(v) // 2:]))
        tol = max(band * abs(med), 3 * sv_noise)
        ok = np.abs(v - med) <= tol
        # the friction must be steady too: in pre-sliding (bristle deflection z still
        # growing, eq. 5.5) the velocity is constant while the friction still rises
        nf = max(int(round(0.1 / dt)), 5)
        f_s = sg_smooth(f, dt, window_s=0.1, polyorder=1)
        f_med = float(np.median(f_s[len(f_s) // 2:]))
        f_tol = max(f_band * abs(f_med), 4 * sigma_f / np.sqrt(nf), 0.5)
        ok &= np.abs(f_s - f_med) <= f_tol
        # the last contiguous steady run (transients sit at the start)
        k = ok.size
        while k > 0 and not ok[k - 1]:
            k -= 1
        s = k
        while s > 0 and ok[s - 1]:
            s -= 1
        if (k - s) * dt < min_steady_s:
            segs.append(Segment(**seg_kw, velocity=v_mean, friction=float(f.mean()), friction_se=float("nan"),
                                kind="unsteady", reason=f"steady for only {(k - s) * dt:.2g} s"))
            continue
        ts, xs, fs = t[s:k], x[s:k], f[s:k]
        vel = float(np.polyfit(ts - ts[0], xs, 1)[0])
        # friction standard error: sensor noise averaged, plus any slow residual trend
        n = fs.size
        corr = max(1.0, float(np.std(fs)) / sigma_f) ** 2
        se = float(np.std(fs) * np.sqrt(corr / n))
        segs.append(Segment(source=rec.source, t_start=float(ts[0]), t_end=float(ts[-1]), u=u0, velocity=vel,
                            friction=float(fs.mean()), friction_se=se, kind="steady"))
    return segs


def fit_stribeck(v, F, se=None, x0=None):
    """Bounded nonlinear least squares of eq. 5.12 (eq. 5.13 error); returns (params, stderr, sol)."""
    v = np.asarray(v, float)
    F = np.asarray(F, float)
    w = np.ones_like(F) if se is None else 1.0 / np.maximum(np.asarray(se, float), 0.05 * np.median(se) + 1e-9)
    w = w / np.mean(w)
    va = np.abs(v)
    if x0 is None:
        fa = F * np.sign(v)
        hi = va >= np.percentile(va, 70)
        slope, icpt = np.polyfit(va[hi], fa[hi], 1) if hi.sum() >= 2 else (0.0, float(np.min(fa)))
        icpt = max(icpt, 1.0)
        a1 = max(float(np.max(fa - slope * va)) - icpt, 1.0)
        x0 = [icpt, a1, max(slope, 1.0), float(np.median(va))]
    scale = np.array([max(abs(x0[0]), 1.0), max(abs(x0[1]), 1.0), max(abs(x0[2]), 1.0), max(x0[3], 1e-4)])

    def res(p):
        return w * (stribeck(v, *(p * scale)) - F)

    lb = np.array([0.0, 0.0, 0.0, 1e-5]) / scale
    ub = np.array([1e5, 1e5, 1e7, 1.0]) / scale
    best = None
    for vs0 in (x0[3], 0.5 * x0[3], 2 * x0[3], 4 * x0[3]):
        p0 = np.clip(np.array([x0[0], x0[1], x0[2], vs0]) / scale, lb + 1e-9, ub - 1e-9)
        sol = least_squares(res, p0, bounds=(lb, ub), x_scale="jac")
        if best is None or sol.cost < best.cost:
            best = sol
    p = best.x * scale
    se_p = lsq_stderr(best) * scale
    return p, se_p, best


def identify_friction_map(recordings, params, min_segments: int = 5, **seg_kw) -> IdentResult:
    """eq. 5.4 friction at constant velocities, fitted to eq. 5.12; stick-slip windows excluded."""
    segs = []
    for r in recordings:
        segs += find_segments(r, params, **seg_kw)
    steady = [s for s in segs if s.kind == "steady"]
    slips = [s for s in segs if s.kind == "stick-slip"]
    if not steady:
        raise IdentificationError(
            f"no constant-velocity segments found in {len(recordings)} recording(s) "
            f"({len(segs)} constant-command windows: {sum(s.kind == 'stick-slip' for s in segs)} stick-slip, "
            f"{sum(s.kind == 'at rest' for s in segs)} at rest, {sum(s.kind == 'unsteady' for s in segs)} unsteady)")
    if len(steady) < min_segments:
        raise IdentificationError(f"only {len(steady)} constant-velocity segment(s) found, need at least "
                                  f"{min_segments} to fit the 4 parameters of eq. 5.12")
    v = np.array([s.velocity for s in steady])
    F = np.array([s.friction for s in steady])
    se = np.array([s.friction_se for s in steady])
    p, sp, sol = fit_stribeck(v, F, se)
    out = IdentResult("friction-map")
    names = (("alpha0", "N", "Coulomb"), ("alpha1", "N", "Stribeck"), ("alpha2", "N s/m", "viscous"),
             ("v_s", "m/s", "Stribeck velocity"))
    for (n, unit, what), val, e in zip(names, p, sp):
        out.add(n, val, e, unit, f"{what}, eq. 5.12", update=True)
    out.add("stiction_N", p[0] + p[1], float(np.hypot(sp[0], sp[1])), "N", "alpha0 + alpha1")
    resid = stribeck(v, *p) - F
    out.notes.append(f"{len(steady)} constant-velocity segments from {len(recordings)} recording(s), "
                     f"|v| {np.abs(v).min() * 1e3:.3g}..{np.abs(v).max() * 1e3:.3g} mm/s; fit residual rms "
                     f"{np.sqrt(np.mean(resid ** 2)):.3g} N")
    if slips:
        out.notes.append(f"excluded {len(slips)} stick-slip window(s) (piston moves in jerks, no steady velocity): " +
                         "; ".join(f"{s.source} {s.t_start:.2f}-{s.t_end:.2f} s at u = {s.u:g} V, "
                                   f"mean {s.velocity * 1e3:.3g} mm/s, {s.reason}" for s in slips))
    other = [s for s in segs if s.kind in ("unsteady",)]
    if other:
        out.notes.append(f"excluded {len(other)} window(s) without a long enough steady part")
    nlo = int(np.sum(np.abs(v) < p[3]))
    out.notes.append(f"{nlo} segment(s) below v_s, {len(steady) - nlo} above")
    out.details = {"segments": [s.__dict__ for s in segs], "n_steady": len(steady), "n_stick_slip": len(slips)}

    def plot(fig):
        ax = fig.subplots()
        ax.errorbar(v * 1e3, F, yerr=se, fmt="ko", ms=4, label="steady segments (eq. 5.4)")
        if slips:
            ax.plot([s.velocity * 1e3 for s in slips], [s.friction for s in slips], "rx", ms=7,
                    label="stick-slip (excluded, mean)")
        vmax = np.abs(v).max() * 1.1
        neg = np.any(v < 0)
        vg = np.linspace(-vmax if neg else vmax * 1e-3, vmax, 600)
        vg = vg[vg != 0]
        ax.plot(vg * 1e3, stribeck(vg, *p), "b-", label="eq. 5.12 fit")
        ax.set_xlabel("piston velocity, mm/s")
        ax.set_ylabel("friction, N")
        ax.set_title(f"alpha0 {p[0]:.4g} N, alpha1 {p[1]:.4g} N, alpha2 {p[2]:.4g} N s/m, v_s {p[3] * 1e3:.3g} mm/s")
        ax.legend()

    out.plot = plot
    return out
