"""smc_controller: the chapter 6 sliding-mode law as a node.

Subscribes to ``/hydraulic/joint_states``, the chamber pressures, the
friction estimate and ``/hydraulic/setpoint``; publishes
``/hydraulic/valve_command`` (Float64, V) and
``/hydraulic/controller_diagnostics`` (Float64MultiArray,
``topics.DIAGNOSTICS_FIELDS`` in order; in sample/lockstep mode
``layout.dim[0].label`` is ``stamp=SEC.NANOSEC`` of the answered sample) on
every cycle. The law is
:class:`~hydraulic_ros.control.runtime.ControllerCore` (the numba function of
the in-process simulator).

Triggering (parameter ``trigger``):

* ``sample`` (default without sim time): one cycle per sensor sample, as soon
  as the joint state, both pressures and the friction estimate of the same
  stamp are in. The rate is the sensor rate (``control_rate``, 1 kHz by
  default); the command follows the sample with minimal latency.
* ``timer``: a wall-clock timer at ``control_rate`` computes from the newest
  data (sensors and estimate need not share a stamp).
* ``lockstep`` (default with ``use_sim_time:=true``): as ``sample``, every
  stamp answered exactly once, no wall-clock stale check (plant_sim's
  simulated time stands still until the answer). See plant_sim's docstring.

Setpoint: the absolute piston position (m) is consumed as a held step:
x_d' = x_d'' = x_d''' = 0 (std_msgs/Float64 carries no derivatives; the
``setpoint sine`` command publishes the sampled sine). This costs tracking
of a moving setpoint relative to the in-process run with the analytic sine
(measured in ``hydraulic_ros.cli.graph_demo``). Refused with a warning, never
used: non-finite values and values outside ``0..stroke``. Before the first
setpoint the controller holds the first measured position.

Stale sensors (``sample``/``timer``): no complete sample for more than
``stale_timeout_periods`` periods -> 0 V, ``sensor_stale`` = 1 on the
diagnostics (published by the stale check every period of staleness), and
the controller resumes with the next complete sample.

Gains ``lambda1``, ``lambda2``, ``eta``, ``eps``, ``switching_law``
(sat|sgn), ``uncertainty_bound`` and the model's plant parameters are ROS
parameters (defaults: ``config/smc_controller.yaml`` and
``config/hydraulic_ros.yaml``), validated on set (invalid -> refused with
the reason, old value kept), taking effect on the next cycle.

    smc_controller --ros-args --params-file config/smc_controller.yaml
"""
from __future__ import annotations

import math
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from .. import topics
from ..control.runtime import ControllerCore, FrictionEstimate
from ..control.sliding_mode import GainError
from .common import (COMMAND_QOS, SENSOR_QOS, SETPOINT_QOS, NodeStartupError, declare_parameter, parse_joint_state,
                     run_node)
from .friction_estimator import SampleAssembler, stamp_key
from .parameters import (GAIN_NAMES, accepted, controller_defaults, declare_gain_parameters, declare_plant_parameters,
                         gains_from, refused, validate_plant_change)

TRIGGERS = ("auto", "sample", "timer", "lockstep")
N_DIAG = len(topics.DIAGNOSTICS_FIELDS)


