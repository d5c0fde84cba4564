"""Two effects at once where a third imitates their sum (issue 17 item 4: never a wrong name).

The three recordings of ``hydraulic-bench pairs`` (:data:`hydraulic_ros.cli.bench_diagnose.PAIRS`, its
seeds 300 + index, model 10 % off, rig sensors) that were named wrongly on 2026-12-21, made and
diagnosed here exactly as the benchmark makes them; the benchmark itself runs all 22 pairs
(docs/results/diagnosis.md: right 1, partly right 18, wrong 0, missed 3 on 2026-12-25).

- friction_drift 0.01 + internal_leakage 3e-12 (was: pressure_sensor_gain 1.008, a small gain that
  whitened the weak balances beside a stronger friction drift): both named, each main parameter within
  the catalogue's 30 % (measured 0.01046, +4.6 %, and 2.81e-12, -6.3 %).
- valve_transport_delay 2 ms + payload_mass 3 kg and supply_pressure_drop 1.5e10 + payload_mass 4 kg
  (were: a pressure-sensor gain or offset beside the other effect, within 1-6 % of the payload on the
  joint model): ``ambiguous`` between the payload and the pressure-sensor offset, the other effect
  named with its main parameter within 30 % (measured 1.991 ms, 1.41e10).

All three diagnoses run once in a module fixture (``workers.pool_size`` processes).
"""
import pytest
from workers import pool_size

from hydraulic_ros.cli.bench_diagnose import PAIRS, classify_pair
from hydraulic_ros.cli.processes import single_threaded_pool
from hydraulic_ros.diagnose.proofs import PARAMETER_TOLERANCE

DRIFT_AND_LEAK, DELAY_AND_PAYLOAD, DROP_AND_PAYLOAD = 3, 7, 11
MAIN = {"friction_drift": "rate", "internal_leakage": "coefficient", "valve_transport_delay": "delay",
        "supply_pressure_drop": "supply_droop"}


def _run(i):
    """(index, verdict JSON) of pair ``i`` as ``hydraulic-bench pairs`` makes and diagnoses it."""
    from hydraulic_ros.cli.bench_diagnose import pair_job, pair_recording
    from hydraulic_ros.diagnose.engine import diagnose

    rec, p = pair_recording(pair_job(i))
    return i, diagnose(rec, p, log=lambda m: None).to_json()["verdict"]


@pytest.fixture(scope="module")
def verdicts():
    with single_threaded_pool(pool_size()) as pool:
        return dict(pool.map(_run, [DRIFT_AND_LEAK, DELAY_AND_PAYLOAD, DROP_AND_PAYLOAD]))


def _truth(i):
    a, va, b, vb = PAIRS[i]
    return {a: va, b: vb}


def _named_within_tolerance(v, truth):
    for e in v["effects"]:
        value = e["params"][MAIN[e["effect"]]]
        assert abs(value / truth[e["effect"]] - 1.0) <= PARAMETER_TOLERANCE, (e["effect"], value, truth[e["effect"]])


def test_drift_and_leak_are_both_named_not_a_sensor_gain(verdicts):
    v, truth = verdicts[DRIFT_AND_LEAK], _truth(DRIFT_AND_LEAK)
    assert classify_pair(set(truth), v["effect"], [e["effect"] for e in v["effects"]], v.get("between") or []) == "right", \
        v["statement"][:400]
    _named_within_tolerance(v, truth)


@pytest.mark.parametrize("i", [DELAY_AND_PAYLOAD, DROP_AND_PAYLOAD])
def test_payload_tied_with_a_pressure_offset_is_ambiguous_and_the_other_effect_named(verdicts, i):
    v, truth = verdicts[i], _truth(i)
    other = next(n for n in truth if n != "payload_mass")
    assert v["effect"] == "ambiguous", v["statement"][:400]
    assert {"payload_mass", "pressure_sensor_offset"} <= set(v["between"]), v["between"]
    assert [e["effect"] for e in v["effects"]] == [other], v["effects"]
    _named_within_tolerance(v, truth)
