"""friction_estimator: LuGre friction / velocity observer on each sensor sample, published.

Subscribes to ``joint_states`` and the two chamber pressures; once it holds the
three messages of one stamp it runs
:class:`~hydraulic_ros.control.runtime.FrictionEstimatorCore` once and
publishes ``friction_estimate`` (JointState, name ``[piston, bristle]``:
position ``[x_hat m, z m]``, velocity ``[v_hat m/s, z' m/s]``, effort ``[F_f
N, F_lugre N]``) with the sample's stamp. A repeated stamp (plant_sim re-sending
an unanswered lockstep sample) re-publishes the cached estimate without
updating the state, so every sample is used exactly once.

The controller runs the same step on the same samples for itself (it owns the
estimator state it uses); this node publishes the estimate for everyone else
(plots, recordings, a controller of your own). With equal parameters the two
give the same numbers; in lockstep plant_sim waits for this node's estimate of
each sample (``lockstep_wait_for_estimate``), so it sees every sample.

Parameters: :data:`PARAMS` (the estimator settings as in smc_controller, the
plant model, ``sample_rate`` read-only), validated on set, applied from the next
sample on.

    friction_estimator --ros-args --params-file config/friction_estimator.yaml

Cost per sample: raw (CDR) subscriptions read with ``struct`` (``cdr.py``; 3 us
for a JointState, 0.6 us for a FluidPressure vs ~10 us deserialization),
keep-last-1 QoS, the estimate message filled in place. CPU at 1 kHz: 29 % ->
16-18 %.
"""
from __future__ import annotations

from rclpy.node import Node
from sensor_msgs.msg import JointState

from .. import topics
from ..control.runtime import FrictionEstimatorCore, warm_up
from .messages import RawSensorInput, SampleAssembler, make_estimate
from .param_table import Param, ParamTable, build_plant_parameters, plant_defaults, plant_model_params
from .qos import LOCKSTEP_OUTPUT_QOS, SENSOR_QOS
from .realtime import apply_realtime_from_env, freeze_gc
from .smc_controller import build_estimator_config, estimator_params
from .spin import run_node

PARAMS = ParamTable(
    estimator_params("sample_rate"),
    Param("sample_rate", float, 1000.0, "sensor sample rate (estimator step 1/dt)", "Hz", low=1.0, high=20000.0,
          read_only=True),
    plant_model_params("model"),
)


class FrictionEstimatorNode(RawSensorInput, Node):
    """The LuGre friction / velocity observer as a node (module docstring).

    Subscribes to ``joint_states`` (x_p m) and both chamber pressures (Pa); publishes
    ``friction_estimate`` (x_hat m, v_hat m/s, z m, z' m/s, F_f N, F_lugre N) with the sample's stamp,
    once per sample (a re-sent lockstep sample gets the cached estimate again).

    Parameters
    ----------
    **node_kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).

    Notes
    -----
    ROS parameters: :data:`PARAMS` (``velocity_estimator``, ``observer_bandwidth`` rad/s,
    ``velocity_filter_time_constant`` s, the plant model; ``sample_rate`` Hz read-only). Not a
    lifecycle node. With ``use_sim_time`` its input and output are the lockstep's reliable
    transient-local profiles (``qos.py``).
    """

    PROGRAM = "friction_estimator"

    def __init__(self, **node_kwargs):
        node_kwargs.setdefault("namespace", topics.DEFAULT_NAMESPACE)
        super().__init__("friction_estimator", **node_kwargs)
        self.params_binding = b = PARAMS.bind(self, {
            "model": build_plant_parameters,
            "estimator": lambda v: build_estimator_config(v, "sample_rate")}, self._apply, defaults=plant_defaults())
        rate = b.values["sample_rate"]
        self.dt = 1.0 / rate
        self.core = FrictionEstimatorCore(b.built["model"], self.dt)
        self.core.set_config(b.built["estimator"])
        lockstep = bool(self.get_parameter("use_sim_time").value)  # plant_sim waits for each estimate (qos.py)
        self.pub = self.create_publisher(JointState, topics.FRICTION_ESTIMATE, LOCKSTEP_OUTPUT_QOS if lockstep else SENSOR_QOS)
        self.asm = SampleAssembler(("js", "p1", "p2"))
        self._last_key = None
        self._last_msg = None
        self.updates = 0
        self._msgs = [JointState(), JointState()]  # two alternating reusable messages (one may be cached for re-sends)
        for m in self._msgs:
            m.name = [topics.PISTON_JOINT, topics.BRISTLE_JOINT]
        self.subscribe_sensors()
        self.get_logger().info(f"friction estimator ({b.values['velocity_estimator']}) at {rate:g} Hz")
        warm_up(b.built["model"], None, self.dt, b.built["estimator"])
        freeze_gc()

    def _apply(self, changes, built) -> None:
        if "model" in built:
            self.core.set_parameters(built["model"])
        if "estimator" in built:
            self.core.set_config(built["estimator"])

    # --- samples ----------------------------------------------------------------------
    def _on_part(self, kind, key, value) -> None:
        if key == self._last_key:
            if kind == "js" and self._last_msg is not None:
                self.pub.publish(self._last_msg)  # a re-sent sample: same estimate again
            return
        if self._last_key is not None and key < self._last_key:
            return  # late message of an older sample
        d = self.asm.add(kind, key, value)
        if d is None:
            return
        est = self.core.update(d["js"], d["p1"], d["p2"])
        self.updates += 1
        self._last_key = key
        msg = self._msgs[self.updates & 1]
        msg.header.stamp.sec, msg.header.stamp.nanosec = key
        self._last_msg = make_estimate(msg.header.stamp, est, msg)
        self.pub.publish(msg)


def main(args=None):
    """Entry point of the ``friction_estimator`` node; returns the exit code (2: cannot start)."""
    apply_realtime_from_env()
    return run_node(FrictionEstimatorNode, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())
