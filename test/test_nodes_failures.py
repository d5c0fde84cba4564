"""Failure behaviour over DDS: watchdog after the controller is killed, stale sensors, bad setpoints,
bad input to the executables (one line, exit 2)."""
import math
import signal
import time

import pytest
from cli_output import error_lines
from rosutil import RosHarness, run_tool, start_node, stop_all
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

from hydraulic_ros import topics

D_STALE, D_SETPOINT = topics.DIAG["sensor_stale"], topics.DIAG["setpoint_m"]
from hydraulic_ros.nodes.messages import make_joint_state, make_pressure
from hydraulic_ros.nodes.qos import COMMAND_QOS, SENSOR_QOS




@pytest.mark.flaky(reruns=1, reruns_delay=1, reason="real-time graph over DDS on a shared 2-core machine: on a starved host samples arrive late (the controller then holds 0 V) or a reply window passes")
def test_killed_controller_watchdog_zeroes_valve(tmp_path):
    procs = []
    try:
        procs.append(start_node("hydraulic_ros.nodes.plant_sim", ros_params={"watchdog_timeout": 0.05}, log_dir=tmp_path))
        procs.append(start_node("hydraulic_ros.nodes.friction_estimator", log_dir=tmp_path))
        ctl = start_node("hydraulic_ros.nodes.smc_controller", log_dir=tmp_path)
        procs.append(ctl)
        with RosHarness() as h:
            js = h.collect(JointState, topics.JOINT_STATES, SENSOR_QOS)
            dg = h.collect(Float64MultiArray, topics.CONTROLLER_DIAGNOSTICS, SENSOR_QOS)
            sp = h.node.create_publisher(Float64, topics.SETPOINT, 10)  # default QoS, as a user's
            assert h.spin_until(lambda: len(dg) > 20 and len(js) > 20, 30), ctl.output()
            assert h.wait_for_subscribers(sp)
            sp.publish(Float64(data=0.14))
            assert h.spin_until(lambda: len(js) > 0 and abs(js[-1][1].position[1]) > 1.0, 5), "valve never opened"
            t_kill = time.monotonic()
            ctl.proc.send_signal(signal.SIGKILL)  # no 0 V from the controller: the plant's watchdog must act
            assert h.spin_until(lambda: js[-1][0] > t_kill and abs(js[-1][1].position[1]) < 0.05, 10.0), (
                [round(m.position[1], 3) for _, m in js[-5:]], len(js.since(t_kill)), procs[0].output()[-1500:])
            n_zero = len(js)
            h.spin_for(0.3)
            # the watchdog's decision, in order: it tripped (logged), and the valve stays closed from then on
            # (the 50 ms timeout itself is judged with an injected clock in test_nodes_param_effects)
            assert len(js) > n_zero and all(abs(m.position[1]) < 0.05 for _, m in js[n_zero:])
        assert procs[0].wait_for_output("watchdog: no valve command for 0.05 s", 5)
    finally:
        stop_all(procs)


def _sample(pubs, t, x_p):
    js, p1, p2 = pubs
    js.publish(make_joint_state(t, x_p, 0.0))
    p1.publish(make_pressure(t, 4.0e5, "chamber_1"))
    p2.publish(make_pressure(t, 6.2e5, "chamber_2"))


