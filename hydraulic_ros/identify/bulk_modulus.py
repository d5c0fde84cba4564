"""Bulk modulus and valve coefficient (thesis 3.5, eq. 3.24-3.29).

For a positive valve opening (tank pressure 0), eq. 3.27:

    -(1/beta) p1' (V0 + A1 x_p) + Cv x_v sqrt(Ps - p1) = A1 x_p'

is linear in ``(1/beta, Cv)``: ``X A = Y`` (eq. 3.28), solved by least squares
(eq. 3.29) on the samples with ``x_v`` above a threshold, from sinusoidal
open-loop tests. ``V0`` is the base parameters' cap-side dead volume
(``dead_volume_1``), so ``V1 = Vd1 + A1 x_p`` as in the model (eq. 3.22).

Derivatives ``p1'`` and ``x_p'`` by Savitzky-Golay filtering (cubic, 201 ms
window, for sines of 0.5-2 Hz): a local least-squares polynomial passes the
smooth signal without lag or bias while the white sensor noise (2 kPa, 5 um)
is averaged; a plain difference would make the ``p1'`` column mostly noise,
and noise in a regressor biases least squares (errors in variables: with a
61 ms window beta came out 10-90 % high). The remaining bias is removed by
subtracting the known noise part of ``X^T X`` (corrected least squares; the
pressure noise level is estimated from the recording itself). The
valve threshold keeps the near-closed samples, where ``x_v`` noise is large
relative to ``x_v``, out of the fit.
"""
from __future__ import annotations

import numpy as np

from scipy.signal import savgol_coeffs

from .common import IdentificationError, IdentResult, linear_lsq, noise_std, odd_window, sg_derivative, sg_smooth


def identify_bulk_modulus(recordings, params, xv_min: float = 0.3, window_s: float = 0.201,
                          edge_s: float = 0.1, bias_correction: bool = True) -> IdentResult:
    """Least squares of eq. 3.28-3.29 over the positive-valve samples of all recordings.

    Parameters
    ----------
    recordings : sequence of Recording
        Sinusoidal open-loop recordings (SI units).
    params : PlantParameters
        Plant model (areas [m^2], dead volumes [m^3], supply pressure [Pa], stroke [m]).
    xv_min : float, optional
        Smallest spool position used [V].
    window_s : float, optional
        Savitzky-Golay window of the pressure derivative [s].
    edge_s : float, optional
        Samples left out at each edge of a used stretch [s].
    bias_correction : bool, optional
        Correct the errors-in-variables bias of the fit.

    Returns
    -------
    IdentResult
        ``beta`` [Pa] and ``Cv`` [m^3/(s V sqrt(Pa))] with standard errors.

    Raises
    ------
    IdentificationError
        Without positive-valve samples, or when the fit is not physical.
    """
    A1 = params.area_1
    Vd1 = params["dead_volume_1"]
    Xs, Ys, used = [], [], []
    noise_var = 0.0
    for rec in recordings:
        dt = rec.dt
        Ps = rec.p_s if rec.p_s is not None else np.full(rec.n, params["supply_pressure"])
        p1d = sg_derivative(rec.p1, dt, window_s, 1, 3)
        xpd = sg_derivative(rec.x_p, dt, window_s, 1, 3)
        p1 = sg_smooth(rec.p1, dt, window_s, 3)
        xp = sg_smooth(rec.x_p, dt, window_s, 3)
        xv = sg_smooth(rec.x_v, dt, window_s, 3)
        m = (xv > xv_min) & (Ps - p1 > 0) & (xp > 0.001) & (xp < params["stroke"] - 0.001)
        e = int(round(edge_s / dt))  # derivative edges are less accurate
        m[:e] = False
        m[-e:] = False
        if m.sum() == 0:
            continue
        X = np.column_stack([-p1d[m] * (Vd1 + A1 * xp[m]), xv[m] * np.sqrt(Ps[m] - p1[m])])
        # errors in variables: the p1' column carries the derivative of the pressure noise,
        # variance sigma_p^2 ||h||^2 (h = the SG derivative filter); its sum is removed from X^T X
        h = savgol_coeffs(odd_window(round(window_s / dt), 5, rec.n), 3, deriv=1, delta=dt)
        noise_var += float(np.sum((Vd1 + A1 * xp[m]) ** 2)) * noise_std(rec.p1) ** 2 * float(h @ h)
        Xs.append(X)
        Ys.append(A1 * xpd[m])
        used.append((rec.source, int(m.sum())))
    n = sum(u[1] for u in used)
    if n < 200:
        raise IdentificationError(f"bulk-modulus needs positive-valve samples (x_v > {xv_min:g} V) of sinusoidal "
                                  f"open-loop tests: found {n} in {len(recordings)} recording(s), need at least 200")
    X = np.vstack(Xs)
    Y = np.concatenate(Ys)
    if bias_correction:
        XtX = X.T @ X
        XtX[0, 0] -= noise_var
        a = np.linalg.solve(XtX, X.T @ Y)
        r = Y - X @ a
        s2 = float(r @ r) / max(Y.size - 2, 1)
        se = np.sqrt(np.clip(np.diag(np.linalg.inv(XtX)) * s2, 0, None))
        rms = float(np.sqrt(np.mean(r * r)))
    else:
        a, se, rms = linear_lsq(X, Y)
    inv_beta, Cv = a
    if not (inv_beta > 0 and Cv > 0):
        raise IdentificationError(f"bulk-modulus fit is not physical (1/beta = {inv_beta:.3g}, Cv = {Cv:.3g}): "
                                  "the data do not excite the pressure dynamics (need a sinusoidal valve test)")
    beta = 1.0 / inv_beta
    out = IdentResult("bulk-modulus")
    out.add("beta", beta, se[0] * beta ** 2, "Pa", "eq. 3.28-3.29", update=True)
    out.add("Cv", Cv, se[1], "m^3/(s V sqrt(Pa))", "eq. 3.28-3.29", update=True)
    out.notes.append(f"{n} positive-valve samples (x_v > {xv_min:g} V) from " +
                     ", ".join(f"{s} ({k})" for s, k in used))
    out.notes.append(f"V1 = dead_volume_1 {Vd1:g} m^3 + A1 x_p (base parameters); derivatives: Savitzky-Golay, "
                     f"cubic, {window_s * 1e3:.0f} ms window (unbiased, noise-averaging, no phase lag)")
    out.notes.append(f"residual rms of A1 x_p' {rms:.3g} m^3/s; Ps from "
                     f"{'the p_s column' if any(r.p_s is not None for r in recordings) else 'supply_pressure'}")
    yfit = X @ a

    def plot(fig):
        ax1, ax2 = fig.subplots(2, 1)
        k = np.arange(Y.size)
        ax1.plot(k, Y, "k.", ms=1, label="A1 x_p' (measured)")
        ax1.plot(k, yfit, "r-", lw=0.8, label="eq. 3.27 fit")
        ax1.set_ylabel("m^3/s")
        ax1.set_xlabel("positive-valve sample")
        ax1.legend()
        ax2.plot(Y, yfit, "k.", ms=1)
        lim = [min(Y.min(), yfit.min()), max(Y.max(), yfit.max())]
        ax2.plot(lim, lim, "r-")
        ax2.set_xlabel("measured")
        ax2.set_ylabel("fit")
        ax1.set_title(f"beta = {beta:.4g} Pa, Cv = {Cv:.4g}")

    out.plot = plot
    return out
