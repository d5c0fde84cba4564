"""More cases from the project's own generator (the shared recordings are the headline proof, see
test_diagnose_shared.py and test_diagnose_structural.py), each over a fixed range of seeds.

Three effects of :data:`hydraulic_ros.diagnose.proofs.CATALOGUE` whose claims need the generator
(the truth of every sample is known there), five seeds each: a pump ripple (its amplitude, its
frequency, and the report's detection limit as a predictor of the held-out gain), a stiff load spring
whose baseline calibration runs to its bounds, and a pressure-sensor gain error beside its look-alike
offset. Behind a model whose beta, Cv, alpha0, alpha2 and sigma1 are each 10 % off, the plant
integrated by the simulator's Rosenbrock method at 0.25 ms (the diagnosis' hydraulic replay is a
midpoint rule at 1 ms). And five clean recordings under a real rig's sensors (AR(1) pressure noise,
pole 0.95, and spikes): ``none``. The whole catalogue over five seeds each is ``hydraulic-bench
sweep --set catalogue`` (docs/results/diagnosis.md).

All diagnoses run once in a module fixture, two processes at a time (one under pytest-xdist:
``workers.pool_size``).
"""
import pytest
from workers import pool_size

from hydraulic_ros.cli.processes import single_threaded_pool
from hydraulic_ros.diagnose.proofs import CATALOGUE

SEEDS = range(5)
CASES = {"ripple": next(i for i, c in enumerate(CATALOGUE) if c.effect == "supply_pressure_ripple" and c.size[1] == 12.0),
         "stiff_spring": next(i for i, c in enumerate(CATALOGUE) if c.effect == "load_spring" and c.size[0] == 8000.0),
         "sensor_gain": next(i for i, c in enumerate(CATALOGUE) if c.effect == "pressure_sensor_gain")}
FIRST_SEED = 10


def _seed(i, k):
    return FIRST_SEED + 100 * i + k  # as hydraulic-bench sweep numbers them


def _run_case(args):
    """(key, report) of one generated recording (runs in a worker process)."""
    from hydraulic_ros.cli.bench_diagnose import sensor_chain
    from hydraulic_ros.diagnose.effects.supply_pressure_ripple import limit
    from hydraulic_ros.diagnose.engine import diagnose
    from hydraulic_ros.diagnose.generator import generate, model_off
    from hydraulic_ros.diagnose.proofs import generate_case, judge_case
    from hydraulic_ros.model.parameters import load_parameters

    kind, i, seed = args
    P = load_parameters()
    if kind == "clean":
        rec = generate(None, duration=20.0, seed=seed, controller=("smc", "p")[seed % 2], params=model_off(P, 0.1, seed),
                       chain=sensor_chain("rig", seed % 3 == 0))
        return (kind, seed), diagnose(rec, P, log=lambda m: None).to_json()
    case = CATALOGUE[i]
    rec, size = generate_case(case, seed)
    result = diagnose(rec, P, log=lambda m: None)
    rep = result.to_json()
    rep["_outcome"] = judge_case(case, size, rep["verdict"])
    if case.effect == "supply_pressure_ripple":  # the report's detection limit at the injected frequency
        rep["_limit_pa"] = limit(result.evaluator, (size[1],))["amplitude_pa"][f"{size[1]:g}"]
    return (kind, seed), rep


@pytest.fixture(scope="module")
def reports():
    jobs = [(kind, i, _seed(i, k)) for kind, i in CASES.items() for k in SEEDS]
    jobs += [("clean", None, 500 + k) for k in SEEDS]
    with single_threaded_pool(pool_size()) as pool:
        return dict(pool.map(_run_case, jobs))


def _reports_of(reports, kind):
    return [rep for (k, _), rep in sorted(reports.items()) if k == kind]


