"""Piston gain ``K`` of ``G_piston = K/s`` (thesis 3.2.2, 3.3).

Three ways, as in the thesis (0.2, 0.236, 0.24 there):

- Bode data (table A.2): ``|G| = K/omega``, so ``K`` = geometric mean of
  ``A(omega) omega`` (least squares on the log amplitude, i.e. the -20 dB/dec
  asymptote, eq. 3.8).
- valve step, eq. 3.13: ``x_p'(inf) = K A``.
- valve pulse, eq. 3.16: ``x_p(inf) = K A t0`` (``A t0`` = integral of the command).

``K`` is piston-LVDT volts per valve volt (docs/design/errata.md): recordings
are in metres, converted with the DTR-451 scale 14 V / 0.1524 m = 91.86 V/m.
"""
from __future__ import annotations

import numpy as np

from .common import (LVDT_VOLTS_PER_METRE, IdentificationError, IdentResult, constant_runs, noise_std)

SCALE_NOTE = "recordings converted with the DTR-451 LVDT scale 14 V / 0.1524 m = 91.86 V/m (K in LVDT V per valve V)"


def k_from_bode(bode):
    """``K`` and its standard error from ``|G| = K/omega`` (eq. 3.8).

    Parameters
    ----------
    bode : BodeData
        Piston Bode data (amplitude ratio in LVDT V per valve V).

    Returns
    -------
    tuple of float
        (K [LVDT V/(V s)], its standard error [LVDT V/(V s)], mean phase [deg]).
    """
    lk = np.log(bode.amplitude_ratio * bode.omega)
    k = float(np.exp(lk.mean()))
    se = float(k * lk.std(ddof=1) / np.sqrt(lk.size)) if lk.size > 1 else float("nan")
    return k, se, float(np.mean(bode.phase_deg))


def _fit_line(t, x):
    A = np.vstack([t - t.mean(), np.ones_like(t)]).T
    (v, c), res, *_ = np.linalg.lstsq(A, x, rcond=None)
    r = x - A @ [v, c]
    se = np.sqrt(r @ r / max(t.size - 2, 1) / np.sum((t - t.mean()) ** 2))
    return float(v), float(se)


def k_from_recording(rec, settle_s: float = 0.3, steady_s: float = 0.3):
    """(method, K, stderr, detail) for a step (eq. 3.13) or pulse (eq. 3.16) recording.

    Parameters
    ----------
    rec : Recording
        Step or pulse recording.
    settle_s : float, optional
        Time after the step left out [s].
    steady_s : float, optional
        Shortest steady part used [s].

    Returns
    -------
    tuple
        (method, K [LVDT V/(V s)], stderr [LVDT V/(V s)], detail).

    Raises
    ------
    IdentificationError
        If the command is zero or there is no usable step or pulse.
    """
    u = rec.u
    dt = rec.dt
    nz = np.flatnonzero(np.abs(u) > 1e-6)
    if nz.size == 0:
        raise IdentificationError(f"recording {rec.source}: the valve command is zero throughout, no step or pulse")
    x_lvdt = rec.x_p * LVDT_VOLTS_PER_METRE
    if abs(u[-1]) > 1e-6:  # step: ends with the command on
        runs = constant_runs(u, int(round((settle_s + steady_s) / dt)))
        runs = [r for r in runs if abs(u[r[0]]) > 1e-6]
        if not runs:
            raise IdentificationError(f"recording {rec.source}: no constant valve step of at least "
                                      f"{settle_s + steady_s:g} s")
        i0, i1 = runs[-1]
        j0 = i0 + int(round(settle_s / dt))
        v, se = _fit_line(rec.t[j0:i1], x_lvdt[j0:i1])
        A = float(u[i0])
        return "step (eq. 3.13)", v / A, se / abs(A), {"A_V": A, "v_lvdt_V_s": v, "v_m_s": v / LVDT_VOLTS_PER_METRE}
    # pulse: ends at zero command
    i_on, i_off = int(nz[0]), int(nz[-1]) + 1
    n_rest = int(round(steady_s / dt))
    if i_on < 5 or rec.n - i_off < n_rest + int(round(settle_s / dt)):
        raise IdentificationError(f"recording {rec.source}: a pulse needs rest before it and at least "
                                  f"{settle_s + steady_s:g} s of rest after it")
    x_before = float(np.mean(x_lvdt[max(0, i_on - n_rest):i_on]))
    x_after = float(np.mean(x_lvdt[-n_rest:]))
    At0 = float(np.sum(u[i_on:i_off]) * dt)
    k = (x_after - x_before) / At0
    se = noise_std(x_lvdt) * np.sqrt(2.0 / n_rest) / abs(At0)
    return "pulse (eq. 3.16)", k, float(se), {"A_t0_Vs": At0, "dx_lvdt_V": x_after - x_before}


