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

Setpoint: ``/hydraulic/setpoint`` (std_msgs/Float64, absolute piston
position, m) is held with x_d' = x_d'' = x_d''' = 0. Optional
``/hydraulic/setpoint_trajectory`` (:data:`SETPOINT_TRAJECTORY`,
std_msgs/Float64MultiArray ``[x_d, x_d', x_d'', x_d''']`` in m, m/s, m/s^2,
m/s^3, ``layout.dim[0].label`` = ``stamp=SEC.NANOSEC`` of the sample; reliable,
volatile, depth 1; published by ``setpoint sine``): while its stamp is within
``setpoint_trajectory_timeout`` (0.1 s) of the sensor sample, the controller
uses it, Taylor-extrapolated (third order) from its stamp to the sample's, and
records that x_d as ``setpoint_m``; otherwise it falls back to the held
Float64. With it the lockstep graph's sine reproduces ``simulate_closed_loop``
with the analytic ``Sine`` to ~1.5e-6 m (test_nodes_graph); held samples cost
about 2x the RMS error there. Refused with a warning, never used: non-finite
values and values outside ``0..stroke``. Before the first setpoint the
controller holds the first measured position.

Estimate (``estimate_sync``): ``catchup`` (default, real time and lockstep)
takes the newest published estimate and advances it to the current sample with
the estimator's own numba step over the buffered samples (the same numbers as
waiting, bit for bit, one DDS hop less; it uses the estimator settings of
``config/smc_controller.yaml``); if the newest is more than
``estimate_max_age_periods`` (5) older than the sample, it waits for the
sample's own. ``stamp`` waits for the friction estimate of the same sample
(the in-process order, three hops in series). ``latest`` (opt-in; forced for
trigger ``timer``) uses the newest estimate as it is: an estimate a period old
makes the boundary layer limit-cycle at K/eps = 1e4 1/s.

Performance (loop benchmark): sensor and estimate subscriptions are
``raw=True`` (CDR read with ``struct``, see common.parse_*_raw: about half the
busy time per message was conversion to Python), keep-last-1 QoS, the command
message is reused, ``diagnostics_decimation`` (default 1) can thin the
diagnostics, ``freeze_gc()`` after construction. CPU at 1 kHz 47 % -> 29-33 %.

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

import bisect
import math
import struct
import time
from collections import OrderedDict

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64, Float64MultiArray

from .. import topics
from ..control.runtime import ControllerCore, FrictionEstimate, FrictionEstimatorCore
from ..control.sliding_mode import GainError
from .common import (COMMAND_QOS, SENSOR_QOS, SENSOR_QOS_LATEST, SETPOINT_QOS, TRAJECTORY_QOS, NodeStartupError,
                     SENTINELS, SerializedTemplate, apply_realtime_from_env, declare_parameter, freeze_gc,
                     parse_float64_multiarray_raw, parse_joint_state_raw, run_node, serialize_float64_multiarray)
from .friction_estimator import RawSensorInput, SampleAssembler
from .parameters import (GAIN_NAMES, accepted, controller_defaults, declare_gain_parameters, declare_plant_parameters,
                         gains_from, refused, validate_plant_change)

TRIGGERS = ("auto", "sample", "timer", "lockstep")
ESTIMATE_SYNCS = ("auto", "stamp", "latest", "catchup")
N_DIAG = len(topics.DIAGNOSTICS_FIELDS)
SETPOINT_TRAJECTORY = topics.SETPOINT_TRAJECTORY  # std_msgs/Float64MultiArray [x_d, x_d1, x_d2, x_d3]
TRAJECTORY_KEEP = 64  # trajectory samples kept: at 100-1000 Hz more than --lead ahead plus the timeout
TRAJECTORY_FIELDS = ("x_d_m", "x_d_dot_m_s", "x_d_ddot_m_s2", "x_d_dddot_m_s3")


def _stamp_of(sample) -> float:
    return sample[0]


def trajectory_stamp(lab: str) -> float | None:
    """Sample time (s) from a setpoint trajectory's ``layout.dim[0].label``, ``stamp=SEC.NANOSEC``."""
    try:
        if lab.startswith("stamp="):
            sec, ns = lab[6:].split(".")
            return int(sec) + int(ns) * 1e-9
    except (IndexError, ValueError):
        pass
    return None


