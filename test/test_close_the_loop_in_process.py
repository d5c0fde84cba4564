"""Issue 13: the cycle's in-process twin (``run_close_the_loop_in_process``: the numba estimator and
law the nodes run, the plant simulator plant_sim steps, the same references, identification gain,
diagnosis command and decisions) for the effects of item 4; passive friction (sigma1 300 N s/m) as
on the graph (test_close_the_loop.py runs the null bias there). The README's table is the graph's
(``hydraulic-demo --close-the-loop EFFECT --sigma1 300``).

Tolerances: the twin over the noise seeds 1, 11, 21, 31, 41 (``hydraulic-bench close-loop-sweep
--json``, docs/results/accuracy.md; a cycle uses noise_seed, + 1, + 2), each figure's three-sigma
bound over them (mean -+ 3 sd, rounded outward), the worst seed in brackets:

- sine RMS drop: null bias >= 77 % (79.8 %, seed 41; the README's "drops 80 %"), deadband 85 %
  (88.1 %, 41), load spring 92 % (93.5 %, 41);
- loaded parameter against the hidden one: null bias 9.1 % (-3.8 %, seed 1), deadband width 6.6 %
  (+2.5 %, 21), spring stiffness 1.4 % (-0.7 %, 41), spring position 0.13 % (+0.07 %, 41);
- null bias, step steady-state error after / before <= 0.19 (0.14, seed 1);
- nothing hidden: verdict none on all seeds, sine RMS before <= 17 um (15.7), |after - before|
  <= 6 um (3.9 um, seed 21);
- p1 offset -15 kPa: named on all seeds, the offset within 1.7 % (+1.2 %, seed 21); it costs the
  sine 1.38-1.45x the clean run's RMS (bound 1.54x);
- payload 3 kg: named on seeds 1, 11, 21 (mass within 0.6 %; the after run 9.5-9.7x worse,
  rolled back), `ambiguous` with payload_mass leading on 31 and 41 (nothing loaded).

The suite runs seed 1 of each (a cycle costs ~20 s of CPU, most of it the diagnosis). The twin
runs the diagnosis (hydraulic_ros/diagnose): these spreads must be measured again when it changes.
"""
import pytest

from hydraulic_ros.cli.close_loop import ROLLBACK_RATIO, run_close_the_loop_in_process

SEED = 1
# effect: (least sine RMS drop, {loaded parameter: relative tolerance against the hidden value})
COMPENSABLE = {
    "valve_null_bias": (0.77, {"valve_null_bias": 0.091}),
    "valve_deadband": (0.85, {"deadband_width": 0.066}),
    "load_spring": (0.92, {"load_spring_stiffness": 0.014, "load_spring_position": 0.0013}),
}
_CACHE: dict = {}


@pytest.fixture(scope="module")
def cycles(tmp_path_factory):
    def run(effect):
        if effect not in _CACHE:
            _CACHE[effect] = run_close_the_loop_in_process(effect, str(tmp_path_factory.mktemp(effect)), sigma1=300.0,
                                                           noise_seed=SEED, log=lambda m: None)
        return _CACHE[effect]
    return run


@pytest.mark.parametrize("effect", list(COMPENSABLE))
def test_compensable_effect_is_named_loaded_and_tracking_improves(cycles, effect):
    r = cycles(effect)
    min_drop, tolerance = COMPENSABLE[effect]
    assert r.verdict["effect"] == effect, r.verdict["statement"]
    assert set(tolerance) == set(r.hidden)
    for name, value in r.hidden.items():
        assert r.loaded_params[name]["new"] == pytest.approx(value, rel=tolerance[name]), name
    assert r.refused is None and r.kept
    assert r.improvement() >= min_drop, (r.before["sine"], r.after["sine"])
    if effect == "valve_null_bias":  # README: step steady-state error 0.077 -> 0.007 mm
        sse = [x["step"]["steady_state_error_m"] for x in (r.before, r.after)]
        assert sse[1] <= 0.19 * sse[0], sse


def test_pressure_offset_is_found_and_costs_no_tracking(cycles):
    """The -15 kPa offset on p1: found (named, or leading an ambiguous pair with the gain error,
    which the graph run's pressure range cannot tell apart; then nothing is loaded and the
    separating test is printed), and the controller's kinematic observer already absorbs most of
    it (a constant force error becomes 'friction'): the hidden offset costs the sine at most 1.54x
    the clean run."""
    r = cycles("pressure_sensor_offset")
    v = r.verdict
    assert v["effect"] == "pressure_sensor_offset" or (v["effect"] == "ambiguous" and v["leading"] == "pressure_sensor_offset")
    assert v["params"]["offset"] == pytest.approx(-15000.0, rel=0.017)
    if v["effect"] == "ambiguous":
        assert r.loaded_params == {} and "vent both chambers" in r.not_loaded["(all)"]
    assert r.before["sine"]["rms_error_m"] <= 1.54 * cycles("none").before["sine"]["rms_error_m"]


def test_payload_is_named_and_a_worse_controller_is_rolled_back(cycles):
    """Payload 3 kg: named with its mass; the 7x heavier model raises the loop gain on s sevenfold,
    the valve saturates and the sine tracks worse (graph: 0.42 -> 4.05 mm), so the old model is put
    back (kept false; docs/results/diagnosis.md, Closing the loop). On two seeds of five the diagnosis calls it
    ambiguous with payload_mass leading instead: then nothing is loaded."""
    r = cycles("payload_mass")
    v = r.verdict
    if v["effect"] == "ambiguous":
        assert v["leading"] == "payload_mass" and r.loaded_params == {} and r.kept
        return
    assert v["effect"] == "payload_mass", v["statement"]
    assert r.loaded_params["mass"]["new"] == pytest.approx(3.5, rel=0.01)
    assert r.after["sine"]["rms_error_m"] > ROLLBACK_RATIO * r.before["sine"]["rms_error_m"]
    assert not r.kept


def test_nothing_hidden_changes_nothing(cycles):
    r = cycles("none")
    assert r.verdict["effect"] == "none", r.verdict["statement"]
    assert set(r.loaded_params) <= {"beta", "Cv", "alpha0", "alpha1", "alpha2", "sigma1"}  # recalibration only
    b, a = r.before["sine"]["rms_error_m"], r.after["sine"]["rms_error_m"]
    assert b <= 17e-6  # the passive plant tracks to ~15 um
    assert abs(a - b) <= 6e-6, (b, a)  # within the sensor noise (x_p 5 um std)


def test_cycle_judges_both_runs_on_the_position_with_the_loaded_lvdt_correction():
    """What the graph cycle judges tracking on: nothing of the position sensor loaded -> the measured
    position; a loaded LVDT nonlinearity (q -0.6 1/m about 0.07 m, s07's) -> the measured position with it
    undone, so a piston truly at 0.09 m, read 0.08976 m, is judged at 0.09 m (before and after alike)."""
    from hydraulic_ros.cli.close_loop import judged_position

    assert judged_position({}) is None
    assert judged_position({"valve_null_bias": {"old": 0.0, "new": 0.12}}) is None
    art = judged_position({"position_sensor_quadratic": {"old": 0.0, "new": -0.6},
                           "position_sensor_centre": {"old": 0.07, "new": 0.07}})
    measured = 0.09 - 0.6 * (0.09 - 0.07) ** 2
    assert measured == pytest.approx(0.08976, abs=1e-12)
    assert art.true_position(measured) == pytest.approx(0.09, abs=1e-12)
