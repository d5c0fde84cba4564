"""The generator cases that prove the catalogue on the project's own simulator (besides the shared
recordings, the headline proof): one list, used by the suite (``test/test_diagnose_generator.py``,
a subset over a range of seeds) and by ``hydraulic-bench sweep`` (every case, every seed).

Each case conceals one effect in a closed-loop recording of the generator (:mod:`.generator`),
behind a model whose beta, Cv, alpha0, alpha2 and sigma1 are each 10 % off, with rig-like sensors;
the diagnosis is told the project's defaults. A case is right when the verdict names the effect
with its main parameter within :data:`PARAMETER_TOLERANCE` of the injected value.
"""
from __future__ import annotations

from dataclasses import dataclass

PARAMETER_TOLERANCE = 0.3  # relative error of the main parameter that counts as right


@dataclass(frozen=True)
class ProofCase:
    """One concealed effect: ``effect`` at ``size`` (as its module's ``inject`` takes it), the
    reported main parameter ``parameter`` and its true value ``value`` (None: checked otherwise),
    the loop (``smc`` or ``p``) and 60 Hz hum. ``expected`` is the outcome the case proves: ``right``
    (named, main parameter within tolerance), or ``unexplained`` for an effect the balances cannot
    model in that recording but must not misname or miss (a mismatch reported, no effect named)."""

    effect: str
    size: object
    parameter: str
    value: float | None
    controller: str = "smc"
    hum: bool = False
    expected: str = "right"


CATALOGUE = (
    ProofCase("valve_transport_delay", 2e-3, "delay", 2e-3, "smc", True),
    ProofCase("internal_leakage", 3e-12, "coefficient", 3e-12, "p"),
    ProofCase("internal_leakage", ("turbulent", 1e-9), "coefficient", 1e-9, "smc"),
    ProofCase("valve_deadband", 0.2, "width", 0.2, "p", True),
    ProofCase("valve_asymmetry", 0.75, "ratio", 0.75, "smc"),
    ProofCase("supply_pressure_drop", 1.5e10, "supply_droop", 1.5e10, "p"),
    ProofCase("entrained_air", 0.1, "air_fraction", 0.1, "smc", True),
    ProofCase("pressure_sensor_offset", ("p2", 2e4), "offset", 2e4, "p"),
    ProofCase("pressure_sensor_gain", ("p2", 1.04), "gain", 1.04, "smc"),
    ProofCase("sensor_lag", 5e-3, "time_constant", 5e-3, "p", True),
    ProofCase("sensor_lag", (2.5e-3, 2), "time_constant", 2.5e-3, "smc"),
    ProofCase("payload_mass", 4.0, "mass", 4.0, "p"),
    ProofCase("load_spring", (3000.0, 0.06), "stiffness", 3000.0, "smc", True),
    ProofCase("friction_drift", 0.01, "rate", 0.01, "p"),
    ProofCase("position_dependent_friction", 4.0, "gradient", 4.0, "smc"),
    ProofCase("position_dependent_friction", {"height": 0.8, "width": 0.012}, "position_m", None, "p", True),
    ProofCase("direction_dependent_friction", 1.3, "ratio", 1.3, "smc"),
    ProofCase("valve_null_bias", -0.1, "bias", -0.1, "p"),
    # pump ripple: a line in the supplied chamber's pressure rate; the thesis' soft oil (beta 1.8 MPa)
    # and 920 N s/m of viscous friction leave a ripple at f about A beta Cv |x_v| / (2 V sqrt(Ps - p)
    # 2 pi f) of chamber pressure, so only low frequencies or large amplitudes show above 2 kPa of noise
    ProofCase("supply_pressure_ripple", (6e4, 4.0), "amplitude", 6e4, "smc", True),
    ProofCase("supply_pressure_ripple", (1.5e5, 12.0), "amplitude", 1.5e5, "smc"),
    # a stiff spring whose baseline calibration runs to its bounds
    ProofCase("load_spring", (8000.0, 0.05), "stiffness", 8000.0, "p", True),
    # rig structure the thesis model leaves out (the sizes of the shared structural recordings s03-s08)
    ProofCase("pressure_line", (1.5e9, 6e-6), "resistance", 1.5e9, "p"),
    ProofCase("pressure_dependent_friction", 5e-5, "coefficient", 5e-5, "smc"),
    # a lightly damped load rings by up to 1.8 mm against a piston that stick-slips: the ring's force is
    # taken up by the seal's bristle damping at 30 Hz, which a friction model fed 1 kHz positions cannot
    # resolve (docs/design/structural_effects.md), so the tool must report a mismatch and name nothing
    ProofCase("load_compliance", (0.35, 30.0, 0.004), "frequency_hz", 30.0, "p", expected="unexplained"),
    ProofCase("valve_underlap", 0.35, "width", 0.35, "smc", True),
    ProofCase("position_sensor_nonlinearity", (-0.6, 0.07), "quadratic", -0.6, "p"),
    ProofCase("thermal_drift", (-0.08 / 30.0, -0.3 / 30.0, 1e-12 / 30.0), "alpha2_rate", -0.01, "smc"),
)
"""Every effect at a moderate size (the sizes of the single-effect proofs)."""

