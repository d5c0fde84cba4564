"""The loop benchmark's baseline: the echo process answers every ping over real DDS; the controller-cycle
benchmark counts what it says it times."""
import pytest
import rosutil  # noqa: F401 - isolated ROS_DOMAIN_ID, localhost discovery

from hydraulic_ros.cli.bench_echo import measure_round_trip



@pytest.mark.flaky(reruns=1, reruns_delay=1, reason="a ping over real DDS can miss its 0.1 s give-up while this 2-core machine is starved by other work")
def test_round_trip_answers_every_ping(tmp_path):
    r = measure_round_trip(n=200, rate_hz=500.0, log_dir=str(tmp_path))
    assert r["pings"] == 200 and r["lost"] == 0
    # two DDS hops between processes: more than a microsecond, far less than the 0.1 s give-up
    assert 1e-3 < r["p50_ms"] <= r["p99_ms"] < 100.0


def test_controller_cycle_benchmark_completes_a_cycle_per_sample():
    """The controller-cycle figure is per *cycle*: every sample fed (two pressures, then the joint
    state) must complete exactly one cycle, none of them late (stamps ahead of the clock)."""
    from hydraulic_ros.cli.bench_loop import run_controller_cycle_benchmark

    r = run_controller_cycle_benchmark(samples=300, repeats=2)
    assert r["cycles"] == 300 * 3 and r["late_cycles"] == 0
    assert len(r["repeats_us"]) == 2 and 0.0 < r["cycle_us"] < 1e6
