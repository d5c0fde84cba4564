"""More cases from the project's own generator (the shared recordings are the headline proof, see
test_diagnose_shared.py): every catalogue effect concealed in closed loop (sliding-mode law or the
thesis' proportional controller), behind a model whose beta, Cv, alpha0, alpha2 and sigma1 are each
10 % off (the diagnosis is told the project's defaults), recorded through a rig-like sensor chain
(noise, 16-bit quantisation, 60 Hz hum on some), the plant integrated by the simulator's Rosenbrock
method at 0.25 ms (the diagnosis' hydraulic replay is a midpoint rule at 1 ms, its force balance an
equation error). Clean recordings of the same kind must give ``none``.

All diagnoses run once in a module fixture, two processes at a time (one under pytest-xdist:
``workers.pool_size``).
"""

import pytest
from workers import pool_size

from hydraulic_ros.cli.processes import single_threaded_pool

DURATION = 20.0
# (effect, injected value, reported main parameter, true value of it, controller, hum)
CASES = [
    ("valve_transport_delay", 2e-3, "delay", 2e-3, "smc", True),
    ("internal_leakage", 3e-12, "coefficient", 3e-12, "p", False),
    ("internal_leakage", ("turbulent", 1e-9), "coefficient", 1e-9, "smc", False),
    ("valve_deadband", 0.2, "width", 0.2, "p", True),
    ("valve_asymmetry", 0.75, "ratio", 0.75, "smc", False),
    ("supply_pressure_drop", 1.5e10, "supply_droop", 1.5e10, "p", False),
    ("entrained_air", 0.1, "air_fraction", 0.1, "smc", True),
    ("pressure_sensor_offset", ("p2", 2e4), "offset", 2e4, "p", False),
    ("pressure_sensor_gain", ("p2", 1.04), "gain", 1.04, "smc", False),
    ("sensor_lag", 5e-3, "time_constant", 5e-3, "p", True),
    ("sensor_lag", (2.5e-3, 2), "time_constant", 2.5e-3, "smc", False),
    ("payload_mass", 4.0, "mass", 4.0, "p", False),
    ("load_spring", (3000.0, 0.06), "stiffness", 3000.0, "smc", True),
    ("friction_drift", 0.01, "rate", 0.01, "p", False),
    ("position_dependent_friction", 4.0, "gradient", 4.0, "smc", False),
    ("position_dependent_friction", {"height": 0.8, "width": 0.012}, "position_m", None, "p", True),
    ("direction_dependent_friction", 1.3, "ratio", 1.3, "smc", False),
    ("valve_null_bias", -0.1, "bias", -0.1, "p", False),
    # pump ripple: a line in the supplied chamber's pressure rate; the thesis' soft oil (beta 1.8 MPa)
    # and 920 N s/m of viscous friction leave a ripple at f about A beta Cv |x_v| / (2 V sqrt(Ps - p)
    # 2 pi f) of chamber pressure, so only low frequencies or large amplitudes show above 2 kPa of noise
    ("supply_pressure_ripple", (6e4, 4.0), "amplitude", 6e4, "smc", True),
    ("supply_pressure_ripple", (1.5e5, 12.0), "amplitude", 1.5e5, "smc", False),
    # a stiff spring whose baseline calibration runs to its bounds (alpha0 267, alpha2 307): the joint
    # polish needs 41-60 Levenberg-Marquardt iterations on this recording (6 stopped at 2105 N/m)
    ("load_spring", (8000.0, 0.05), "stiffness", 8000.0, "p", True),
]
JOB_OF = {20: 292}  # case index -> job number (seed 10 + job) where a case needs a particular recording
NULLS = [("smc", 0.0, True), ("p", 0.0, False), ("smc", 0.1, False), ("p", 0.1, True), ("smc", 0.05, False),
         ("p", 0.15, False)]


def _diagnose_case(args):
    """(index, report) of one generated recording (runs in a worker process)."""
    import numpy as np

    from hydraulic_ros.diagnose.engine import diagnose
    from hydraulic_ros.diagnose.generator import generate, model_off
    from hydraulic_ros.model.parameters import load_parameters

    i, effect, value, controller, off, hum = args
    P = load_parameters()
    seed = 10 + i
    if effect == "position_dependent_friction" and isinstance(value, dict):
        # a bump just below the start position: inside the stroke both spans cover
        x0 = generate(None, duration=1.0, seed=seed).x_p[0]
        value = dict(value, position=float(np.round(x0 - 0.005, 4)))
    rec = generate({effect: value} if effect else None, duration=DURATION, seed=seed, controller=controller,
                   params=model_off(P, off, seed) if off else None, hum=1000.0 if hum else 0.0)
    result = diagnose(rec, P, log=lambda m: None)
    rep = result.to_json()
    rep["_injected"] = value
    if effect == "supply_pressure_ripple":  # the report's detection limit, at the injected frequency
        from hydraulic_ros.diagnose.effects.supply_pressure_ripple import limit
        rep["_limit_pa"] = limit(result.evaluator, (value[1],))["amplitude_pa"][f"{value[1]:g}"]
    return i, rep