@pytest.mark.parametrize("kind", sorted(CASES))
def test_named_with_its_parameter_on_every_seed(reports, kind, record_property):
    """Named on all five seeds, the main parameter within 30 % of the truth, every balance at the noise
    level after it (block ratio at most 2.5); the worst seed's error is recorded in the test report."""
    record_property("worst_relative_error", max(rep["_outcome"][1] or 0.0 for rep in _reports_of(reports, kind)))
    for rep in _reports_of(reports, kind):
        outcome, err = rep["_outcome"]
        assert outcome == "right", (kind, outcome, err, rep["verdict"]["statement"][:300])
        after = rep["verdict"]["evidence"]["block_ratio_after"]
        assert max(after.values()) <= 2.5, after


def test_ripple_amplitude_frequency_and_detection_limit(reports):
    """The pump ripple (150 kPa at 12 Hz) over five seeds: the true amplitude inside the reported 95 %
    interval (measured half-widths 10-18 %) and within 15 % (measured 7-12 %: a held-out gain of about
    300 is near the detection limit), frequency within 0.5 % (worst 0.1 %); the report's detection limit predicts the first fold's
    held-out gain, SIGNIFICANT_GAIN (A / limit)^2, within 50 %: a rough figure (measured ratios gain /
    prediction 1.03, 1.11, 0.54, 0.86, 1.12 on seeds 1910-1914; a first-fold gain of ~200 scatters by
    ~2 sqrt(200) = 14 %, so seed 1912's 0.54 is the limit's own error: computed from the validation
    span's noise alone, it predicts 272 where the fit gains 148)."""
    from hydraulic_ros.diagnose.thresholds import SIGNIFICANT_GAIN

    case = CATALOGUE[CASES["ripple"]]
    amp, f = case.size
    for rep in _reports_of(reports, "ripple"):
        v = rep["verdict"]
        lo, hi = next(c for c in rep["candidates"] if c["effect"] == "supply_pressure_ripple")["ci95"]["amplitude"]
        assert lo <= amp <= hi, (lo, hi)
        assert abs(v["params"]["amplitude"] / amp - 1.0) <= 0.15, v["params"]
        assert abs(v["params"]["frequency"] / f - 1.0) <= 0.005, v["params"]
        predicted = SIGNIFICANT_GAIN * (amp / rep["_limit_pa"]) ** 2
        fold1 = next(c for c in rep["candidates"] if c["effect"] == "supply_pressure_ripple")["fold_gains"][0]
        assert abs(fold1 / predicted - 1.0) <= 0.5, (fold1, predicted)


def test_sensor_gain_beats_its_lookalike_offset(reports):
    """A p2 sensor gain of 1.04: the look-alike offset is fitted, significant or not, and refused with
    its reason recorded on every seed."""
    for rep in _reports_of(reports, "sensor_gain"):
        cands = {c["effect"]: c for c in rep["candidates"]}
        assert not cands["pressure_sensor_offset"]["explains"] and cands["pressure_sensor_offset"]["why_not"]


def test_clean_recordings_under_rig_sensors_give_none(reports):
    """Five clean recordings with AR(1) pressure noise (pole 0.95, 2 kPa rms) and spikes of 20 noise
    levels: ``none`` on all, the noise's correlation estimated (lag-1 within 0.05 of the true 0.95)
    and the spikes found."""
    for rep in _reports_of(reports, "clean"):
        assert rep["verdict"]["effect"] == "none", rep["verdict"]["statement"][:400]
        for ch in ("p1", "p2"):
            assert abs(rep["sensor_artefacts"]["noise"][ch]["lag1_correlation"] - 0.95) <= 0.05
        assert rep["sensor_artefacts"]["spikes"], rep["sensor_artefacts"]


def test_every_effect_tried(reports):
    """Each report lists every catalogue effect."""
    from hydraulic_ros.diagnose.effects import SHIPPED

    for rep in reports.values():
        assert {c["effect"] for c in rep["candidates"]} == set(SHIPPED)
