"""supply_pressure_ripple: periodic supply pressure from the pump, Ps + A sin(2 pi f t + phase)
(plant extensions ``supply_ripple_amplitude``, ``supply_ripple_frequency``, ``supply_ripple_phase``).

Shows in the hydraulic balance as a line at f in the pressure rate of whichever chamber the spool
connects to supply, growing with the opening (a sensor's mains hum is at 50/60 Hz on the sensor,
whatever the spool does). The chambers integrate the flow, so a ripple is attenuated by f: a
measured p_s is the direct test. At 1 kHz with 2 kPa of pressure noise a ripple of tens of kPa at
tens of Hz moves a chamber by tens of Pa: below what a recording shows (the shared recording c8
shows nothing above noise in any balance; the verdict there is none). Fitted from a matched-filter
frequency search; the amplitude is bounded (``A_MAX``) so that a ripple cannot pose as a supply drop.

The chamber's residual is the integral of ``k(t) A sin(2 pi f t)`` (``k`` from
:meth:`~..evaluation.Evaluator.supply_sensitivity`), so what a recording can show falls as 1/f: :func:`limit`
gives, per frequency, the smallest amplitude whose line would reach the verdict's significance
on the validation span (``amplitude_pa``), reported under ``detection_limits`` in every report.
The residual changes by a line, not slow structure: ``periodic`` (effect size per sample)."""
import numpy as np

from ..fitting import Param
from ..thresholds import SIGNIFICANT_GAIN
from .base import Effect, Variant

F_MIN, F_MAX = 0.5, 450.0  # Hz searched
LIMIT_FREQUENCIES = (5.0, 10.0, 25.0, 50.0, 100.0, 200.0)  # Hz at which the detection limit is reported
A_MAX = 2.5e5  # Pa: a pump ripple is a few per cent of the supply; larger would mimic a supply drop
A_MAX_SEARCH = 2e5  # Pa: the matched filter's amplitude start is capped below A_MAX


def strongest_line(ev, f_lo: float, f_hi: float, candidates: int = 40) -> tuple:
    """The strongest supply-ripple line in the fit span's baseline pressure residual: a matched filter.

    A ripple ``A sin(w t + phase)`` on the supply changes the pressure rate of the chamber the
    spool connects to supply by ``k(t) A sin(w t + phase)`` with ``k = beta/V Cv |x_v| / (2
    sqrt(Ps - p))`` (:meth:`~..evaluation.Evaluator.supply_sensitivity`), so a window's pressure
    residual carries its integral (minus the window's mean: each window's initial pressures are
    estimated). The correlation of the residual ``y`` with that integrated basis equals the Fourier
    transform of ``k(t) Y(t) dt``, where ``Y`` is the reverse cumulative sum of the window's
    mean-free residual: one FFT gives every frequency. Its power times ``w^2`` (the basis' norm falls
    as ``1/w^2``) ranks the frequencies; the best ``candidates`` local maxima (away from the mains
    hum found on the sensors) are then fitted exactly by linear least squares on the two integrated
    basis columns, and the largest reduction of the residual's sum of squares wins.
    (Differentiating the residual instead turns the pressure noise blue and the search then picks a
    spurious line near the Nyquist frequency.)

    Parameters
    ----------
    ev : Evaluator
        The recording's evaluator, calibrated.
    f_lo, f_hi : float
        Frequency band searched [Hz].
    candidates : int
        Spectral peaks refined by the exact fit.

    Returns
    -------
    (float, float, float)
        Frequency [Hz], phase [rad] and amplitude [Pa, at most ``A_MAX``] of the best line.
    """
    m = ev.model
    idx, k = ev.supply_sensitivity("fit")
    dt = m.dt
    t = m.rec.t[idx]
    n = int(idx.max()) + 1
    g = np.zeros(n)
    res = {c: np.nan_to_num(ev.fit_residual(c)) for c in ("p1", "p2")}  # a spike's sample counts as 0
    for c in ("p1", "p2"):
        y = res[c] - res[c].mean(axis=1, keepdims=True)
        rev = np.cumsum(y[:, ::-1], axis=1)[:, ::-1]
        np.add.at(g, idx.ravel(), (k[c] * rev * dt).ravel())
    nfft = 4 * n
    spec = np.fft.rfft(g, nfft)
    f = np.fft.rfftfreq(nfft, dt)
    score = np.abs(spec) ** 2 * f ** 2
    band = (f >= f_lo) & (f <= f_hi)
    for h in m.hum.values():  # a line at the sensors' hum frequency is the hum's
        band &= np.abs(f - h["frequency_hz"]) > 0.5
    peaks = np.flatnonzero(band[1:-1] & (score[1:-1] >= score[:-2]) & (score[1:-1] >= score[2:])) + 1
    if peaks.size == 0:
        return float(0.5 * (f_lo + f_hi)), 0.0, 0.0
    peaks = peaks[np.argsort(score[peaks])[::-1][:candidates]]
    yv = np.concatenate([res["p1"].ravel(), res["p2"].ravel()])
    best = (-np.inf, float(f[peaks[0]]), 0.0, 0.0)
    for fi in f[peaks]:
        w = 2.0 * np.pi * fi
        cols = []
        for trig in (np.sin, np.cos):
            parts = []
            for c in ("p1", "p2"):
                b = np.cumsum(k[c] * trig(w * t), axis=1) * dt
                parts.append((b - b.mean(axis=1, keepdims=True)).ravel())
            cols.append(np.concatenate(parts))
        X = np.stack(cols, axis=1)
        coef, *_ = np.linalg.lstsq(X, yv, rcond=None)
        gain = float(yv @ yv - np.sum((yv - X @ coef) ** 2))
        if gain > best[0]:
            best = (gain, float(fi), float(np.arctan2(coef[1], coef[0])), float(np.hypot(coef[0], coef[1])))
    _, fr, phase, amp = best
    return fr, phase, float(min(amp, A_MAX_SEARCH))