@pytest.mark.flaky(reruns=1, reruns_delay=1, reason="real-time graph over DDS on a shared 2-core machine: on a starved host samples arrive late (the controller then holds 0 V) or a reply window passes")
def test_stale_sensors_zero_volts_and_resume_and_bad_setpoints(tmp_path):
    # the late-data hold is off here (its decisions are tested with injected clocks in test_nodes_param_effects):
    # this Python feed cannot keep 20 samples in a row on time on a starved machine; stale after 0.1 s (its
    # 10-period default, also judged there) so that a starved feed is not stale between two of its samples
    procs = [start_node("hydraulic_ros.nodes.smc_controller", ros_params={
        "stale_timeout_periods": 100, "overrun_hold_periods": 0, "max_sample_age_periods": 1000.0}, log_dir=tmp_path)]
    try:
        with RosHarness() as h:
            n = h.node
            pubs = (n.create_publisher(JointState, topics.JOINT_STATES, SENSOR_QOS),
                    n.create_publisher(type(make_pressure(0, 0, "")), topics.CHAMBER_1_PRESSURE, SENSOR_QOS),
                    n.create_publisher(type(make_pressure(0, 0, "")), topics.CHAMBER_2_PRESSURE, SENSOR_QOS))
            sp = n.create_publisher(Float64, topics.SETPOINT, 10)
            cmd = h.collect(Float64, topics.VALVE_COMMAND, COMMAND_QOS)
            dg = h.collect(Float64MultiArray, topics.CONTROLLER_DIAGNOSTICS, SENSOR_QOS)
            for p in (*pubs, sp):
                assert h.wait_for_subscribers(p), procs[0].output()
            def feed(seconds):
                # stamped with the system clock, as plant_sim and the bridge stamp (the controller judges a
                # sample's age against it: an old stamp would be late data, 0 V)
                end = time.monotonic() + seconds
                while time.monotonic() < end:
                    _sample(pubs, time.time(), 0.05)
                    h.spin_for(0.002)

            for _ in range(20):
                feed(0.25)
                if dg:
                    break
            assert dg and dg[-1][1].data[D_STALE] == 0.0, procs[0].output()
            for bad in (0.5, -0.01, math.nan, math.inf):
                sp.publish(Float64(data=bad))
                feed(0.1)
                assert dg[-1][1].data[D_SETPOINT] == pytest.approx(0.05), bad  # refused: still holding 0.05
            sp.publish(Float64(data=0.06))
            feed(0.2)
            assert dg[-1][1].data[D_SETPOINT] == pytest.approx(0.06)
            assert abs(cmd[-1][1].data) > 0.1
            # sensors stop: the stale check commands 0 V (its 10-period timeout: injected clock, test_nodes_param_effects)
            assert h.spin_until(lambda: dg and dg[-1][1].data[D_STALE] == 1.0, 10.0)
            assert cmd[-1][1].data == 0.0
            feed(0.2)
            assert dg[-1][1].data[D_STALE] == 0.0 and abs(cmd[-1][1].data) > 0.1  # resumed cleanly
        out = procs[0].output()
        assert "refused" in out and "stale" in out and "resumed" in out
    finally:
        stop_all(procs)


@pytest.mark.parametrize("module,args", [
    ("hydraulic_ros.nodes.setpoint", ["step", "--target", "0.5"]),
    ("hydraulic_ros.nodes.setpoint", ["sine", "--amplitude", "0.02", "--omega", "0.5", "--offset", "0.05", "--duration", "-1"]),
    ("hydraulic_ros.nodes.setpoint", ["sine", "--amplitude", "0.1", "--omega", "0.5", "--offset", "0.05", "--duration", "3"]),
    ("hydraulic_ros.nodes.setpoint", ["step", "--target", "nan"]),
    ("hydraulic_ros.nodes.setpoint", ["jump"]),
    ("hydraulic_ros.nodes.plant_sim", ["--ros-args", "-p", "clock_mode:=fast"]),
    ("hydraulic_ros.nodes.smc_controller", ["--ros-args", "-p", "eps:=-1.0"]),
    ("hydraulic_ros.nodes.smc_controller", ["--ros-args", "-p", "lambda1:=0.0"]),
    ("hydraulic_ros.nodes.smc_controller", ["--ros-args", "-p", "switching_law:=foo"]),
    ("hydraulic_ros.nodes.smc_controller", ["--ros-args", "-p", "observer_bandwidth:=5000.0"]),  # > 1/dt
    ("hydraulic_ros.nodes.friction_estimator", ["--ros-args", "-p", "velocity_estimator:=magic"]),
    ("hydraulic_ros.nodes.plant_sim", ["--ros-args", "-p", "rod_diameter:=0.05"]),  # rod wider than the bore
    ("hydraulic_ros.nodes.plant_sim", ["--ros-args", "-p", "mass:=heavy"]),
    ("hydraulic_ros.cli.param", ["frobnicate"]),
    ("hydraulic_ros.cli.param", ["load", "/hydraulic/smc_controller", "/nonexistent.yaml"]),
    ("hydraulic_ros.cli.lifecycle", ["--timeout", "0.5", "set", "/nonexistent_node", "configure"]),
    ("hydraulic_ros.cli.launch", ["params_file:=/nonexistent.yaml"]),
    ("hydraulic_ros.cli.launch", ["lockstep:=maybe"]),
    ("hydraulic_ros.cli.launch", ["colour:=red"]),
])
def test_bad_input_one_line_exit_2(module, args):
    r = run_tool(module, args, timeout=60)
    assert r.returncode == 2, (r.returncode, r.stdout[-500:], r.stderr[-500:])
    lines = error_lines(r.stderr)
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