EXTREME = (
    ProofCase("direction_dependent_friction", 0.75, "ratio", 0.75, "p"),
    ProofCase("position_dependent_friction", {"height": -0.4, "width": 0.025}, "position_m", None, "smc"),
    ProofCase("load_spring", (8000.0, 0.07), "stiffness", 8000.0, "smc"),
    ProofCase("valve_null_bias", -0.2, "bias", -0.2, "smc"),
    ProofCase("valve_asymmetry", 1.25, "ratio", 1.25, "p"),
    ProofCase("internal_leakage", ("turbulent", 5e-10), "coefficient", 5e-10, "p"),
    ProofCase("sensor_lag", (3e-3, 2), "time_constant", 3e-3, "p"),
    ProofCase("payload_mass", 6.0, "mass", 6.0, "smc"),
    ProofCase("friction_drift", -0.01, "rate", -0.01, "smc"),
)
"""The catalogue's other end (the first sweep outside the suite: docs/results/diagnosis.md, the generator's cases)."""

SMALL = (
    ProofCase("valve_deadband", 0.1, "width", 0.1, "smc"),
    ProofCase("valve_transport_delay", 1.5e-3, "delay", 1.5e-3, "p"),
    ProofCase("sensor_lag", 2e-3, "time_constant", 2e-3, "smc"),
    ProofCase("payload_mass", 1.0, "mass", 1.0, "p"),
    ProofCase("internal_leakage", 5e-13, "coefficient", 5e-13, "smc"),
    ProofCase("load_spring", (1500.0, 0.06), "stiffness", 1500.0, "p"),
    ProofCase("valve_null_bias", 0.05, "bias", 0.05, "smc"),
    ProofCase("valve_asymmetry", 0.9, "ratio", 0.9, "p"),
    ProofCase("direction_dependent_friction", 1.15, "ratio", 1.15, "smc"),
    ProofCase("pressure_sensor_gain", ("p1", 0.98), "gain", 0.98, "p"),
    ProofCase("friction_drift", 0.005, "rate", 0.005, "smc"),
    ProofCase("pressure_sensor_offset", ("p1", -5e3), "offset", -5e3, "p"),
    ProofCase("supply_pressure_drop", 5e9, "supply_droop", 5e9, "smc"),
    ProofCase("entrained_air", 0.03, "air_fraction", 0.03, "p"),
)
"""Small sizes, near what the sensors can show (the second sweep: docs/results/diagnosis.md, the generator's cases)."""

SETS = {"catalogue": CATALOGUE, "extreme": EXTREME, "small": SMALL}
MODEL_OFF = 0.1  # each of beta, Cv, alpha0, alpha2, sigma1 off by this share (random signs, seeded)
DURATION = 20.0  # s per recording


def generate_case(case: ProofCase, seed: int, duration: float = DURATION, chain=None):
    """The recording of one case (seeded): (Recording, injected size). A bump without a given
    centre is put just below the run's start position (inside the stroke both spans cover)."""
    import numpy as np

    from ..model.parameters import load_parameters
    from .generator import generate, model_off

    p = load_parameters()
    size = case.size
    if case.effect == "position_dependent_friction" and isinstance(size, dict) and "position" not in size:
        x0 = generate(None, duration=1.0, seed=seed).x_p[0]
        size = dict(size, position=float(np.round(x0 - 0.005, 4)))
    rec = generate({case.effect: size}, duration=duration, seed=seed, controller=case.controller,
                   params=model_off(p, MODEL_OFF, seed), hum=1000.0 if case.hum else 0.0, chain=chain)
    return rec, size


def judge_case(case: ProofCase, size, verdict: dict) -> tuple[str, float | None]:
    """(``right``, ``ambiguous``, ``unexplained``, ``none`` or ``wrong``; the main parameter's relative
    error where named, or the position error [m] of a bump)."""
    v = verdict
    if v["effect"] == case.effect:
        got = v["params"].get(case.parameter)
        if case.parameter == "position_m":
            err = abs(got - size["position"])
            return ("right" if err <= 0.005 else "wrong"), err
        true = case.value
        if case.effect == "sensor_lag" and isinstance(size, tuple) and v["params"].get("order") == 1:
            true = 2 * true  # a second-order lag read as one first-order lag carries the total
        err = abs(got - true) / abs(true)
        return ("right" if err <= PARAMETER_TOLERANCE else "wrong"), err
    if v["effect"] == "ambiguous":
        return ("ambiguous" if case.effect in v.get("between", []) else "wrong"), None
    if v["effect"] in ("none", "unexplained"):
        return v["effect"], None
    return "wrong", None
