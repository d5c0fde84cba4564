"""The setpoint's QoS over real DDS (nodes/qos.py): a default-QoS publisher meets only compatible
subscriptions, and a controller that starts after a transient-local publisher still gets its last
setpoint (``qos.LatchedInput``)."""
import pytest
from rclpy.qos import DurabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from rosutil import RosHarness, start_node, stop_all
from hydraulic_ros import topics
from hydraulic_ros.nodes.messages import parse_joint_state
from hydraulic_ros.nodes.qos import SENSOR_QOS, SETPOINT_LATCHED_QOS



@pytest.mark.flaky(reruns=1, reruns_delay=1, reason="real-time graph over DDS on a shared 2-core machine: on a starved host samples arrive late (the controller then holds 0 V) or a reply window passes")
def test_late_controller_gets_the_last_latched_setpoint_and_default_publishers_meet_volatile(tmp_path):
    with RosHarness("setpoint_qos") as h:
        latched = h.node.create_publisher(Float64, topics.SETPOINT, SETPOINT_LATCHED_QOS)
        latched.publish(Float64(data=0.065))  # nobody listens yet: kept for late joiners
        procs = [start_node("hydraulic_ros.nodes.plant_sim", log_dir=tmp_path),
                 start_node("hydraulic_ros.nodes.smc_controller", log_dir=tmp_path)]
        try:
            js = h.collect(JointState, topics.JOINT_STATES, SENSOR_QOS)
            assert h.spin_until(lambda: len(js) > 0 and abs(parse_joint_state(js[-1][1])[1] - 0.065) < 5e-4, 30), (
                parse_joint_state(js[-1][1])[1] if js else None, procs[1].output()[-2000:])
            latched.publish(Float64(data=0.06))  # ... and what it publishes later, of course
            assert h.spin_until(lambda: abs(parse_joint_state(js[-1][1])[1] - 0.06) < 5e-4, 20)
            h.node.destroy_publisher(latched)
            # with no transient-local publisher left, the controller's setpoint subscriptions are all
            # volatile: a default publisher (ros2 topic pub) sees no incompatible one
            h.spin_for(2.5)  # the history subscription is removed after its sample (or 2 s)
            subs = [i for i in h.node.get_subscriptions_info_by_topic("/hydraulic/setpoint") if i.node_name == "smc_controller"]
            assert [i.qos_profile.durability for i in subs] == [DurabilityPolicy.VOLATILE]
            default = h.node.create_publisher(Float64, topics.SETPOINT, 10)
            assert h.wait_for_subscribers(default)
            h.spin_for(0.3)
            default.publish(Float64(data=0.075))
            assert h.spin_until(lambda: abs(parse_joint_state(js[-1][1])[1] - 0.075) < 5e-4, 20)
            assert "incompatible" not in procs[1].output().lower()
        finally:
            stop_all(procs)
