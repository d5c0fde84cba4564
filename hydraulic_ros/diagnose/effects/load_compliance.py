"""load_compliance: part of the moving mass (``load_mass`` [kg]) rides on the rod through a compliant
coupling with natural frequency ``frequency_hz`` [Hz] and damping ratio ``damping_ratio`` (plant
extensions ``load_mass``, ``load_frequency``, ``load_damping_ratio``).

Shows in the force balance while the piston slides: the load lags the piston through the coupling
and rings, lightly damped, so the rigid model's residual gains ``m_L (a_L - a_p)``, with the load
driven by the piston's position (:func:`..balances.load_coupling_force`): a line at the coupling's
frequency that decays over ``1 / (zeta w)`` after each jolt. The frequency is seeded from a scan
(:func:`_guess`). Look-alikes: a payload (a mass, no ring), a supply ripple (a line, but in the
pressures and without jolts).

Limit (measured, not tuned away): while the piston sticks, the ring's force is taken up by the seal's
bristle damping at the ring's frequency (on the generator's case 5.8 N at 30 Hz against 0.18 N of
pressure force, with 5 um of piston motion), which a friction model fed the smoothed 1 kHz positions
does not resolve; the balances then see a mismatch they cannot name, and the proof case expects
``unexplained`` (:data:`..proofs.CATALOGUE`). Shared recording s05 (0.35 kg at 30 Hz, damping
0.004) does not carry the ring at all: no line at 30 Hz in any channel (x_p peak over median 3.0
against 4.9 on the clean s01) and its truth's own twin replay stays at 2.5 noise levels outside the
bursts (below the 5 its README requires); the verdict ``none`` is right there, and no detection
limit claims the effect is ruled out."""
import numpy as np

from ..fitting import Param
from .base import Effect, Variant

SCAN_HZ = tuple(float(f) for f in range(8, 101, 2))  # coupling frequencies scanned for the seed
SCAN_DAMPING = (0.005, 0.02, 0.08)


def _guess(ev, variant):
    """Seeds (mass, frequency, damping) from the linearised fit of a small load at each frequency and
    damping of the scan: the force term is linear in the mass."""
    scored = []
    for f in SCAN_HZ:
        for z in SCAN_DAMPING:
            gain, m = ev.linear_gain("force", {"plant:load_mass": 0.05, "plant:load_frequency": f,
                                              "plant:load_damping_ratio": z}, "plant:load_mass")
            scored.append((gain, m, f, z))
    scored.sort(key=lambda s: -s[0])
    return [(float(np.clip(m, 1e-3, 0.9 * ev.nominal["mass"])), f, z) for _, m, f, z in scored[:2]]


EFFECT = Effect(
    name="load_compliance", kind="plant", subsystems=("force",),
    variants=(Variant("", (Param("load_mass", "plant:load_mass", "kg", 0.0, 100.0, 0.02),
                           Param("frequency_hz", "plant:load_frequency", "Hz", 2.0, 200.0, 0.5),
                           Param("damping_ratio", "plant:load_damping_ratio", "", 1e-4, 0.7, 0.002, log=True))),),
    signature="a lightly damped ring at one frequency in the force balance after every breakaway and reversal (while sliding)",
    separating_test=("tap the load (or step the valve) with the piston held: the ring's frequency and decay are "
                     "the coupling's; measure the load's own acceleration"),
    meaning="load on a compliant coupling: a lightly damped resonance",
    lookalikes=("payload_mass", "supply_pressure_ripple"), guess=_guess,
    example=(0.35, 30.0, 0.004), example_source="shared recording s05: 0.35 kg at 30 Hz, damping ratio 0.004",
    injection=lambda value, base: {"load_mass": float(value[0]), "load_frequency": float(value[1]),
                                   "load_damping_ratio": float(value[2])},
    not_compensated="a compliant load is not compensated (the law has no model of the coupling's mode)")
