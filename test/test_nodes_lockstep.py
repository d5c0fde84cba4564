"""plant_sim's lockstep handshake over DDS, with this test as the controller and the estimator:
a sample is answered by its command *and* (``lockstep_wait_for_estimate``, default) its friction
estimate; only then does simulated time advance."""
import pytest
from rosutil import RosHarness, start_node, stop_all
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from hydraulic_ros import topics
from hydraulic_ros.control.runtime import FrictionEstimate
from hydraulic_ros.nodes.messages import make_estimate
from hydraulic_ros.nodes.qos import LOCKSTEP_OUTPUT_QOS, SENSOR_QOS



def _stamp(m):
    return (m.header.stamp.sec, m.header.stamp.nanosec)


def _answering(h, answer_estimates):
    """Answer every new sample stamp with a 0 V command (and an estimate of that stamp if
    ``answer_estimates[0]``); returns the list of distinct stamps seen, in order."""
    # what the sim-time controller and estimator offer (qos.LOCKSTEP_OUTPUT_QOS: plant_sim waits on these)
    cmd = h.node.create_publisher(Float64, topics.VALVE_COMMAND, LOCKSTEP_OUTPUT_QOS)
    est = h.node.create_publisher(JointState, topics.FRICTION_ESTIMATE, LOCKSTEP_OUTPUT_QOS)
    seen = []
    zero = FrictionEstimate(0.05, 0.0, 0.0, 0.0, 0.0, 0.0)

    def on_js(m):
        k = _stamp(m)
        if seen and seen[-1] == k:  # a re-sent sample: answer the estimate again, never the command
            if answer_estimates[0]:
                est.publish(make_estimate(m.header.stamp, zero))
            return
        seen.append(k)
        if answer_estimates[0]:
            est.publish(make_estimate(m.header.stamp, zero))
        cmd.publish(Float64(data=0.0))

    h.node.create_subscription(JointState, topics.JOINT_STATES, on_js, SENSOR_QOS)
    return cmd, est, seen


def test_lockstep_waits_for_command_and_estimate(tmp_path):
    procs = [start_node("hydraulic_ros.nodes.plant_sim", ros_params={"clock_mode": "lockstep",
                                                                   "lockstep_resend_timeout": 0.1}, log_dir=tmp_path)]
    try:
        with RosHarness() as h:
            answer_estimates = [False]
            cmd, est, seen = _answering(h, answer_estimates)
            assert h.wait_for_subscribers(cmd) and h.wait_for_subscribers(est), procs[0].output()
            assert h.spin_until(lambda: len(seen) >= 1, 20), procs[0].output()
            h.spin_for(1.0)  # commands alone: sample 0 is re-sent, never followed by sample 1
            assert seen == [(0, 0)], seen[:5]
            answer_estimates[0] = True
            assert h.spin_until(lambda: len(seen) >= 50, 20), (len(seen), procs[0].output()[-800:])
            # every sample exactly once, 1 ms apart in simulated time
            ns = [s * 1_000_000_000 + n for s, n in seen[:50]]
            assert ns == [k * 1_000_000 for k in range(50)]
    finally:
        stop_all(procs)


def test_lockstep_without_estimate_wait_advances_on_commands(tmp_path):
    procs = [start_node("hydraulic_ros.nodes.plant_sim", ros_params={"clock_mode": "lockstep", "lockstep_wait_for_estimate": False},
                        log_dir=tmp_path)]
    try:
        with RosHarness() as h:
            cmd, _, seen = _answering(h, [False])
            assert h.wait_for_subscribers(cmd), procs[0].output()
            assert h.spin_until(lambda: len(seen) >= 50, 20), (len(seen), procs[0].output()[-800:])
            ns = [s * 1_000_000_000 + n for s, n in seen[:50]]
            assert ns == [k * 1_000_000 for k in range(50)]
    finally:
        stop_all(procs)
