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
:meth:`Diagnosis.ripple_sensitivity`), so what a recording can show falls as 1/f: :func:`limit`
gives, per frequency, the smallest amplitude whose line would reach the verdict's significance
on the validation span (``amplitude_pa``), reported under ``detection_limits`` in every report.
The residual changes by a line, not slow structure: ``periodic`` (effect size per sample)."""
import numpy as np

from ..fitting import Param
from .base import Effect, Variant

F_MIN, F_MAX = 0.5, 450.0  # Hz searched
LIMIT_FREQUENCIES = (5.0, 10.0, 25.0, 50.0, 100.0, 200.0)  # Hz at which the detection limit is reported
A_MAX = 2.5e5  # Pa: a pump ripple is a few per cent of the supply; larger would mimic a supply drop


def _guess(dg, variant):
    """The frequency whose flow-weighted line is strongest in the rate of the baseline pressure residual
    (a matched filter: FFT of residual rate times the pressure-rate sensitivity to the supply)."""
    f, phase, amp = dg.ripple_line(F_MIN, F_MAX)
    return [(amp, f, phase), (amp, f, phase + np.pi / 2)]


def limit(dg, frequencies=LIMIT_FREQUENCIES) -> dict:
    """Detection limit of a supply ripple in this recording: per frequency [Hz] of ``frequencies``
    (default :data:`LIMIT_FREQUENCIES`), the amplitude [Pa] whose line in the validation span's chamber residuals
    (window-integrated, window means removed, as the hydraulic balance sees it; averaged over the
    phase) reaches the verdict's held-out significance :data:`~..verdict.SIGNIFICANT_GAIN` against
    the recording's pressure noise. A ripple below it cannot be named from this recording, however
    it is modelled: measure ``p_s``."""
    from ..verdict import SIGNIFICANT_GAIN
    m = dg.model
    idx, k = dg.ripple_sensitivity("val")
    t = m.rec.t[idx]
    out = {}
    for f in frequencies:
        w = 2.0 * np.pi * f
        energy = 0.0
        for trig in (np.sin, np.cos):
            for c in ("p1", "p2"):
                b = np.cumsum(k[c] * trig(w * t), axis=1) * m.dt
                b -= b.mean(axis=1, keepdims=True)
                energy += 0.5 * float(np.sum(b * b)) / dg.heldout_sigma[c] ** 2
        out[f"{f:g}"] = float(np.sqrt(SIGNIFICANT_GAIN / energy)) if energy > 0 else float("inf")
    ps = dg.cal[0]["supply_pressure"]
    said = ", ".join(f"{a / 1e3:.3g} kPa at {f} Hz ({100 * a / ps:.2g} % of the supply)" for f, a in out.items()
                     if f in ("10", "50")) or ", ".join(f"{a / 1e3:.3g} kPa at {f} Hz" for f, a in out.items())
    return {"amplitude_pa": out, "significant_gain": SIGNIFICANT_GAIN,
            "statement": (f"a supply ripple would need at least {said} to show in this recording (the chambers "
                          "integrate it: the limit grows with the frequency); measure p_s to test for a smaller one")}


EFFECT = Effect(
    name="supply_pressure_ripple", kind="plant", subsystems=("hydraulic",),
    variants=(Variant("", (Param("amplitude", "plant:supply_ripple_amplitude", "Pa", 0.0, A_MAX, 1e4),
                           Param("frequency", "plant:supply_ripple_frequency", "Hz", F_MIN, F_MAX, 0.01),
                           Param("phase", "plant:supply_ripple_phase", "rad", -20.0, 20.0, 0.05))),),
    signature="a line at the pump frequency in the supplied chamber's pressure rate, proportional to the opening",
    separating_test="measure p_s (or p1 with the piston blocked and the spool open): the line is on the supply",
    meaning="periodic supply pressure", lookalikes=("supply_pressure_drop",), guess=_guess, periodic=True,
    limit=limit)
