"""The thesis' closed-loop experiments (chapter VII) on the simulated plant.

Gains. The thesis uses lambda1 8, lambda2 32, eps 0.1 and eta 1e4 (step) /
5e4 (sine) but gives no sample rate. Inside the boundary layer
``s' = -(K/eps) s``; a 1 ms loop resolves that only for (K/eps) Ts < ~2, and
the thesis' K/eps = 1e5 (step) needs Ts < 20 us. At 1 kHz the thesis' eps
leaves the boundary-layer law chattering almost like the switching law (the
demo prints the numbers). We keep lambda1, lambda2 and eta and raise eps
tenfold (1.0 for the step, 5.0 for the sine: K/eps = 1e4 1/s for both),
which is the nearest setting that removes the chattering at this rate.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..control.proportional import ProportionalGains
from ..control.references import Sine, Step
from ..control.sliding_mode import SlidingModeGains
from .closed_loop import simulate_closed_loop
from .metrics import step_metrics, total_variation_per_second, tracking_metrics

THESIS_STEP_GAINS = SlidingModeGains(lambda1=8.0, lambda2=32.0, eta=1.0e4, eps=0.1, switching_law="sat")
THESIS_SINE_GAINS = SlidingModeGains(lambda1=8.0, lambda2=32.0, eta=5.0e4, eps=0.1, switching_law="sat")
STEP_GAINS_1KHZ = SlidingModeGains(lambda1=8.0, lambda2=32.0, eta=1.0e4, eps=1.0, switching_law="sat")
SINE_GAINS_1KHZ = SlidingModeGains(lambda1=8.0, lambda2=32.0, eta=5.0e4, eps=5.0, switching_law="sat")

STEP_START = 0.05  # m, mid-lower stroke
STEP_SIZE = 0.02  # m, thesis figure 7.5
SINE = Sine(amplitude=0.02, omega=0.5, phase=math.pi / 4.0, offset=0.05)  # thesis 7.3.2
ROBUSTNESS_SIGMA1 = (1.64e3, 1.0e4, 1.0e5, 8.0e5)
ROBUSTNESS_STICTION_SCALE = (0.75, 1.25)


def step_reference(start: float = STEP_START, size: float = STEP_SIZE) -> Step:
    return Step(start=start, amplitude=size)


def run_step(params, gains, duration: float = 5.0, sensors=None, seed: int = 1, model_params=None,
             start: float = STEP_START, size: float = STEP_SIZE):
    r = simulate_closed_loop(params, gains, step_reference(start, size), duration, model_params=model_params,
                             sensors=sensors, seed=seed)
    m = step_metrics(r.t, r["x_p_true"], start + size, size, x_ref=r["x_ref"])
    m["tv_u_per_s"] = total_variation_per_second(r.t, r["u"])
    return r, m


def run_sine(params, gains, duration: float = 15.0, sensors=None, seed: int = 1):
    r = simulate_closed_loop(params, gains, SINE, duration, sensors=sensors, seed=seed)
    m = tracking_metrics(r.t, r["x_p_true"], r["x_ref"], skip_s=1.0)
    m["tv_u_per_s"] = total_variation_per_second(r.t, r["u"])
    return r, m


def chattering(params, gains, duration: float = 5.0, sensors=None) -> dict:
    """Total variation of u per second on the 20 mm step: sgn law against sat law."""
    g_sgn = SlidingModeGains(gains.lambda1, gains.lambda2, gains.eta, gains.eps, "sgn", gains.uncertainty_bound)
    g_sat = SlidingModeGains(gains.lambda1, gains.lambda2, gains.eta, gains.eps, "sat", gains.uncertainty_bound)
    _, m_sgn = run_step(params, g_sgn, duration, sensors)
    _, m_sat = run_step(params, g_sat, duration, sensors)
    return {"tv_sgn_per_s": m_sgn["tv_u_per_s"], "tv_sat_per_s": m_sat["tv_u_per_s"],
            "ratio": m_sgn["tv_u_per_s"] / max(m_sat["tv_u_per_s"], 1e-12)}


@dataclass
class RobustnessCase:
    sigma1: float
    stiction_scale: float
    smc_steady_state_error_m: float
    smc_rms_error_m: float
    p_rms_error_m: float
    p_steady_state_error_m: float
    meets: bool
    why: str

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def robustness(params, gains, duration: float = 8.0, progress=None) -> list[RobustnessCase]:
    """sigma1 and stiction (alpha0, alpha1) of the true plant varied, the
    controller's model kept at ``params``; 20 mm step, ``duration`` s."""
    cases = []
    passivity = params["alpha2"] * params["alpha0"] / params["alpha1"]
    for s1 in ROBUSTNESS_SIGMA1:
        for sc in ROBUSTNESS_STICTION_SCALE:
            plant = params.replace(sigma1=s1, alpha0=params["alpha0"] * sc, alpha1=params["alpha1"] * sc)
            _, m = run_step(plant, gains, duration, model_params=params)
            _, mp = run_step(plant, ProportionalGains(), duration, model_params=params)
            meets = m["steady_state_error_m"] < 1e-4 and m["rms_error_m"] < mp["rms_error_m"]
            why = ""
            if not meets:
                if s1 >= 1e5:
                    v_max = 1500.0 / (s1 + params["alpha2"])
                    why = (f"physics: with sigma1 = {s1:g} N s/m the bristle damping holds the piston in pre-sliding "
                           f"(v <= F/sigma1 ~ {v_max * 1e3:.1f} mm/s at full pressure) and the LuGre model is far past "
                           f"its passivity bound sigma1 < alpha2 alpha0/alpha1 = {passivity:.0f} N s/m (negative "
                           "damping in the Stribeck region: stick-slip); no controller gain changes that")
                else:
                    why = "does not meet the bound; see the plots"
            cases.append(RobustnessCase(s1, sc, m["steady_state_error_m"], m["rms_error_m"], mp["rms_error_m"],
                                        mp["steady_state_error_m"], meets, why))
            if progress:
                progress(f"robustness sigma1={s1:g} stiction x{sc}: SMC sse {m['steady_state_error_m'] * 1e3:.3f} mm, "
                         f"RMS {m['rms_error_m'] * 1e3:.2f} mm; P RMS {mp['rms_error_m'] * 1e3:.2f} mm")
    return cases

