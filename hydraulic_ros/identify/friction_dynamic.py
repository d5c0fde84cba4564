"""Dynamic LuGre parameters sigma0, sigma1 from slow valve ramps (thesis 5.3, eq. 5.14-5.17).

1. First guess (eq. 5.14-5.17): friction ``F = p1 A1 - p2 A2 - m g`` at zero
   acceleration, velocity by a Savitzky-Golay derivative, ``z`` by integrating
   eq. 5.16 ``z' = v - |v| F / (alpha0 + alpha1)``; ``sigma0 = z^T F / z^T z``
   over the pre-sliding part (before breakaway).
2. Refinement: ``sigma0, sigma1`` by bounded least squares (log-parameters)
   of the simulated piston position (``simulate_open_loop`` with the recorded
   valve command, the base parameters otherwise, started in the recorded
   state) against the recorded one, over the pre-sliding response up to just
   after breakaway.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from ..model.plant import N_STATE, P1, P2, XP, XV, Z
from ..sim.closed_loop import simulate_open_loop
from .common import IdentificationError, IdentResult, Progress, driving_force, lsq_stderr, sg_derivative
from .stiction import breakaway


def sigma0_first_guess(rec, params, i_end):
    """eq. 5.16-5.17 on samples [0, i_end): (sigma0, z, F).

    Parameters
    ----------
    rec : Recording
        Recording of the start of motion (SI units).
    params : PlantParameters
        Plant model (alpha0, alpha1 [N], areas, mass).
    i_end : int
        End of the pre-sliding samples.

    Returns
    -------
    tuple
        (sigma0 [N/m], z per sample [m], friction change per sample [N]).

    Raises
    ------
    IdentificationError
        If there is no pre-sliding motion.
    """
    F = driving_force(rec, params)[:i_end]
    v = sg_derivative(rec.x_p, rec.dt, 0.05, 1, 2)[:i_end]
    g = params["alpha0"] + params["alpha1"]  # eq. 5.14
    F0 = float(np.mean(F[:20]))
    z = np.zeros(i_end)
    for k in range(1, i_end):  # eq. 5.16, explicit Euler on the measured signals
        z[k] = z[k - 1] + rec.dt * (v[k - 1] - abs(v[k - 1]) * (F[k - 1] - F0) / g)
    Fr = F - F0
    zz = float(z @ z)
    if zz <= 0:
        raise IdentificationError(f"recording {rec.source}: no pre-sliding motion before breakaway")
    return float(z @ Fr) / zz, z, Fr


def _initial_state(rec, params, sigma0):
    y = np.zeros(N_STATE)
    y[XV] = rec.u[0]
    y[XP] = float(np.mean(rec.x_p[:20]))
    y[P1] = float(np.mean(rec.p1[:20]))
    y[P2] = float(np.mean(rec.p2[:20]))
    F0 = y[P1] * params.area_1 - y[P2] * params.area_2 - params["mass"] * params["gravity"]
    y[Z] = F0 / sigma0  # at rest the bristles carry the net force
    return y


def identify_friction_dynamic(recordings, params, v_onset: float = 1e-3, after_s: float = 0.0, reach: float = 0.9,
                              progress: Progress | None = None) -> IdentResult:
    """eq. 5.17 first guess, then simulation matching of the pre-sliding response (sigma0, sigma1).

    Parameters
    ----------
    recordings : sequence of Recording
        Recordings that start at rest (SI units).
    params : PlantParameters
        Plant model (the static friction parameters already identified).
    v_onset : float, optional
        Velocity that counts as motion [m/s].
    after_s : float, optional
        Time kept after the pre-sliding window [s].
    reach : float, optional
        Fraction of the breakaway force that ends the window [1].
    progress : Progress, optional
        Progress lines.

    Returns
    -------
    IdentResult
        ``sigma0`` [N/m] and ``sigma1`` [N s/m].

    Raises
    ------
    IdentificationError
        If a recording is too short or gives no positive sigma0.
    """
    progress = progress or Progress("friction-dynamic")
    windows, guesses = [], []
    for r in recordings:
        if r.duration < 1.0:
            raise IdentificationError(f"recording {r.source} is too short for friction-dynamic: "
                                      f"{r.duration:.3g} s, need a slow ramp of at least 1 s")
        f_break, _, _, _, k_break = breakaway(r, params, v_onset)
        s0, _, _ = sigma0_first_guess(r, params, max(k_break, 50))
        if not (s0 > 0 and np.isfinite(s0)):
            raise IdentificationError(f"recording {r.source}: eq. 5.17 gives sigma0 = {s0:.3g}, not positive")
        guesses.append(s0)
        # pre-sliding window: up to where the friction reaches `reach` of its breakaway value, so that
        # a simulation slipping a little earlier or later does not make the fit discontinuous
        F = driving_force(r, params)
        F0 = float(np.mean(F[:20]))
        hit = np.flatnonzero(np.sign(f_break - F0) * (F[:k_break + 1] - F0) >= reach * abs(f_break - F0))
        k_end = int(hit[0]) if hit.size else k_break
        windows.append(max(min(r.n, k_end + int(round(after_s / r.dt))), 50))
    s0_guess = float(np.exp(np.mean(np.log(guesses))))
    s1_start = float(np.clip(params["sigma1"], 10.0, 1e6))
    n_eval = [0]
    scale = [max(float(np.std(r.x_p[:w])), 1e-6) for r, w in zip(recordings, windows)]

    def residual(q):
        s0, s1 = 10.0 ** q[0], 10.0 ** q[1]
        p = params.replace(sigma0=s0, sigma1=s1)
        out = []
        for r, w, sc in zip(recordings, windows, scale):
            sim = simulate_open_loop(p, r.u[:w], dt=r.dt, initial_state=_initial_state(r, p, s0))
            out.append((sim["x_p_true"] - r.x_p[:w]) / sc)
        n_eval[0] += 1
        progress(f"simulation fit, evaluation {n_eval[0]}, sigma0 {s0:.4g}, sigma1 {s1:.4g}")
        return np.concatenate(out)

    q0 = [np.log10(s0_guess), np.log10(s1_start)]
    lb = [q0[0] - 1.0, 1.0]
    ub = [q0[0] + 1.0, 6.5]
    # coarse grid first (the pre-sliding response is cheap to simulate), then least squares from the best
    best = (np.inf, q0)
    for a in np.linspace(q0[0] - 0.4, q0[0] + 0.4, 5):
        for b in sorted({2.5, 3.5, 4.0, round(min(q0[1], 5.0), 3)}):
            c = float(np.sum(residual([a, b]) ** 2))
            if c < best[0]:
                best = (c, [a, b])
    q0 = best[1]
    sol = least_squares(residual, np.clip(q0, lb, ub), bounds=(lb, ub), diff_step=1e-3, x_scale=[0.1, 0.5],
                        max_nfev=60)
    se_q = lsq_stderr(sol)
    s0, s1 = 10.0 ** sol.x
    ln10 = np.log(10.0)
    out = IdentResult("friction-dynamic")
    out.add("sigma0", s0, s0 * ln10 * se_q[0], "N/m", "simulated pre-sliding response matched", update=True)
    out.add("sigma1", s1, s1 * ln10 * se_q[1], "N s/m", "simulated pre-sliding response matched", update=True)
    out.add("sigma0_first_guess", s0_guess, float(np.std(guesses, ddof=1) / np.sqrt(len(guesses)))
            if len(guesses) > 1 else float("nan"), "N/m", "eq. 5.17")
    rms = float(np.sqrt(np.mean((sol.fun * np.repeat(scale, [w for w in windows])) ** 2)))
    out.notes.append(f"{len(recordings)} ramp(s), {sol.nfev} simulations; position residual rms {rms * 1e6:.3g} um "
                     f"over the pre-sliding windows (until the friction reaches {reach:g} of its breakaway value)")
    out.notes.append("sigma1 acts only through z' (small in pre-sliding), so it is the less certain one "
                     "(thesis 5.3: 1.64e3 .. 8e5 N s/m between experiments)")
    out.details = {"first_guesses": guesses, "windows_s": [w * r.dt for r, w in zip(recordings, windows)]}

    def plot(fig):
        ax = fig.subplots()
        p = params.replace(sigma0=s0, sigma1=s1)
        for r, w in zip(recordings, windows):
            sim = simulate_open_loop(p, r.u[:w], dt=r.dt, initial_state=_initial_state(r, p, s0))
            t = r.t[:w] - r.t[0]
            ax.plot(t, r.x_p[:w] * 1e3, "k-", lw=0.6)
            ax.plot(t, sim["x_p_true"] * 1e3, "r--", lw=1)
        ax.set_xlabel("t, s")
        ax.set_ylabel("x_p, mm (black: recording, red: simulation)")
        ax.set_title(f"sigma0 = {s0:.4g} N/m, sigma1 = {s1:.4g} N s/m")

    out.plot = plot
    return out
