"""The thesis' closed-loop experiments (chapter VII) on the simulated plant.

Gains. The thesis uses lambda1 8, lambda2 32, eps 0.1 and eta 1e4 (step) /
5e4 (sine) but gives no sample rate. Inside the boundary layer
``s' = -(K/eps) s``; a 1 ms loop resolves that only for (K/eps) Ts < ~2, and
the thesis' K/eps = 1e5 (step) needs Ts < 20 us. At 1 kHz the thesis' eps
leaves the boundary-layer law chattering almost like the switching law (the
demo prints the numbers). We keep lambda1, lambda2 and eta and raise eps
tenfold (1.0 for the step, 5.0 for the sine: K/eps = 1e4 1/s for both),
which is the nearest setting that removes the chattering at this rate.

Robustness (:func:`robustness`). Each case also runs the plant at full
command (is the target reachable, and when) and accounts the friction's
energy (``integrator.friction_dissipation``: has the non-passive LuGre model
released energy). A miss is explained only from these computed facts:
unreachable, energy-releasing friction, or a controller limitation. The
one miss without released energy on the corrected simulator is sigma1 = 1e5
with stiction x1.25: the bristle damping (10x the controller's model)
dominates pre-sliding, so the piston creeps (v ~ F/sigma1) and the
boundary-layer loop is a lightly damped ~1.3 rad/s mode there; halving eps
(twice the layer's gain K/eps) lets it settle. Tried and rejected (measured):
an integral term on the sliding surface (hunting with the stiction, steady-
state error up to 0.9 mm at sigma1 1e4) and an adaptive switching gain
(limit cycles, 0.2 mm at sigma1 100).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..control.proportional import ProportionalGains
from ..control.references import THESIS_SINE, Step
from ..control.sliding_mode import SlidingModeGains
from ..model.passivity import passivity
from .closed_loop import simulate_closed_loop, simulate_open_loop
from .metrics import step_metrics, total_variation_per_second, tracking_metrics

THESIS_STEP_GAINS = SlidingModeGains(lambda1=8.0, lambda2=32.0, eta=1.0e4, eps=0.1, switching_law="sat")
THESIS_SINE_GAINS = SlidingModeGains(lambda1=8.0, lambda2=32.0, eta=5.0e4, eps=0.1, switching_law="sat")
STEP_GAINS_1KHZ = SlidingModeGains()  # the project's default gains at 1 kHz
SINE_GAINS_1KHZ = SlidingModeGains(lambda1=8.0, lambda2=32.0, eta=5.0e4, eps=5.0, switching_law="sat")

STEP_START = 0.05  # m, mid-lower stroke
STEP_SIZE = 0.02  # m, thesis figure 7.5
SINE = dataclasses.replace(THESIS_SINE, offset=0.05)  # thesis 7.3.2
ROBUSTNESS_SIGMA1 = (100.0, 300.0, 1.64e3, 1.0e4, 1.0e5, 8.0e5)  # 100, 300: inside the passivity bound
ROBUSTNESS_STICTION_SCALE = (0.75, 1.25)


def _tol(tolerance) -> dict:
    return {} if tolerance is None else {"rtol": tolerance[0], "atol": tolerance[1]}


def step_reference(start: float = STEP_START, size: float = STEP_SIZE) -> Step:
    """The thesis' step reference (figure 7.5).

    Parameters
    ----------
    start : float, optional
        Position before the step [m] (default 0.05 m).
    size : float, optional
        Step amplitude [m] (default 0.02 m).

    Returns
    -------
    Step
        Unfiltered step at t = 0 s.
    """
    return Step(start=start, amplitude=size)


def run_step(params, gains, duration: float = 5.0, sensors=None, seed: int = 1, model_params=None,
             start: float = STEP_START, size: float = STEP_SIZE, tolerance=None):
    """The 20 mm step (figure 7.5): (SimResult, step metrics). ``tolerance`` (rtol, atol) sets the
    simulator's error test (None: its defaults).

    Parameters
    ----------
    params : PlantParameters
        True plant.
    gains : SlidingModeGains or ProportionalGains
        Controller gains.
    duration : float, optional
        Simulated time [s].
    sensors : SensorModel, optional
        Measurement model (None: exact).
    seed : int, optional
        Noise seed.
    model_params : PlantParameters, optional
        The controller's model (None: the plant).
    start, size : float, optional
        Step start and amplitude [m].
    tolerance : tuple of float, optional
        (rtol, atol).

    Returns
    -------
    tuple
        (SimResult, :func:`~.metrics.step_metrics` dict plus ``tv_u_per_s`` [V/s]).
    """
    r = simulate_closed_loop(params, gains, step_reference(start, size), duration, model_params=model_params,
                             sensors=sensors, seed=seed, **_tol(tolerance))
    m = step_metrics(r.t, r["x_p_true"], start + size, size, x_ref=r["x_ref"])
    m["tv_u_per_s"] = total_variation_per_second(r.t, r["u"])
    return r, m


def run_sine(params, gains, duration: float = 15.0, sensors=None, seed: int = 1, tolerance=None):
    """The thesis' sine tracking run (section 7.3.2, offset 0.05 m).

    Parameters
    ----------
    params : PlantParameters
        True plant (the controller's model too).
    gains : SlidingModeGains or ProportionalGains
        Controller gains.
    duration : float, optional
        Simulated time [s].
    sensors : SensorModel, optional
        Sensor noise and quantisation (None: ideal sensors).
    seed : int, optional
        Seed of the sensor noise.
    tolerance : tuple of float, optional
        (rtol, atol) of the simulator's error test (None: its defaults).

    Returns
    -------
    tuple
        (:class:`~hydraulic_ros.sim.closed_loop.SimResult`, metrics dict: ``rms_error_m``,
        ``max_error_m`` [m] after the first 1 s, ``tv_u_per_s`` [V/s]).
    """
    r = simulate_closed_loop(params, gains, SINE, duration, sensors=sensors, seed=seed, **_tol(tolerance))
    m = tracking_metrics(r.t, r["x_p_true"], r["x_ref"], skip_s=1.0)
    m["tv_u_per_s"] = total_variation_per_second(r.t, r["u"])
    return r, m


def chattering(params, gains, duration: float = 5.0, sensors=None, tolerance=None) -> dict:
    """Total variation of u per second on the 20 mm step: sgn law against sat law.

    Parameters
    ----------
    params : PlantParameters
        Plant.
    gains : SlidingModeGains
        Gains (the switching law is replaced).
    duration : float, optional
        Simulated time [s].
    sensors : SensorModel, optional
        Measurement model.
    tolerance : tuple of float, optional
        (rtol, atol).

    Returns
    -------
    dict
        ``tv_sgn_per_s``, ``tv_sat_per_s`` [V/s], ``ratio`` [1].
    """
    g_sgn = gains.replace(switching_law="sgn")
    g_sat = gains.replace(switching_law="sat")
    _, m_sgn = run_step(params, g_sgn, duration, sensors, tolerance=tolerance)
    _, m_sat = run_step(params, g_sat, duration, sensors, tolerance=tolerance)
    return {"tv_sgn_per_s": m_sgn["tv_u_per_s"], "tv_sat_per_s": m_sat["tv_u_per_s"],
            "ratio": m_sgn["tv_u_per_s"] / max(m_sat["tv_u_per_s"], 1e-12)}


SSE_BOUND_M = 1e-4  # the robustness bound on the SMC's steady-state error [m]
RELEASE_TOLERANCE_J = 1e-6  # friction dissipation below -this counts as released energy [J]


@dataclass
class LawResult:
    """One controller's run in a robustness case (SI units)."""

    steady_state_error_m: float
    rms_error_m: float
    released_energy_j: float  # largest amount by which the friction's dissipation went negative (0: none)
    meets: bool = False
    why: str = ""

    @property
    def released(self) -> bool:
        """True when the friction released more than ``RELEASE_TOLERANCE_J`` [J] in the run."""
        return self.released_energy_j > RELEASE_TOLERANCE_J


@dataclass
class RobustnessCase:
    """A robustness case: true plant's sigma1 and stiction scale, the controller's model at the
    defaults. ``smc`` is the demo's 1 kHz law (eps 1.0), ``smc_eps05`` the same law with the
    boundary layer halved, ``p`` the thesis' proportional baseline. ``reachable``/``reach_time_s``
    come from a run at full command, ``friction_released_energy``/``_j`` from all four runs."""

    sigma1: float
    stiction_scale: float
    passivity_bound: float  # alpha2 alpha0 / alpha1 of the true plant [N s/m]
    passive: bool  # sigma1 within that bound
    reachable: bool
    reach_time_s: float | None
    full_command_end_m: float
    friction_released_energy: bool
    friction_released_energy_j: float
    smc: LawResult
    smc_eps05: LawResult
    p: LawResult

    @property
    def meets(self) -> bool:
        """True when the 1 kHz SMC meets the steady-state bound ``SSE_BOUND_M`` [m] in this case."""
        return self.smc.meets

    @property
    def why(self) -> str:
        """Why the SMC run meets or misses the bound (text naming errors in m)."""
        return self.smc.why

    def to_dict(self) -> dict:
        """JSON-able summary: the case's fields, each law's steady-state and RMS errors [m], released energies [J]."""
        d = {k: v for k, v in self.__dict__.items() if k not in ("smc", "smc_eps05", "p")}
        d.update(smc_steady_state_error_m=self.smc.steady_state_error_m, smc_rms_error_m=self.smc.rms_error_m,
                 p_steady_state_error_m=self.p.steady_state_error_m, p_rms_error_m=self.p.rms_error_m,
                 meets=self.meets, why=self.why,
                 smc_eps05={k: getattr(self.smc_eps05, k) for k in ("steady_state_error_m", "rms_error_m", "meets", "why")},
                 released_energy_j={"smc": self.smc.released_energy_j, "smc_eps05": self.smc_eps05.released_energy_j,
                                    "p": self.p.released_energy_j})
        return d


def released_energy(run) -> float:
    """How far the friction's dissipation (work against friction minus the bristle storage
    sigma0 z^2/2) went below zero in ``run`` [J]; 0 for a passive run.

    Parameters
    ----------
    run : SimResult
        A run with ``meta["friction_dissipated_min_j"]``.

    Returns
    -------
    float
        Released energy [J], >= 0.
    """
    return max(0.0, -float(run.meta["friction_dissipated_min_j"]))


def full_command_reach(params, start: float, target: float, duration: float, tolerance=None):
    """Open loop at full command toward ``target`` from rest at ``start``: (reach time [s] or None,
    end position [m], released energy [J]).

    Parameters
    ----------
    params : PlantParameters
        Plant (``u_max`` [V] is the full command).
    start, target : float
        Start and target positions [m].
    duration : float
        Run length [s].
    tolerance : tuple of float, optional
        (rtol, atol).

    Returns
    -------
    tuple
        (reach time [s] or None, end position [m], released energy [J]).
    """
    u = np.full(int(round(duration / 1e-3)), params["u_max"] * (1.0 if target >= start else -1.0))
    r = simulate_open_loop(params, u, initial_position=start, **_tol(tolerance))
    x = r["x_p_true"]
    hit = np.nonzero(x >= target if target >= start else x <= target)[0]
    return (float(r.t[hit[0]]) if hit.size else None), float(x[-1]), released_energy(r)


def _judge(law: LawResult, p_rms: float, case: dict) -> None:
    """Set ``law.meets`` and, for a miss, ``law.why`` from the computed facts of the case."""
    sse_ok = law.steady_state_error_m < SSE_BOUND_M
    rms_ok = law.rms_error_m < p_rms
    law.meets = sse_ok and rms_ok
    if law.meets:
        return
    mm = 1e3
    if not case["reachable"]:
        law.why = (f"unreachable: at full command the piston moves from {case['start'] * mm:.1f} mm only to "
                   f"{case['end'] * mm:.2f} mm in {case['duration']:g} s, short of the {case['target'] * mm:.1f} mm target")
    elif law.released:
        law.why = (f"energy-releasing friction: in this run the work done against friction minus the bristle storage "
                   f"sigma0 z^2/2 went {law.released_energy_j:.3g} J below zero (sigma1 is {case['ratio']:.3g}x the "
                   f"passivity bound {case['bound']:.0f} N s/m)")
    else:
        parts = []
        if not sse_ok:
            parts.append(f"steady-state error {law.steady_state_error_m * mm:.3f} mm >= {SSE_BOUND_M * mm:g} mm")
        if not rms_ok:
            parts.append(f"RMS error {law.rms_error_m * mm:.2f} mm not below the P baseline's {p_rms * mm:.2f} mm")
        extra = ""
        if not sse_ok and not case["passive"]:
            extra = (f"; no energy released in this run, but sigma1 is {case['ratio']:.3g}x the passivity bound: the "
                     "bristle damping dominates pre-sliding, where the boundary layer's gain sets how fast the piston creeps")
        law.why = "controller limitation: " + ", ".join(parts) + extra


def robustness(params, gains, duration: float = 8.0, progress=None, start: float = STEP_START,
               size: float = STEP_SIZE, tolerance=None) -> list[RobustnessCase]:
    """sigma1 and stiction (alpha0, alpha1) of the true plant varied, the controller's model kept
    at ``params``; 20 mm step, ``duration`` s. ``gains`` is the SMC law; it also runs with its
    boundary layer halved (``eps / 2``) and against the thesis' P controller.

    Parameters
    ----------
    params : PlantParameters
        The controller's model and the base of the true plants.
    gains : SlidingModeGains
        The SMC law.
    duration : float, optional
        Step run length [s].
    progress : callable, optional
        Called with one line per case.
    start, size : float, optional
        Step start and amplitude [m].
    tolerance : tuple of float, optional
        (rtol, atol).

    Returns
    -------
    list of RobustnessCase
        One per (sigma1, stiction scale).
    """
    cases = []
    target = start + size
    for s1 in ROBUSTNESS_SIGMA1:
        for sc in ROBUSTNESS_STICTION_SCALE:
            plant = params.replace(sigma1=s1, alpha0=params["alpha0"] * sc, alpha1=params["alpha1"] * sc)
            pc = passivity(plant)
            reach_t, x_end, rel_full = full_command_reach(plant, start, target, duration, tolerance)
            laws = {}
            for name, g in (("smc", gains), ("smc_eps05", gains.replace(eps=0.5 * gains.eps)), ("p", ProportionalGains())):
                r, m = run_step(plant, g, duration, model_params=params, start=start, size=size, tolerance=tolerance)
                laws[name] = LawResult(m["steady_state_error_m"], m["rms_error_m"], released_energy(r))
            released = max(rel_full, *(lr.released_energy_j for lr in laws.values()))
            facts = dict(reachable=reach_t is not None, start=start, end=x_end, target=target, duration=duration,
                         passive=pc.passive, ratio=pc.ratio, bound=pc.bound)
            for name in ("smc", "smc_eps05"):
                _judge(laws[name], laws["p"].rms_error_m, facts)
            case = RobustnessCase(s1, sc, pc.bound, pc.passive, reach_t is not None, reach_t, x_end,
                                  released > RELEASE_TOLERANCE_J, released, laws["smc"], laws["smc_eps05"], laws["p"])
            cases.append(case)
            if progress:
                progress(f"robustness sigma1={s1:g} stiction x{sc}: SMC sse {case.smc.steady_state_error_m * 1e3:.3f} mm "
                         f"(eps/2: {case.smc_eps05.steady_state_error_m * 1e3:.3f} mm), RMS {case.smc.rms_error_m * 1e3:.2f} "
                         f"mm; P RMS {case.p.rms_error_m * 1e3:.2f} mm; reach {reach_t}; released {released:.3g} J")
    return cases
