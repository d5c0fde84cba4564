"""friction_estimator: LuGre friction / velocity observer on each sensor sample.

Subscribes to ``/hydraulic/joint_states`` and the two chamber pressures; once
it holds the three messages of one stamp it runs
:class:`~hydraulic_ros.control.runtime.FrictionEstimatorCore` once and
publishes ``/hydraulic/friction_estimate`` (JointState, name ``[piston,
bristle]``: position ``[x_hat m, z m]``, velocity ``[v_hat m/s, z' m/s]``,
effort ``[F_f N, F_lugre N]``) with the sample's stamp. A repeated stamp
(plant_sim re-sending an unanswered lockstep sample) re-publishes the cached
estimate without updating the state, so every sample is used exactly once.

Parameters: every plant/friction constant (``alpha0`` ... ``sigma1``, ...),
``velocity_estimator`` (observer | filtered_derivative), ``observer_bandwidth``,
``velocity_filter_time_constant``, ``sample_rate``; all changeable at run time,
validated (refused with the reason, old value kept).

    friction_estimator --ros-args --params-file config/smc_controller.yaml

Cost per sample (profiled with py-spy in the 1 kHz graph): about half the busy
time went into converting the three messages to Python objects; the sensor
subscriptions are now ``raw=True`` (CDR bytes, read with ``struct`` by
``common.parse_*_raw``; 3 us for a JointState, 0.6 us for a FluidPressure vs
~10 us deserialization) with keep-last-1 QoS, and the estimate message is
filled in place. CPU at 1 kHz: 29 % -> 16-18 %. The controller does not wait
for this estimate (``estimate_sync`` catchup: it advances the newest one to the
sample with this node's step), so the estimator runs beside the loop, not in
it (the loop benchmark runs it 10 below the loop's SCHED_FIFO priority); in
lockstep plant_sim waits for each sample's estimate before the next sample.
"""
from __future__ import annotations

import struct
from collections import OrderedDict

from rclpy.node import Node
from sensor_msgs.msg import FluidPressure, JointState

from .. import topics
from ..control.estimators import VELOCITY_METHODS, estimator_config
from ..control.runtime import FrictionEstimatorCore
from .common import (SENSOR_QOS, SENSOR_QOS_LATEST, NodeStartupError, apply_realtime_from_env, declare_parameter,
                     freeze_gc, parse_joint_state_raw, parse_pressure_raw, run_node)
from .parameters import accepted, controller_defaults, declare_plant_parameters, refused, validate_plant_change

ESTIMATOR_PARAMS = ("velocity_estimator", "observer_bandwidth", "velocity_filter_time_constant")


def stamp_key(stamp) -> tuple[int, int]:
    return (stamp.sec, stamp.nanosec)


class SampleAssembler:
    """Collects the messages of one sensor sample by header stamp.

    ``add(kind, key, value)`` returns the complete dict once every kind in
    ``kinds`` has arrived for ``key``; older incomplete samples are dropped.
    """

    def __init__(self, kinds, keep: int = 8):
        self.kinds = frozenset(kinds)
        self.keep = keep
        self.parts: OrderedDict = OrderedDict()

    def add(self, kind: str, key, value):
        d = self.parts.get(key)
        if d is None:
            d = self.parts[key] = {}
            while len(self.parts) > self.keep:
                self.parts.popitem(last=False)
        d[kind] = value
        if self.kinds.issubset(d):
            # complete: drop it and everything older
            while self.parts:
                k, v = self.parts.popitem(last=False)
                if k == key:
                    break
            return d
        return None


def make_estimate(stamp, est, msg: JointState | None = None) -> JointState:
    """The estimate message; ``msg``: a message from an earlier call to fill again (names kept)."""
    if msg is None:
        msg = JointState()
        msg.name = [topics.PISTON_JOINT, topics.BRISTLE_JOINT]
    msg.header.stamp = stamp
    msg.position = [float(est.position), float(est.bristle)]
    msg.velocity = [float(est.velocity), float(est.bristle_rate)]
    msg.effort = [float(est.friction), float(est.friction_lugre)]
    return msg


class RawSensorInput:
    """Raw-CDR callbacks for the joint state and both chamber pressures (shared by
    the estimator and the controller); each calls ``self._on_part(kind, (sec, ns), value)``
    with kind ``js`` (x_p), ``p1`` or ``p2``. The class sets ``_js_names = None``."""

    def _on_js(self, b) -> None:
        try:
            sec, ns, names, pos, _, _ = parse_joint_state_raw(b)
            if names != self._js_names:
                self._js_index = names.index(topics.PISTON_JOINT)
                names.index(topics.SPOOL_JOINT)
                self._js_names = names
            x_p = pos[self._js_index]
        except (ValueError, IndexError, struct.error):
            self._js_names = None
            self.get_logger().warning(f"joint state without {topics.PISTON_JOINT}/{topics.SPOOL_JOINT} positions ignored",
                                      throttle_duration_sec=5.0)
            return
        self._on_part("js", (sec, ns), x_p)

    def _on_p1(self, b) -> None:
        sec, ns, pa = parse_pressure_raw(b)
        self._on_part("p1", (sec, ns), pa)

    def _on_p2(self, b) -> None:
        sec, ns, pa = parse_pressure_raw(b)
        self._on_part("p2", (sec, ns), pa)


