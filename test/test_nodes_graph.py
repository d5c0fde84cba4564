"""Whole graph over DDS in lockstep (plant_sim, friction_estimator, smc_controller in their own
processes, driven by the setpoint command) against the in-process simulation.

Tolerances: the step must reproduce ``simulate_closed_loop`` (same law, gains, parameters, n_sub)
to within 1e-6 m per sample (it is bit-identical in practice) and its metrics within 1 % or 0.05 mm.
The sine (``setpoint sine`` publishes ``/hydraulic/setpoint_trajectory`` with the analytic
derivatives; plant_sim's /clock and so the trajectory samples come every 10 ms of simulated time and
the controller Taylor-extrapolates them to each sample) must reproduce ``simulate_closed_loop`` with
the analytic ``Sine`` (t0 = end of the step, i.e. the same run in one call) to within 1e-5 m per
sample (measured: ~1.5e-6 m, the extrapolation's jerk error) and its RMS / max error within 1 % or
5 um; the whole run must equal the in-process replay (analytic derivatives) to within 1e-5 m."""
import math

import numpy as np
import pytest
import rosutil  # noqa: F401 - isolated ROS_DOMAIN_ID, localhost discovery

from hydraulic_ros.cli.graph_demo import in_process_metrics, run_graph_demo



STEP_S, SINE_S = 2.0, 3.0


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    return run_graph_demo(str(tmp_path_factory.mktemp("graph")), step_duration=STEP_S, sine_duration=SINE_S)


def close(a, b, rel=0.01, abs_=5e-5):
    return abs(a - b) <= max(abs_, rel * abs(b))


def test_step_matches_in_process(demo):
    ip = in_process_metrics(step_duration=STEP_S, sine_duration=SINE_S)
    ref = ip["_step_result"]["x_p_true"]
    s = demo["_series"]
    n = int(round(STEP_S / 1e-3))
    assert np.max(np.abs(s["x_p"][:n] - ref[:n])) < 1e-6
    for k in ("steady_state_error_m", "rms_error_m", "overshoot_pct"):
        assert close(demo["step"][k], ip["step"][k]), (k, demo["step"], ip["step"])
    assert abs(demo["step"]["settling_time_s"] - ip["step"]["settling_time_s"]) <= 0.002
    assert s["x_p"][n - 1] == pytest.approx(0.07, abs=2e-3)  # the piston went there


def test_sine_matches_in_process_with_analytic_derivatives(demo):
    run = demo["_run"]
    ip = run["in_process"]["sine_after_step"]
    assert run["reference_max_abs_diff_m"] < 1e-9  # the controller's x_d is the analytic sine
    assert run["in_process_max_abs_diff_m"] < 1e-5, run["in_process_max_abs_diff_m"]
    for k in ("rms_error_m", "max_error_m"):
        assert close(demo["sine"][k], ip[k], rel=0.01, abs_=5e-6), (k, demo["sine"], ip)


def test_whole_run_is_the_in_process_replay(demo):
    run = demo["_run"]
    assert run["replay_max_abs_diff_m"] < 1e-5
    for k in ("rms_error_m", "max_error_m"):
        assert close(demo["sine"][k], run["replay_metrics"]["sine"][k])
    assert set(demo) >= {"step", "sine"}
    assert set(demo["step"]) == {"settling_time_s", "overshoot_pct", "steady_state_error_m", "rms_error_m"}
    assert all(math.isfinite(v) for v in demo["sine"].values())
    assert all(c == 0 for c in run["exit_codes"].values()), run["exit_codes"]