@pytest.fixture(scope="module")
def reports():
    jobs = [(JOB_OF.get(i, i), e, v, c, 0.1, h) for i, (e, v, _, _, c, h) in enumerate(CASES)]
    jobs += [(100 + i, None, None, c, off, h) for i, (c, off, h) in enumerate(NULLS)]
    index = {JOB_OF.get(i, i): i for i in range(len(CASES))} | {100 + i: 100 + i for i in range(len(NULLS))}
    with single_threaded_pool(pool_size()) as pool:  # one numba thread per worker
        return {index[j]: rep for j, rep in pool.map(_diagnose_case, jobs)}


@pytest.mark.parametrize("i", range(len(CASES)), ids=[f"{c[0]}-{c[4]}-{i}" for i, c in enumerate(CASES)])
def test_concealed_effect_named_with_its_parameter(reports, i):
    effect, value, pname, true, _, _ = CASES[i]
    rep = reports[i]
    v = rep["verdict"]
    assert v["effect"] == effect, v["statement"]
    got = v["params"][pname]
    if pname == "position_m":
        true = rep["_injected"]["position"]
        assert abs(got - true) <= 0.005, (got, true)
        assert abs(v["params"]["width_m"] - 0.012) <= 0.3 * 0.012, v["params"]
    elif effect == "sensor_lag" and isinstance(value, tuple) and v["params"]["order"] == 1:
        # a second-order lag that the recording does not tell from a first-order one: the first-order
        # form then carries the total lag (the sum of the two time constants)
        assert abs(got - 2 * true) <= 0.3 * 2 * true, (got, v["params"])
    else:
        assert abs(got - true) <= 0.3 * abs(true), (pname, got, true)
    if effect == "supply_pressure_ripple":
        assert abs(v["params"]["frequency"] - value[1]) <= 0.01 * value[1], v["params"]
        # the report's detection limit predicts the held-out gain: SIGNIFICANT_GAIN (A / limit)^2
        # (measured 244 vs 258 and 174 vs 162; a chi-square gain of ~200 scatters by ~2 sqrt(200) = 14 %)
        from hydraulic_ros.diagnose.thresholds import SIGNIFICANT_GAIN
        predicted = SIGNIFICANT_GAIN * (value[0] / rep["_limit_pa"]) ** 2
        assert abs(v["evidence"]["heldout_chi2_gain"] / predicted - 1.0) <= 0.25, (v["evidence"], predicted)
    if isinstance(value, tuple) and value[0] in ("p1", "p2"):
        assert v["params"]["channel"] == value[0]
    after = v["evidence"]["block_ratio_after"]
    assert max(after.values()) <= 2.5, after  # what is left is white at the noise level


@pytest.mark.parametrize("i", range(len(NULLS)), ids=[f"{c}-off{o:g}" for c, o, _ in NULLS])
def test_clean_recording_gives_none(reports, i):
    rep = reports[100 + i]
    assert rep["verdict"]["effect"] == "none", rep["verdict"]["statement"]


def test_every_effect_tried_and_lookalikes_ruled_out_by_evidence(reports):
    """Each report lists every catalogue effect; where a look-alike pair was both significant (offset
    vs gain, spring vs drift, leak vs null bias) the loser is refused with the reason recorded."""
    from hydraulic_ros.diagnose.effects import SHIPPED
    for i, rep in reports.items():
        assert {c["effect"] for c in rep["candidates"]} == set(SHIPPED), i
    offset = {c["effect"]: c for c in reports[7]["candidates"]}
    assert not offset["pressure_sensor_gain"]["explains"] and offset["pressure_sensor_gain"]["why_not"]
    gain = {c["effect"]: c for c in reports[8]["candidates"]}
    assert not gain["pressure_sensor_offset"]["explains"] and gain["pressure_sensor_offset"]["why_not"]
    drift = {c["effect"]: c for c in reports[13]["candidates"]}
    assert not drift["load_spring"]["explains"]
    leak = {c["effect"]: c for c in reports[1]["candidates"]}
    assert leak["valve_null_bias"]["heldout_chi2_gain"] > 60 and not leak["valve_null_bias"]["explains"]
