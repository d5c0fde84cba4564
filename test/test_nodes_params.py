"""Gains as ROS parameters over the parameter services (lockstep graph, separate processes)."""
import dataclasses

import numpy as np
import pytest
from rosutil import run_tool

from hydraulic_ros.cli.graph_demo import LockstepGraph, default_gains, replay

# DDS timing on a shared 2-core machine: a test that misses a deadline once is re-run (at
# most twice) before it counts as failed; a real regression fails all three runs.
pytestmark = pytest.mark.flaky(reruns=2, reruns_delay=1)



@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    g = LockstepGraph(str(tmp_path_factory.mktemp("params")))
    try:
        yield g
    finally:
        g.close()


def test_invalid_gains_refused_old_value_kept(graph):
    old = {n: graph.get_param("smc_controller", n) for n in ("eps", "lambda1", "switching_law")}
    for name, bad, why in (("eps", -1.0, "eps"), ("lambda1", 0.0, "unstable"), ("switching_law", "foo", "unknown")):
        ok, reason = graph.set_param("smc_controller", name, bad)
        assert not ok and why in reason, (name, reason)
        assert graph.get_param("smc_controller", name) == old[name]
    r = run_tool("hydraulic_ros.cli.param", ["set", "smc_controller", "eps", "-1"])
    assert r.returncode == 1 and "refused" in r.stderr and "Traceback" not in r.stderr
    assert graph.get_param("smc_controller", "eps") == old["eps"]


def test_gain_change_takes_effect_next_cycle(graph):
    r = run_tool("hydraulic_ros.cli.param", ["get", "smc_controller", "lambda2"])
    assert r.returncode == 0 and float(r.stdout) == default_gains().lambda2
    graph.setpoint(["step", "--target", "0.07"])
    graph.spin_for(0.3)
    graph.run_to(0.5)
    for name, value in (("lambda1", 4.0), ("lambda2", 8.0)):
        ok, reason = graph.set_param("smc_controller", name, value)
        assert ok, reason
    r = run_tool("hydraulic_ros.cli.param", ["set", "smc_controller", "eps", "2"])  # int literal -> double
    assert r.returncode == 0, r.stderr
    graph.run_to(1.5)
    t, x, sp, _ = graph.series()
    changed = dataclasses.replace(default_gains(), lambda1=4.0, lambda2=8.0, eps=2.0)
    x_sched, _ = replay(sp, gains_schedule={0: default_gains(), 500: changed})
    x_same, _ = replay(sp)
    assert np.max(np.abs(x - x_sched)) < 1e-6  # the new gains from sample 500 on, exactly
    assert np.max(np.abs(x - x_same)) > 5e-4  # and the response measurably differs from the old gains