class FrictionEstimatorNode(RawSensorInput, Node):
    PROGRAM = "friction_estimator"

    def __init__(self, **node_kwargs):
        super().__init__("friction_estimator", **node_kwargs)
        dflt = controller_defaults()
        dp = lambda *a, **k: declare_parameter(self, *a, **k)  # noqa: E731
        self.params = declare_plant_parameters(self)
        self.method = dp("velocity_estimator", str(dflt["velocity_estimator"]),
                         "velocity estimator: observer ((x, v, F) observer) or filtered_derivative (thesis 1/(tau s + 1))")
        self.bandwidth = dp("observer_bandwidth", float(dflt["observer_bandwidth"]), "observer triple pole", low=0.0, high=1e6, unit="rad/s")
        self.tau = dp("velocity_filter_time_constant", float(dflt["velocity_filter_time_constant"]),
                      "thesis velocity filter time constant (filtered_derivative)", low=0.0, high=100.0, unit="s")
        rate = dp("sample_rate", float(dflt["control_rate"]), "sensor sample rate (estimator step 1/dt)", low=1.0, high=20000.0,
                  unit="Hz", read_only=True)
        self.dt = 1.0 / rate
        try:
            self.core = FrictionEstimatorCore(self.params, self.dt, self.method, self.bandwidth, self.tau)
        except ValueError as exc:
            raise NodeStartupError(str(exc)) from None
        self.pub = self.create_publisher(JointState, topics.FRICTION_ESTIMATE, SENSOR_QOS)
        self.asm = SampleAssembler(("js", "p1", "p2"))
        self._last_key = None
        self._last_msg = None
        self.updates = 0
        self._msgs = [JointState(), JointState()]  # two alternating reusable messages (one may be cached for re-sends)
        for m in self._msgs:
            m.name = [topics.PISTON_JOINT, topics.BRISTLE_JOINT]
        self._js_names = None
        self._js_index = None
        # raw (serialized) subscriptions, newest sample only: see common.parse_*_raw
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_js, SENSOR_QOS_LATEST, raw=True)
        self.create_subscription(FluidPressure, topics.CHAMBER_1_PRESSURE, self._on_p1, SENSOR_QOS_LATEST, raw=True)
        self.create_subscription(FluidPressure, topics.CHAMBER_2_PRESSURE, self._on_p2, SENSOR_QOS_LATEST, raw=True)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self.get_logger().info(f"friction estimator ({self.method}) at {rate:g} Hz")
        freeze_gc()

    # --- parameters -------------------------------------------------------------------
    def _estimator_values(self, params):
        v = {"velocity_estimator": self.method, "observer_bandwidth": self.bandwidth,
             "velocity_filter_time_constant": self.tau}
        for p in params:
            if p.name in v:
                v[p.name] = p.value
        return v

    def _validate(self, params):
        new, reason = validate_plant_change(self.params, params)
        if new is None:
            return refused(reason)
        v = self._estimator_values(params)
        if v["velocity_estimator"] not in VELOCITY_METHODS:
            return refused(f"velocity_estimator '{v['velocity_estimator']}' unknown; allowed: {', '.join(VELOCITY_METHODS)}")
        try:
            estimator_config(v["velocity_estimator"], float(v["observer_bandwidth"]), float(v["velocity_filter_time_constant"]),
                             new["mass"], self.dt)
        except (ValueError, TypeError) as exc:
            return refused(str(exc))
        return accepted()

    def _apply(self, params):
        new, _ = validate_plant_change(self.params, params)
        if new is not None and new is not self.params:
            self.params = new
            self.core.set_parameters(new)
        v = self._estimator_values(params)
        if any(p.name in ESTIMATOR_PARAMS for p in params) or new is not None:
            self.method, self.bandwidth, self.tau = v["velocity_estimator"], float(v["observer_bandwidth"]), float(v["velocity_filter_time_constant"])
            self.core.cfg = estimator_config(self.method, self.bandwidth, self.tau, self.params["mass"], self.dt)
        for p in params:
            self.get_logger().info(f"{p.name} set to {p.value}")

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
    apply_realtime_from_env()
    return run_node(FrictionEstimatorNode, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())
