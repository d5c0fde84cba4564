"""Parameters over the parameter services (what ``ros2 param`` calls), lockstep graph in separate
processes: every shipped parameter file loads into its running node (the rclpy parser ``ros2 param
load`` uses, one request per file), a file with an invalid combination is refused as a whole when sent
atomically (old model kept), refused gains keep the old value, and an accepted gain change takes effect
on the next cycle (the run equals the in-process replay with the new gains from that sample on)."""
import dataclasses
import os

import numpy as np
import pytest
from rosutil import ROOT, run_tool, start_node, stop_all

from hydraulic_ros.cli.graph_demo import LockstepGraph, default_gains, replay
from hydraulic_ros.cli.param import get_parameters, load_parameter_file
from hydraulic_ros.model.parameters import write_parameter_file


CONFIG = os.path.join(ROOT, "config")


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    g = LockstepGraph(str(tmp_path_factory.mktemp("params")))
    try:
        yield g
    finally:
        g.close()


def load(graph, node, name, atomic=False):
    return load_parameter_file(graph.node, graph.node_name(node), os.path.join(CONFIG, name), timeout=10.0,
                               executor=graph.ex, atomic=atomic)


def test_every_shipped_file_loads_into_its_running_node(graph, tmp_path):
    for node, files in (("smc_controller", ("hydraulic_ros.yaml", "smc_controller.yaml")),
                        ("friction_estimator", ("hydraulic_ros.yaml", "friction_estimator.yaml")),
                        ("plant_sim", ("hydraulic_ros.yaml", "plant_sim.yaml"))):
        for f in files:
            results = load(graph, node, f)
            assert results and all(ok for _, ok, _ in results), (node, f, [r for r in results if not r[1]])
    # floats that YAML would read as strings were the old failure: eta 1.0e4 -> "expected '3' got '4'"
    assert graph.get_param("smc_controller", "eta") == 1.0e4 and graph.get_param("plant_sim", "beta") == 1.816e6
    # the bridge's file into a running bridge (unconfigured, where its transport keys may change)
    bridge = start_node("hydraulic_ros.nodes.hardware_bridge", log_dir=tmp_path)
    try:
        results = load_parameter_file(graph.node, "/hydraulic/hardware_bridge", os.path.join(CONFIG, "hardware_bridge.yaml"),
                                      timeout=20.0, executor=graph.ex)
        assert results and all(ok for _, ok, _ in results), [r for r in results if not r[1]]
    finally:
        stop_all([bridge])
    # the command-line tool does the same (exit 0, one line per parameter, as ros2 param load prints)
    r = run_tool("hydraulic_ros.cli.param", ["load", "/hydraulic/smc_controller", os.path.join(CONFIG, "smc_controller.yaml")])
    assert r.returncode == 0 and r.stdout.count("successful") == 12, (r.stdout, r.stderr)


def test_invalid_file_refused_as_a_whole_old_model_kept(graph, tmp_path):
    """A file (e.g. written by the diagnosis) whose combination fails validation: sent atomically it is
    refused with the reason, and the controller keeps its old model."""
    bad = tmp_path / "bad.yaml"
    write_parameter_file(str(bad), {"bore_diameter": 0.03, "rod_diameter": 0.031, "mass": 0.7})
    before = get_parameters(graph.node, "/hydraulic/smc_controller", ["bore_diameter", "rod_diameter", "mass"],
                            executor=graph.ex)
    results = load_parameter_file(graph.node, "/hydraulic/smc_controller", str(bad), executor=graph.ex, atomic=True)
    assert not any(ok for _, ok, _ in results) and "must be smaller than bore_diameter" in results[0][2]
    assert get_parameters(graph.node, "/hydraulic/smc_controller", list(before), executor=graph.ex) == before
    r = run_tool("hydraulic_ros.cli.param", ["load", "--atomic", "/hydraulic/smc_controller", str(bad)])
    assert r.returncode == 1 and "failed" in r.stderr and "Traceback" not in r.stderr


def test_invalid_gains_refused_old_value_kept(graph):
    old = {n: graph.get_param("smc_controller", n) for n in ("eps", "lambda1", "switching_law")}
    for name, bad, why in (("eps", -1.0, "eps"), ("lambda1", 0.0, "out of range Min: 5e-324"), ("switching_law", "foo", "unknown")):
        ok, reason = graph.set_param("smc_controller", name, bad)
        assert not ok and why in reason, (name, reason)
        assert graph.get_param("smc_controller", name) == old[name]
    r = run_tool("hydraulic_ros.cli.param", ["set", "/hydraulic/smc_controller", "eps", "-1"])
    assert r.returncode == 1 and "refused" in r.stderr and "Traceback" not in r.stderr
    assert graph.get_param("smc_controller", "eps") == old["eps"]
    r = run_tool("hydraulic_ros.cli.param", ["set", "/hydraulic/smc_controller", "control_rate", "500.0"])
    assert r.returncode == 1 and "read-only" in r.stderr  # the README calls it read-only, the node agrees


def test_gain_change_takes_effect_next_cycle(graph):
    # a bare name is looked up in the graph (up to --timeout: discovery of a new process is slow on a busy machine)
    r = run_tool("hydraulic_ros.cli.param", ["--timeout", "20", "get", "smc_controller", "lambda2"])
    assert r.returncode == 0 and float(r.stdout) == default_gains().lambda2
    graph.setpoint(["step", "--target", "0.07"])
    graph.spin_for(0.3)
    graph.run_to(0.5)
    for name, value in (("lambda1", 4.0), ("lambda2", 8.0)):
        ok, reason = graph.set_param("smc_controller", name, value)
        assert ok, reason
    r = run_tool("hydraulic_ros.cli.param", ["set", "/hydraulic/smc_controller", "eps", "2"])  # an integer for a double
    assert r.returncode == 0, r.stderr
    graph.run_to(1.5)
    t, x, sp, _ = graph.series()
    changed = dataclasses.replace(default_gains(), lambda1=4.0, lambda2=8.0, eps=2.0)
    x_sched, _ = replay(sp, gains_schedule={0: default_gains(), 500: changed})
    x_same, _ = replay(sp)
    assert np.max(np.abs(x - x_sched)) < 1e-6  # the new gains from sample 500 on, exactly
    assert np.max(np.abs(x - x_same)) > 5e-4  # and the response measurably differs from the old gains