class SmcController(RawSensorInput, Node):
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
        sync = dp("estimate_sync", "auto", "stamp (wait for the friction estimate of the same sample: the in-process "
                  "order), latest (compute on the sensor sample with the newest estimate, one DDS hop less, but the "
                  "older estimate can make the boundary layer chatter), catchup (newest estimate advanced to the sample "
                  "with the estimator's step), auto (catchup; latest for trigger timer)", read_only=True)
        if sync not in ESTIMATE_SYNCS:
            raise NodeStartupError(f"parameter estimate_sync: '{sync}' unknown; allowed: {', '.join(ESTIMATE_SYNCS)}")
        if sync == "auto":
            # "latest" pairs the sample with an estimate one or more periods old; with
            # K/eps = 1e4 1/s that delay turns the boundary layer into a +-10 V limit
            # cycle (measured: the piston stuck 2 mm short of a step). "catchup" advances
            # that estimate to the sample with the estimator's own step: consistent like
            # "stamp" without waiting for the third DDS hop (loop benchmark: rate ratio
            # 0.75 -> 0.97, p99 latency 1.02 -> 0.89 periods). In lockstep plant_sim waits
            # for the estimate of each sample too, so estimator and controller run in parallel.
            sync = "catchup" if trig in ("sample", "lockstep") else "stamp"
        if trig == "timer":
            sync = "latest"
        self.estimate_sync = sync
        self.estimate_max_age = dp("estimate_max_age_periods", 5, "estimate_sync latest: use the newest estimate while it is "
                                   "at most this many periods older than the sample, else wait for the sample's own",
                                   low=0, high=100000)
        self.traj_timeout = dp("setpoint_trajectory_timeout", 0.1, f"use a {SETPOINT_TRAJECTORY} sample (x_d and its "
                               "derivatives, extrapolated to the sensor sample) while it is at most this far from the sample "
                               "time; otherwise hold /hydraulic/setpoint with derivatives 0", low=0.0, high=10.0, unit="s")
        self.diag_every = dp("diagnostics_decimation", 1, "publish the diagnostics on every N-th cycle", low=1, high=100000)
        self.core = ControllerCore(self.params, self.gains)
        # catchup: the estimator's own numba step, run here from its newest published state
        # over the samples it has not answered yet (same result as waiting for it)
        cd = controller_defaults()
        self._catchup = FrictionEstimatorCore(self.params, 1.0 / self.rate, cd["velocity_estimator"],
                                              float(cd["observer_bandwidth"]), float(cd["velocity_filter_time_constant"]))
        self._samples = OrderedDict()  # key -> (x_p, p1, p2) of the newest complete samples
        self.period = 1.0 / self.rate

        self.pub_cmd = self.create_publisher(Float64, topics.VALVE_COMMAND, COMMAND_QOS)
        self.pub_diag = self.create_publisher(Float64MultiArray, topics.CONTROLLER_DIAGNOSTICS, SENSOR_QOS)
        self.asm = SampleAssembler(("js", "p1", "p2", "est") if sync == "stamp" else ("js", "p1", "p2"))
        # raw (serialized) subscriptions: the loop reads its few fields with struct (see common.parse_*_raw)
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_js, SENSOR_QOS_LATEST, raw=True)
        self.create_subscription(FluidPressure, topics.CHAMBER_1_PRESSURE, self._on_p1, SENSOR_QOS_LATEST, raw=True)
        self.create_subscription(FluidPressure, topics.CHAMBER_2_PRESSURE, self._on_p2, SENSOR_QOS_LATEST, raw=True)
        self.create_subscription(JointState, topics.FRICTION_ESTIMATE, self._on_estimate, SENSOR_QOS_LATEST, raw=True)
        self._sub_sp = self.create_subscription(Float64, topics.SETPOINT, self._on_setpoint, SETPOINT_QOS)
        self._sub_traj = self.create_subscription(Float64MultiArray, SETPOINT_TRAJECTORY, self._on_trajectory, TRAJECTORY_QOS,
                                                  raw=True)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)

        self.setpoint = None
        self._traj = []  # kept trajectory samples (t, x_d and its three derivatives), ascending in t
        self.latest = None  # (x_p, p1, p2, key) newest complete sample (timer mode)
        self.estimate = None
        self._est_key = None
        self._pending = None  # latest mode: (key, x_p, p1, p2) waiting for a fresh enough estimate
        self._last_key = None
        self._t_sample = time.monotonic()  # stale check counts from start
        self.stale = False
        self.cycles = 0
        self._t_cmd = SerializedTemplate(Float64(data=SENTINELS[0]), SENTINELS[:1], stamped=False)
        self._js_names = None
        self._js_index = None
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        if trig == "timer":
            self.create_timer(self.period, self._on_timer, clock=wall)
        elif trig == "sample":  # the check needs no 1 kHz wake-ups: half the timeout is enough
            self.create_timer(max(self.period, 0.5 * self.stale_periods * self.period), self._stale_check, clock=wall)
        self.get_logger().info(f"smc_controller ({trig}, estimate {sync}) at {self.rate:g} Hz: lambda1 {self.gains.lambda1:g}, "
                               f"lambda2 {self.gains.lambda2:g}, eta {self.gains.eta:g}, eps {self.gains.eps:g}, "
                               f"{self.gains.switching_law}")
        freeze_gc()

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
            self._catchup.set_parameters(new)
        for p in params:
            if p.name == "stale_timeout_periods":
                self.stale_periods = int(p.value)
            elif p.name == "estimate_max_age_periods":
                self.estimate_max_age = int(p.value)
            elif p.name == "setpoint_trajectory_timeout":
                self.traj_timeout = float(p.value)
            elif p.name == "diagnostics_decimation":
                self.diag_every = int(p.value)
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

    def _on_trajectory(self, b) -> None:
        try:
            label, d = parse_float64_multiarray_raw(b)
        except (struct.error, UnicodeDecodeError, ValueError):
            label, d = "", ()
        t = trajectory_stamp(label)
        L = self.params["stroke"]
        if t is None or len(d) < 4 or not all(math.isfinite(v) for v in d[:4]) or not 0.0 <= d[0] <= L:
            self.get_logger().warning(f"setpoint trajectory {list(d[:4])} (stamp {t}) refused: needs a stamp label, four "
                                      f"finite values and x_d inside the stroke 0..{L:g} m", throttle_duration_sec=2.0)
            return
        # kept sorted by stamp (samples come ahead of time, maybe out of order); a repeated stamp replaces
        sample = (t, float(d[0]), float(d[1]), float(d[2]), float(d[3]))
        tr = self._traj
        i = bisect.bisect_left(tr, t, key=_stamp_of)
        if i < len(tr) and tr[i][0] == t:
            tr[i] = sample
        else:
            tr.insert(i, sample)
            if len(tr) > TRAJECTORY_KEEP:
                del tr[0]

    def _on_estimate(self, b) -> None:
        try:
            sec, ns, _, pos, vel, eff = parse_joint_state_raw(b)
            est = FrictionEstimate(pos[0], vel[0], pos[1], vel[1], eff[0], eff[1])
        except (IndexError, struct.error):
            self.get_logger().warning("malformed friction estimate ignored", throttle_duration_sec=5.0)
            return
        key = (sec, ns)
        if self.estimate_sync == "stamp":
            self._on_part("est", key, est)
            return
        if self._est_key is None or key > self._est_key:
            self.estimate, self._est_key = est, key
        pend = self._pending
        if pend is not None and key >= pend[0]:
            self._pending = None
            self._cycle(pend[1], pend[2], pend[3], est, pend[0])

    def _on_part(self, kind, key, value) -> None:
        if self._last_key is not None and key <= self._last_key:
            return  # this stamp is answered already (re-sent sample) or older
        d = self.asm.add(kind, key, value)
        if d is None:
            return
        self._last_key = key
        self._t_sample = time.monotonic()
        if self.estimate_sync == "catchup":
            self._samples[key] = (d["js"], d["p1"], d["p2"])
            while len(self._samples) > self.estimate_max_age + 2:
                self._samples.popitem(last=False)
        if self.trigger == "timer":
            self.latest = (d["js"], d["p1"], d["p2"], key)
            return
        if self.estimate_sync == "stamp":
            self._cycle(d["js"], d["p1"], d["p2"], d["est"], key)
            return
        ek = self._est_key
        if ek is not None and (key[0] - ek[0]) + (key[1] - ek[1]) * 1e-9 <= self.estimate_max_age * self.period + 1e-9:
            self._pending = None
            est = self._caught_up(key) if self.estimate_sync == "catchup" and ek < key else self.estimate
            self._cycle(d["js"], d["p1"], d["p2"], est, key)
        else:
            self._pending = (key, d["js"], d["p1"], d["p2"])  # wait for this sample's own estimate

    def _caught_up(self, key):
        """The estimate for sample ``key``: the newest published one (older) advanced over the
        buffered samples after it with the estimator's step (estimators.friction_estimator_step)."""
        ek, est = self._est_key, self.estimate
        base = self._samples.get(ek)
        if base is None:
            return est
        self._catchup.restore(est, *base)
        out = est
        for k, (x_p, p1, p2) in self._samples.items():
            if ek < k <= key:
                out = self._catchup.update(x_p, p1, p2)
        return out

    # --- cycles -------------------------------------------------------------------------
    def _on_timer(self) -> None:
        if self._stale_check() or self.latest is None or self.estimate is None:
            return
        x_p, p1, p2, key = self.latest
        self._cycle(x_p, p1, p2, self.estimate, key, labelled=False)

    def _stale_check(self) -> bool:
        if self._last_key is None:
            return True  # no sample yet: nothing to control (plant_sim / bridge watchdog holds 0 V)
        age = time.monotonic() - self._t_sample
        if age > self.stale_periods * self.period:
            if not self.stale:
                self.stale = True
                self.get_logger().warning(f"sensor data stale ({age * 1e3:.1f} ms without a complete sample): valve 0 V")
            self.pub_cmd.publish(self._t_cmd.pack(0.0))
            diag = [0.0] * N_DIAG
            diag[7] = 1.0
            diag[8] = self.setpoint if self.setpoint is not None else math.nan
            self.pub_diag.publish(serialize_float64_multiarray(diag))
            return True
        return False

    def reference(self, t: float) -> tuple:
        """(x_d, x_d', x_d'', x_d''') for a sensor sample at time t: the trajectory sample with the
        newest stamp at or before t (the earliest one if all are later), third-order
        Taylor-extrapolated from its stamp to t, while that is within ``setpoint_trajectory_timeout``;
        otherwise the held setpoint with derivatives 0. Choosing by stamp, not by arrival, keeps the
        lockstep graph independent of when the setpoint process's messages come in
        (``setpoint sine`` publishes them ``--lead`` ahead)."""
        if self._traj:
            tr = self._traj[max(0, bisect.bisect_right(self._traj, t, key=_stamp_of) - 1)]
            h = t - tr[0]
            if -self.traj_timeout <= h <= self.traj_timeout:
                _, x, v, a, j = tr
                xd = x + h * (v + h * (0.5 * a + h * j / 6.0))
                return min(max(xd, 0.0), self.params["stroke"]), v + h * (a + 0.5 * h * j), a + h * j, j
        return self.setpoint, 0.0, 0.0, 0.0

    def _cycle(self, x_p, p1, p2, est, key, labelled: bool = True) -> None:
        if self.stale:
            self.stale = False
            self.get_logger().info("sensor data back: control resumed")
        if self.setpoint is None:
            self.setpoint = float(x_p)  # hold where the piston is
            self.get_logger().info(f"no setpoint yet: holding x_p = {x_p:.4f} m")
        ref = self.reference(key[0] + key[1] * 1e-9)
        out = self.core.compute(x_p, p1, p2, est, ref)
        u = float(out.u) if math.isfinite(out.u) else 0.0
        self.pub_cmd.publish(self._t_cmd.pack(u))
        self.cycles += 1
        if self.cycles % self.diag_every:
            return
        diag = (float(out.tracking_error), float(out.s), float(out.u_linear), float(out.u_robust), float(out.f_hat),
                float(out.b), u, 0.0, float(ref[0]))
        # labelled: the sample this cycle answers, for recorders: label "stamp=SEC.NANOSEC"
        self.pub_diag.publish(serialize_float64_multiarray(diag, f"stamp={key[0]}.{key[1]:09d}" if labelled else ""))


def main(args=None):
    apply_realtime_from_env()
    return run_node(SmcController, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())