def identify_piston_gain(bodes=(), recordings=()) -> IdentResult:
    """``K`` from Bode data sets and/or step/pulse recordings; the YAML is not changed (K is not a model parameter).

    Parameters
    ----------
    bodes : sequence of BodeData, optional
        Piston Bode data sets.
    recordings : sequence of Recording, optional
        Step or pulse recordings.

    Returns
    -------
    IdentResult
        ``K`` [LVDT V/(V s)] and ``K_m_per_Vs`` [m/(V s)].

    Raises
    ------
    IdentificationError
        If neither is given.
    """
    out = IdentResult("piston-gain")
    rows = []
    for b in bodes:
        k, se, ph = k_from_bode(b)
        rows.append(("Bode |G| = K/omega (eq. 3.8)", b.source, k, se))
        out.notes.append(f"{b.source}: K = {k:.4g} +- {se:.2g} from {b.n} frequencies (mean phase {ph:.1f} deg, "
                         f"integrator -90 deg); |G| = 1 at {k / (2 * np.pi):.3g} Hz")
    for r in recordings:
        method, k, se, det = k_from_recording(r)
        rows.append((method, r.source, k, se))
        out.notes.append(f"{r.source}: {method}: K = {k:.4g} +- {se:.2g} " +
                         ", ".join(f"{a} = {b:.4g}" for a, b in det.items()))
    if not rows:
        raise IdentificationError("piston-gain needs Bode data (e.g. thesis:A2) or step/pulse recordings")
    if recordings:
        out.notes.append(SCALE_NOTE)
    ks = np.array([r[2] for r in rows])
    ses = np.array([r[3] for r in rows])
    if ks.size == 1:
        out.add("K", ks[0], ses[0], "LVDT V/(V s)", rows[0][0])
    else:
        out.add("K", float(np.mean(ks)), float(np.std(ks, ddof=1) / np.sqrt(ks.size)), "LVDT V/(V s)",
                f"mean of {ks.size} estimates")
    for i, (method, src, k, se) in enumerate(rows):
        out.add(f"K_{i + 1}", k, se, "LVDT V/(V s)", f"{method}, {src}")
    out.add("K_m_per_Vs", out.estimates["K"].value / LVDT_VOLTS_PER_METRE, out.estimates["K"].stderr / LVDT_VOLTS_PER_METRE,
            "m/(V s)", "K in SI (piston velocity per valve volt)")
    out.notes.append("thesis: 0.2 (table A.2), 0.236 (step), 0.24 (pulse)")
    out.details = {"estimates": [{"method": m, "source": s, "K": k, "stderr": se} for m, s, k, se in rows]}

    def plot(fig):
        ax = fig.subplots()
        for b in bodes:
            ax.loglog(b.f_hz, b.amplitude_ratio, "ko", label=f"{b.source.split('/')[-1]}")
            fg = np.logspace(np.log10(b.f_hz.min()) - 0.3, np.log10(b.f_hz.max()) + 0.3, 50)
            ax.loglog(fg, out.estimates["K"].value / (2 * np.pi * fg), "-", label="K/omega")
        if not bodes:
            ax.bar(range(len(rows)), ks, yerr=ses)
            ax.set_xticks(range(len(rows)), [r[0].split()[0] for r in rows])
            ax.set_yscale("linear")
        ax.set_title(f"piston gain K = {out.estimates['K'].value:.3g} LVDT V/(V s)")
        ax.legend() if bodes else None

    out.plot = plot
    return out