class SmcController(Node):
    PROGRAM = "smc_controller"

    def __init__(self, **node_kwargs):
        super().__init__("smc_controller", **node_kwargs)
        dflt = controller_defaults()
        dp = lambda *a, **k: declare_parameter(self, *a, **k)  # noqa: E731
        self.params = declare_plant_parameters(self)
        self.gains = declare_gain_parameters(self, dflt)
        self.rate = dp("control_rate", float(dflt["control_rate"]), "control rate (= sensor sample rate)", low=1.0, high=20000.0,
                       unit="Hz", read_only=True)
        self.stale_periods = dp("stale_timeout_periods", int(dflt["stale_timeout_periods"]),
                                "periods without a complete sensor sample before 0 V", low=1, high=100000)
        trig = dp("trigger", "auto", "sample (one cycle per sensor sample), timer (fixed-rate wall timer), "
                  "lockstep (per sample, no stale check), auto (lockstep with use_sim_time, else sample)", read_only=True)
        if trig not in TRIGGERS:
            raise NodeStartupError(f"parameter trigger: '{trig}' unknown; allowed: {', '.join(TRIGGERS)}")
        if trig == "auto":
            trig = "lockstep" if self.get_parameter("use_sim_time").value else "sample"
        self.trigger = trig
        self.core = ControllerCore(self.params, self.gains)
        self.period = 1.0 / self.rate

        self.pub_cmd = self.create_publisher(Float64, topics.VALVE_COMMAND, COMMAND_QOS)
        self.pub_diag = self.create_publisher(Float64MultiArray, topics.CONTROLLER_DIAGNOSTICS, SENSOR_QOS)
        self.asm = SampleAssembler(("js", "p1", "p2", "est") if trig != "timer" else ("js", "p1", "p2"))
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_js, SENSOR_QOS)
        self.create_subscription(FluidPressure, topics.CHAMBER_1_PRESSURE, lambda m: self._on_part("p1", m.header.stamp, float(m.fluid_pressure)), SENSOR_QOS)
        self.create_subscription(FluidPressure, topics.CHAMBER_2_PRESSURE, lambda m: self._on_part("p2", m.header.stamp, float(m.fluid_pressure)), SENSOR_QOS)
        self.create_subscription(JointState, topics.FRICTION_ESTIMATE, self._on_estimate, SENSOR_QOS)
        self.create_subscription(Float64, topics.SETPOINT, self._on_setpoint, SETPOINT_QOS)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)

        self.setpoint = None
        self.latest = None  # (x_p, p1, p2) newest complete sample (timer mode)
        self.estimate = None
        self._last_key = None
        self._t_sample = time.monotonic()  # stale check counts from start
        self.stale = False
        self.cycles = 0
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        if trig == "timer":
            self.create_timer(self.period, self._on_timer, clock=wall)
        elif trig == "sample":  # the check needs no 1 kHz wake-ups: half the timeout is enough
            self.create_timer(max(self.period, 0.5 * self.stale_periods * self.period), self._stale_check, clock=wall)
        self.get_logger().info(f"smc_controller ({trig}) at {self.rate:g} Hz: lambda1 {self.gains.lambda1:g}, lambda2 "
                               f"{self.gains.lambda2:g}, eta {self.gains.eta:g}, eps {self.gains.eps:g}, {self.gains.switching_law}")

    # --- parameters -------------------------------------------------------------------
    def _validate(self, params):
        try:
            gains_from(self.gains, params)
        except GainError as exc:
            return refused(str(exc))
        new, reason = validate_plant_change(self.params, params)
        if new is None:
            return refused(reason)
        return accepted()

    def _apply(self, params):
        if any(p.name in GAIN_NAMES for p in params):
            self.gains = gains_from(self.gains, params)
            self.core.set_gains(self.gains)
        new, _ = validate_plant_change(self.params, params)
        if new is not None and new is not self.params:
            self.params = new
            self.core.set_parameters(new)
        for p in params:
            if p.name == "stale_timeout_periods":
                self.stale_periods = int(p.value)
            self.get_logger().info(f"{p.name} set to {p.value}")

    # --- inputs -------------------------------------------------------------------------
    def _on_setpoint(self, msg: Float64) -> None:
        x = float(msg.data)
        L = self.params["stroke"]
        if not math.isfinite(x) or not 0.0 <= x <= L:
            self.get_logger().warning(f"setpoint {x} m refused: outside the stroke 0..{L:g} m or not finite; "
                                      f"keeping {self.setpoint if self.setpoint is not None else 'the current position'}")
            return
        if self.setpoint is None or abs(x - self.setpoint) > 0.01:
            self.get_logger().info(f"setpoint {x:g} m")
        self.setpoint = x

    def _on_js(self, msg: JointState) -> None:
        try:
            _, x_p, _ = parse_joint_state(msg)
        except ValueError as exc:
            self.get_logger().warning(str(exc), throttle_duration_sec=5.0)
            return
        self._on_part("js", msg.header.stamp, x_p)

    def _on_estimate(self, msg: JointState) -> None:
        try:
            est = FrictionEstimate(msg.position[0], msg.velocity[0], msg.position[1], msg.velocity[1], msg.effort[0],
                                   msg.effort[1])
        except IndexError:
            self.get_logger().warning("malformed friction estimate ignored", throttle_duration_sec=5.0)
            return
        if self.trigger == "timer":
            self.estimate = est
            return
        self._on_part("est", msg.header.stamp, est)

    def _on_part(self, kind, stamp, value) -> None:
        key = stamp_key(stamp)
        if self._last_key is not None and key <= self._last_key:
            return  # this stamp is answered already (re-sent sample) or older
        d = self.asm.add(kind, key, value)
        if d is None:
            return
        self._last_key = key
        self._t_sample = time.monotonic()
        if self.trigger == "timer":
            self.latest = (d["js"], d["p1"], d["p2"])
            return
        self._cycle(d["js"], d["p1"], d["p2"], d["est"], key)

    # --- cycles -------------------------------------------------------------------------
    def _on_timer(self) -> None:
        if self._stale_check() or self.latest is None or self.estimate is None:
            return
        self._cycle(*self.latest, self.estimate)

    def _stale_check(self) -> bool:
        if self._last_key is None:
            return True  # no sample yet: nothing to control (plant_sim / bridge watchdog holds 0 V)
        age = time.monotonic() - self._t_sample
        if age > self.stale_periods * self.period:
            if not self.stale:
                self.stale = True
                self.get_logger().warning(f"sensor data stale ({age * 1e3:.1f} ms without a complete sample): valve 0 V")
            self.pub_cmd.publish(Float64(data=0.0))
            diag = [0.0] * N_DIAG
            diag[7] = 1.0
            diag[8] = self.setpoint if self.setpoint is not None else math.nan
            self.pub_diag.publish(Float64MultiArray(data=diag))
            return True
        return False

    def _cycle(self, x_p, p1, p2, est, key=None) -> None:
        if self.stale:
            self.stale = False
            self.get_logger().info("sensor data back: control resumed")
        if self.setpoint is None:
            self.setpoint = float(x_p)  # hold where the piston is
            self.get_logger().info(f"no setpoint yet: holding x_p = {x_p:.4f} m")
        out = self.core.compute(x_p, p1, p2, est, (self.setpoint, 0.0, 0.0, 0.0))
        u = float(out.u) if math.isfinite(out.u) else 0.0
        self.pub_cmd.publish(Float64(data=u))
        diag = Float64MultiArray(data=[float(out.tracking_error), float(out.s), float(out.u_linear), float(out.u_robust),
                                       float(out.f_hat), float(out.b), u, 0.0, float(self.setpoint)])
        if key is not None:  # the sample this cycle answers, for recorders: label "stamp=SEC.NANOSEC"
            diag.layout.dim = [MultiArrayDimension(label=f"stamp={key[0]}.{key[1]:09d}", size=N_DIAG, stride=N_DIAG)]
        self.pub_diag.publish(diag)
        self.cycles += 1


def main(args=None):
    return run_node(SmcController, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())