def _guess(ev, variant):
    """Starts from the strongest line (:func:`strongest_line`), at two phases."""
    f, phase, amp = strongest_line(ev, F_MIN, F_MAX)
    return [(amp, f, phase), (amp, f, phase + np.pi / 2)]


def limit(ev, frequencies=LIMIT_FREQUENCIES) -> dict:
    """Detection limit of a supply ripple in this recording: per frequency [Hz] of ``frequencies``
    (default :data:`LIMIT_FREQUENCIES`), the amplitude [Pa] whose line in the validation span's chamber residuals
    (window-integrated, window means removed, as the hydraulic balance sees it; averaged over the
    phase) reaches the verdict's held-out significance :data:`~..thresholds.SIGNIFICANT_GAIN` against
    the recording's pressure noise. A ripple below it cannot be named from this recording, however
    it is modelled: measure ``p_s``."""
    m = ev.model
    idx, k = ev.supply_sensitivity("val")
    t = m.rec.t[idx]
    out = {}
    for f in frequencies:
        w = 2.0 * np.pi * f
        energy = 0.0
        for trig in (np.sin, np.cos):
            for c in ("p1", "p2"):
                b = np.cumsum(k[c] * trig(w * t), axis=1) * m.dt
                b -= b.mean(axis=1, keepdims=True)
                wb = ev.noise[c].innovations(b)  # the line as the whitened held-out statistic sees it
                energy += 0.5 * float(np.sum(wb * wb))
        out[f"{f:g}"] = float(np.sqrt(SIGNIFICANT_GAIN / energy)) if energy > 0 else float("inf")
    ps = ev.cal[0]["supply_pressure"]
    said = ", ".join(f"{a / 1e3:.3g} kPa at {f} Hz ({100 * a / ps:.2g} % of the supply)" for f, a in out.items()
                     if f in ("10", "50")) or ", ".join(f"{a / 1e3:.3g} kPa at {f} Hz" for f, a in out.items())
    return {"amplitude_pa": out, "significant_gain": SIGNIFICANT_GAIN,
            "statement": (f"a supply ripple would need at least {said} to show in this recording (the chambers "
                          "integrate it: the limit grows with the frequency); measure p_s to test for a smaller one")}


def _inject(value, base):
    """``(amplitude [Pa], frequency [Hz])``."""
    amp, f = value
    return {"supply_ripple_amplitude": float(amp), "supply_ripple_frequency": float(f)}


EFFECT = Effect(
    name="supply_pressure_ripple", kind="plant", subsystems=("hydraulic",),
    variants=(Variant("", (Param("amplitude", "plant:supply_ripple_amplitude", "Pa", 0.0, A_MAX, 1e4),
                           Param("frequency", "plant:supply_ripple_frequency", "Hz", F_MIN, F_MAX, 0.01),
                           Param("phase", "plant:supply_ripple_phase", "rad", -20.0, 20.0, 0.05))),),
    signature="a line at the pump frequency in the supplied chamber's pressure rate, proportional to the opening",
    separating_test="measure p_s (or p1 with the piston blocked and the spool open): the line is on the supply",
    meaning="periodic supply pressure", lookalikes=("supply_pressure_drop",), guess=_guess, periodic=True,
    limit=limit,
    example=(1.2e5, 6.0), example_source="shared recording s12: 120 kPa at 6 Hz", injection=_inject,
    not_compensated="supply ripple is not compensated")
