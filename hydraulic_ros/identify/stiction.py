"""Stiction (breakaway) force from slow valve ramps (thesis 5.2.1, eq. 5.1-5.3).

Per recording (one starting position each): the driving force minus the
weight, ``F = p1 A1 - p2 A2 - m g`` (eq. 5.3 at zero acceleration), is the
friction while the piston holds; the stiction force is its peak up to the
motion onset. The onset is the first time the piston velocity
(Savitzky-Golay derivative; the thesis filtered with ``1/(0.4 s + 1)``)
exceeds ``v_onset`` for ``hold_s`` seconds. The LuGre pre-sliding creep
(``z`` up to ``g/sigma0``, eq. 5.5) moves the piston slowly before that, which
is why a velocity threshold and not a displacement marks the onset.
"""
from __future__ import annotations

import numpy as np

from .common import IdentificationError, IdentResult, driving_force, noise_std, sg_derivative, sg_smooth


def motion_onset(rec, v_onset: float = 1e-3, hold_s: float = 0.02, window_s: float = 0.05):
    """Index of motion onset (first sustained ``|v| > v_onset``), or None; also returns the velocity.

    Parameters
    ----------
    rec : Recording
        The recording (SI units).
    v_onset : float, optional
        Velocity that counts as motion [m/s].
    hold_s : float, optional
        How long it must last [s].
    window_s : float, optional
        Velocity filter window [s].

    Returns
    -------
    tuple
        (index or None, velocity per sample [m/s]).
    """
    v = sg_derivative(rec.x_p, rec.dt, window_s=window_s, polyorder=2)
    fast = np.abs(v) > v_onset
    n_hold = max(int(round(hold_s / rec.dt)), 1)
    run = np.convolve(fast.astype(float), np.ones(n_hold), "valid")
    k = np.flatnonzero(run >= n_hold)
    return (int(k[0]) if k.size else None), v


def breakaway(rec, params, v_onset: float = 1e-3, drop: float = 0.1):
    """(stiction N, breakaway time s, start position m, stderr N, index) for one slow-ramp recording.

    Breakaway = the peak of the friction before it first falls by more than
    ``drop`` (relative, at least 10 N) below its running maximum while the
    piston moves (the slip, Stribeck drop); without such a fall, the peak over
    the recording once the piston has started to move.

    Parameters
    ----------
    rec : Recording
        Slow-ramp recording (SI units).
    params : PlantParameters
        Plant model (areas, mass).
    v_onset : float, optional
        Velocity that counts as motion [m/s].
    drop : float, optional
        Relative fall that marks the slip [1].

    Returns
    -------
    tuple
        (stiction [N], breakaway time [s], start position [m], stderr [N], index).

    Raises
    ------
    IdentificationError
        If the command is zero or the piston never moves.
    """
    if np.max(np.abs(rec.u)) < 1e-6:
        raise IdentificationError(f"recording {rec.source}: the valve command is zero throughout, no ramp")
    i_on, v = motion_onset(rec, v_onset)
    if i_on is None:
        raise IdentificationError(f"recording {rec.source}: the piston never starts to move "
                                  f"(velocity stays below {v_onset * 1e3:g} mm/s), no breakaway")
    F = driving_force(rec, params)
    sgn = 1.0 if np.mean(rec.u) >= 0 else -1.0
    Fs = sgn * sg_smooth(F, rec.dt, 0.05, 2)
    run_max = np.maximum.accumulate(Fs)
    fell = (run_max - Fs > np.maximum(drop * np.abs(run_max), 10.0)) & (np.abs(v) > v_onset)
    fell[:i_on] = False
    k_fall = np.flatnonzero(fell)
    i_end = int(k_fall[0]) if k_fall.size else rec.n
    k = int(np.argmax(Fs[:i_end]))
    se = noise_std(F) / np.sqrt(max(int(round(0.05 / rec.dt)), 1))
    return float(sgn * Fs[k]), float(rec.t[k] - rec.t[0]), float(np.mean(rec.x_p[:20])), float(se), k


def identify_stiction(recordings, params, v_onset: float = 1e-3) -> IdentResult:
    """Breakaway force per slow-ramp recording and their mean (``stiction_N``); compare alpha0 + alpha1.

    Parameters
    ----------
    recordings : sequence of Recording
        Slow-ramp recordings.
    params : PlantParameters
        Plant model.
    v_onset : float, optional
        Velocity that counts as motion [m/s].

    Returns
    -------
    IdentResult
        ``stiction_N`` [N], the mean breakaway force.
    """
    rows = [(r, *breakaway(r, params, v_onset)) for r in recordings]
    out = IdentResult("stiction")
    vals = np.array([abs(x[1]) for x in rows])
    if vals.size > 1:
        out.add("stiction_N", vals.mean(), vals.std(ddof=1) / np.sqrt(vals.size), "N",
                f"mean over {vals.size} ramps")
    else:
        out.add("stiction_N", vals[0], rows[0][4], "N", "one ramp (stderr: pressure noise)")
    for i, (r, f, t_on, x0, se, _) in enumerate(rows):
        out.add(f"stiction_{i + 1}_N", abs(f), se, "N", f"{r.source}: x_p(0) = {x0 * 1e3:.1f} mm, breakaway at {t_on:.3f} s")
    base = params["alpha0"] + params["alpha1"]
    out.notes.append(f"base parameters' alpha0 + alpha1 = {base:g} N; thesis: 198.9-202.3 N per position, "
                     "240 N averaged (figure 5.3), 273 N fitted (table 5.1)")
    out.notes.append(f"breakaway: peak of p1 A1 - p2 A2 - m g (eq. 5.3) before the slip (friction falls > 10 % "
                     f"while the SG velocity exceeds {v_onset * 1e3:g} mm/s); LuGre pre-sliding creep moves the piston before it")
    out.details = {"ramps": [{"source": r.source, "stiction_N": abs(f), "breakaway_s": t, "x_p0_m": x0}
                             for r, f, t, x0, _, _ in rows]}

    def plot(fig):
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        for r, f, t_on, x0, _, i_on in rows:
            t = r.t - r.t[0]
            ax1.plot(t, driving_force(r, params), lw=0.6, label=f"x_p(0) = {x0 * 1e3:.0f} mm")
            ax1.plot(t_on, f, "ko")
            ax2.plot(t, (r.x_p - r.x_p[0]) * 1e3, lw=0.8)
            ax2.axvline(t_on, color="grey", lw=0.5)
        ax1.set_ylabel("p1 A1 - p2 A2 - m g, N")
        ax2.set_ylabel("x_p - x_p(0), mm")
        ax2.set_xlabel("t, s")
        ax1.legend(fontsize=7)
        ax1.set_title(f"stiction {out.estimates['stiction_N'].value:.4g} N")

    out.plot = plot
    return out
