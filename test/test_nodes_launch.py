"""hydraulic-launch's process control: killing it (SIGKILL) takes every node along (no orphans).

The default graph going to a default-QoS setpoint and stopping cleanly on Ctrl-C (exit 0, no traceback
in any node's log) is the README walkthrough's first step (test_nodes_readme)."""
import os
import re
import signal
import subprocess
import sys
import time

import pytest

from rosutil import ROOT, ros_env  # noqa: I001  (sets the test ROS domain first)




def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_killing_launch_takes_the_nodes_along(tmp_path):
    err = open(tmp_path / "launch.err", "w+")
    proc = subprocess.Popen([sys.executable, "-m", "hydraulic_ros.cli.launch", "--log-dir", str(tmp_path)],
                            env=ros_env(), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=err)
    try:
        deadline = time.monotonic() + 20
        pids = []
        while time.monotonic() < deadline and len(pids) < 3:
            time.sleep(0.2)
            err.seek(0)
            pids = [int(p) for p in re.findall(r"\(pid (\d+)\)", err.read())]
        assert len(pids) == 3
        proc.kill()
        proc.wait()
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(_alive(p) for p in pids):
            time.sleep(0.2)
        assert not any(_alive(p) for p in pids), "nodes orphaned after SIGKILL of hydraulic-launch"
    finally:
        for p in pids:
            if _alive(p):
                os.kill(p, signal.SIGKILL)


def _launch(tmp_path, how):
    """hydraulic-launch (the default graph, real time) in a process group of its own, driven to a far
    setpoint (the valve saturated), then stopped ``how``; returns the valve commands heard."""
    from std_msgs.msg import Float64

    from hydraulic_ros import topics
    from hydraulic_ros.nodes.qos import COMMAND_QOS
    from rosutil import RosHarness

    proc = subprocess.Popen([sys.executable, "-m", "hydraulic_ros.cli.launch", "--log-dir", str(tmp_path)],
                            env=ros_env(), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        with RosHarness("stop_observer") as h:
            cmd = h.collect(Float64, topics.VALVE_COMMAND, COMMAND_QOS)
            sp = h.node.create_publisher(Float64, topics.SETPOINT, 10)
            assert h.spin_until(lambda: len(cmd) > 50 and sp.get_subscription_count() > 0, 120), "graph did not start"
            h.spin_for(0.5)
            sp.publish(Float64(data=0.145))  # far away: the controller commands the valve's limit
            assert h.spin_until(lambda: abs(cmd[-1][1].data) > 5.0, 30), [m.data for m in cmd.msgs()[-5:]]
            {"group": lambda: os.killpg(proc.pid, signal.SIGINT), "sigint": lambda: proc.send_signal(signal.SIGINT),
             "sigterm": lambda: proc.send_signal(signal.SIGTERM)}[how]()
            assert h.spin_until(lambda: proc.poll() is not None, 60)
            h.spin_for(0.5)  # whatever was still on its way
            return proc.returncode, [m.data for m in cmd.msgs()]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


@pytest.mark.parametrize("how", ["group", "sigint", "sigterm"])
def test_every_stop_of_a_launched_graph_ends_on_0_volts(tmp_path, how):
    """Ctrl-C to the launch's process group, SIGINT or SIGTERM to the launch process alone: the last
    valve command of the graph is 0 V (the controller stops first and publishes 0 V), exit code 0."""
    code, commands = _launch(tmp_path, how)
    assert code == 0
    assert max(abs(u) for u in commands) > 5.0 and commands[-1] == 0.0, commands[-5:]
    log = (tmp_path / "smc_controller.log").read_text()
    assert "valve command 0 V sent" in log and "Traceback" not in log
