"""smc_controller: the chapter 6 sliding-mode law as a node.

Subscribes to ``joint_states`` and the two chamber pressures (relative names,
default namespace ``/hydraulic``), ``setpoint`` and ``setpoint_trajectory``;
publishes ``valve_command`` (Float64, V) and ``controller_diagnostics``
(Float64MultiArray, ``topics.DIAGNOSTICS_FIELDS`` in order,
``layout.dim[0].label`` = ``stamp=SEC.NANOSEC`` of the answered sample).

One cycle per sensor sample, as soon as its joint state and both pressures
(one header stamp) are in: the controller's own friction estimator
(:class:`~hydraulic_ros.control.runtime.FrictionEstimatorCore`, the numba step
the in-process simulator runs, eq. 5.5-5.7 on the kinematic observer) takes the
sample, then the law (:class:`~hydraulic_ros.control.runtime.ControllerCore`)
computes the command. The controller owns the estimator state it uses: it
waits for no other node, and its estimator's parameters are its own
(``velocity_estimator``, ``observer_bandwidth``,
``velocity_filter_time_constant`` and the plant model); the friction_estimator
node runs the same step for everyone else (plots, recordings) and gives the
same numbers when it has the same parameters. With ``use_sim_time`` (plant_sim
lockstep) every stamp is answered exactly once and there is no wall-clock stale
check; otherwise no complete sample for ``stale_timeout_periods`` periods ->
0 V, ``sensor_stale`` = 1 on the diagnostics, and control resumes with the next
complete sample.

Overruns (real time, as ros2_control's controller manager counts them): a
cycle on a sample older than ``max_sample_age_periods`` (its stamp against the
system clock) is *late*: the estimator takes the sample, but the command is 0 V (``sensor_stale`` = 1; one
log line per episode), and 0 V is held until ``overrun_hold_periods``
consecutive samples were on time again, so the valve is never driven on old
samples nor switched between the law and 0 V from sample to sample; sample
periods missing between two stamps are *skipped*; 0 V commands of the stale
check are *stale* (they start the same hold). The three counts since
start are the last fields of every diagnostics message. On SIGINT/SIGTERM the
controller publishes 0 V and waits (at most 0.5 s) for it to be acknowledged
before it exits. (Removed in issue 12: the ``timer`` trigger and the
``estimate_sync`` modes that took another node's estimate; ``latest`` paired a
sample with an estimate a period old and limit-cycled at K/eps = 1e4 1/s.)

Setpoint: ``setpoint`` (std_msgs/Float64, absolute piston position, m) is held
with x_d' = x_d'' = x_d''' = 0; any publisher is heard (reliable, volatile
subscription; a late-joining controller also takes the last sample of a
transient-local publisher such as ``setpoint step``: ``qos.LatchedInput``).
Optional ``setpoint_trajectory`` (std_msgs/Float64MultiArray ``[x_d, x_d',
x_d'', x_d''']`` in m, m/s, m/s^2, m/s^3, ``layout.dim[0].label`` =
``stamp=SEC.NANOSEC`` of the sample; published by ``setpoint sine``): the
sample with the newest stamp at or before the sensor sample, third-order
Taylor-extrapolated to it, while within ``setpoint_trajectory_timeout``;
otherwise the held setpoint. Refused with a warning, never used: non-finite
values and values outside ``0..stroke``. Before the first setpoint the
controller holds the first measured position.

Parameters: :data:`PARAMS` (gains of :class:`SlidingModeGains`, the estimator,
the plant model, the pressure sensors' offset and gain, timing), validated on set (refused with the reason, old value
kept), taking effect on the next cycle; ``control_rate`` is read-only.

Performance (loop benchmark): raw (CDR) subscriptions read with ``struct``
(``cdr.py``), keep-last-1, pre-serialized command and diagnostics,
``freeze_gc()`` after construction.

    smc_controller --ros-args --params-file config/smc_controller.yaml
"""
from __future__ import annotations

import bisect
import dataclasses
import math
import struct
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64, Float64MultiArray

from .. import topics
from ..control.estimators import VELOCITY_METHODS, estimator_config
from ..control.runtime import ControllerCore, FrictionEstimatorCore, warm_up
from ..control.sliding_mode import SlidingModeGains
from ..topics import label_stamp, stamp_label
from .cdr import SENTINELS, SerializedTemplate, parse_float64_multiarray_raw, serialize_float64_multiarray
from .messages import RawSensorInput, SampleAssembler
from .param_table import (
    Param, ParamTable, build_plant_parameters, build_sensor_artefacts, plant_defaults, plant_model_params, sensor_params,
)
from .qos import COMMAND_QOS, LOCKSTEP_OUTPUT_QOS, STREAM_QOS, TRAJECTORY_LATCHED_QOS, TRAJECTORY_QOS, LatchedInput
from .realtime import apply_realtime_from_env, freeze_gc
from .spin import run_node

N_DIAG = len(topics.DIAGNOSTICS_FIELDS)
D = topics.DIAG
TRAJECTORY_KEEP = 128  # trajectory samples kept: at the 10 ms grid more than --lead (<= 1 s) ahead plus the timeout

# --- parameter table -------------------------------------------------------------------------
# One entry per SlidingModeGains field (thesis chapter 6; ranges are the ROS descriptor's, the
# gains' own validate() gives the reason for a value it refuses, e.g. "sliding surface unstable");
# a field added there without an entry
# here still becomes a parameter (type and default from the dataclass, no range: the gains'
# own validate() refuses bad values) -- add an entry for its description, unit and range.
_GAIN_ENTRIES = {
    "lambda1": Param("lambda1", float, None, "sliding surface coefficient of e' (eq. 6.14, > 0)", "1/s", low=0.0, low_open=True,
                     high=1e6, rebuild="gains"),
    "lambda2": Param("lambda2", float, None, "sliding surface coefficient of e (eq. 6.14, > 0)", "1/s^2", low=0.0, low_open=True,
                     high=1e9, rebuild="gains"),
    "eta": Param("eta", float, None, "reaching gain, K = uncertainty_bound + eta (eq. 6.31, > 0)", "m/s^3", low=0.0, low_open=True,
                 high=1e9, rebuild="gains"),
    "eps": Param("eps", float, None, "boundary-layer thickness of sat(s/eps) (> 0)", "m/s^2", low=0.0, low_open=True, high=1e6,
                 rebuild="gains"),
    "switching_law": Param("switching_law", str, None, "switching function: sat (boundary layer) or sgn",
                           choices=("sat", "sgn"), rebuild="gains"),
    "uncertainty_bound": Param("uncertainty_bound", float, None, "bound F on |f_hat - f| (eq. 6.31)", "m/s^3", low=0.0,
                               high=1e9, rebuild="gains"),
}
GAIN_DEFAULTS = dataclasses.asdict(SlidingModeGains())
"""The 1 kHz defaults, from their one home :class:`~hydraulic_ros.control.sliding_mode.SlidingModeGains`
(thesis lambda1 8, lambda2 32, eta 1e4; eps 1.0 instead of the thesis' 0.1)."""


def gain_params() -> tuple[Param, ...]:
    """Table entries for every field of :class:`SlidingModeGains`, in its order."""
    out = []
    for f in dataclasses.fields(SlidingModeGains):
        e = _GAIN_ENTRIES.get(f.name)
        default = GAIN_DEFAULTS.get(f.name, f.default)
        if e is None:
            kind = type(f.default) if isinstance(f.default, (bool, int, float, str)) else float
            e = Param(f.name, float if kind is int else kind, None, f"SlidingModeGains.{f.name}", rebuild="gains")
        out.append(dataclasses.replace(e, default=float(default) if e.type is float else default))
    return tuple(out)


def estimator_params(rate_name: str) -> tuple[Param, ...]:
    """The estimator's settings (the controller's own estimator and the friction_estimator node).

    Parameters
    ----------
    rate_name : str
        Name of the node's sample-rate parameter [Hz] (bounds the observer bandwidth).

    Returns
    -------
    tuple of Param
        ``velocity_estimator``, ``observer_bandwidth`` [rad/s], ``velocity_filter_time_constant`` [s].
    """
    return (
        Param("velocity_estimator", str, "observer", "velocity estimator: observer (kinematic (x, v, a) observer on the "
              "LVDT) or filtered_derivative (thesis 1/(tau s + 1))", choices=tuple(VELOCITY_METHODS), rebuild="estimator"),
        Param("observer_bandwidth", float, 100.0, f"observer triple pole (<= {rate_name})", "rad/s", low=0.0, low_open=True,
              high=1e6, rebuild="estimator"),
        Param("velocity_filter_time_constant", float, 0.4, "thesis velocity filter time constant (filtered_derivative)",
              "s", low=0.0, low_open=True, high=100.0, rebuild="estimator"),
    )


def build_gains(v) -> SlidingModeGains:
    """Validated sliding-mode gains of the node's parameters.

    Parameters
    ----------
    v : mapping
        Parameter values by name: the ``SlidingModeGains`` fields (``lambda1`` [1/s],
        ``lambda2`` [1/s^2], ``eta``, ``uncertainty_bound`` [m/s^3], ``eps`` [m/s^2], ``switching_law``).

    Returns
    -------
    SlidingModeGains
        The gains.

    Raises
    ------
    GainError
        If the gains are invalid.
    """
    return SlidingModeGains(**{f.name: v[f.name] for f in dataclasses.fields(SlidingModeGains)}).validate()


def build_estimator_config(v, rate_name: str = "control_rate"):
    """Estimator configuration array of the node's parameters.

    Parameters
    ----------
    v : mapping
        Parameter values by name: ``velocity_estimator``, ``observer_bandwidth`` [rad/s],
        ``velocity_filter_time_constant`` [s], ``mass`` [kg] and the rate.
    rate_name : str, optional
        Name of the sample-rate parameter [Hz]; the estimator steps at ``1 / rate`` [s].

    Returns
    -------
    numpy.ndarray
        See :func:`~hydraulic_ros.control.estimators.estimator_config`.

    Raises
    ------
    ValueError
        If the velocity estimator is unknown.
    """
    return estimator_config(v["velocity_estimator"], v["observer_bandwidth"], v["velocity_filter_time_constant"],
                            v["mass"], 1.0 / v[rate_name])


PARAMS = ParamTable(
    gain_params(),
    estimator_params("control_rate"),
    Param("control_rate", float, 1000.0, "control rate = sensor sample rate (estimator step 1/dt)", "Hz", low=1.0,
          high=20000.0, read_only=True),
    Param("stale_timeout_periods", int, 10, "periods without a complete sensor sample before 0 V (not with sim time)",
          low=1, high=100000, rebuild="stale_check"),
    Param("max_sample_age_periods", float, 5.0, "a sample older than this many periods when its cycle runs (stamp "
          "against the system clock) is late: 0 V instead of the law's command (not with sim time)", low=0.0,
          low_open=True, high=100000.0),
    Param("overrun_hold_periods", int, 20, "after a late or stale cycle, hold 0 V until this many consecutive "
          "samples were on time (not with sim time; 0: only the late cycle itself)", low=0, high=100000),
    Param("setpoint_trajectory_timeout", float, 0.1, "use a setpoint_trajectory sample while its stamp is at most this "
          "far from the sensor sample; otherwise hold setpoint with derivatives 0", "s", low=0.0, high=10.0),
    Param("diagnostics_decimation", int, 1, "publish the diagnostics on every N-th cycle", low=1, high=100000),
    plant_model_params("model"),
    # the sensor chain's pressure part and LVDT nonlinearity, undone on every sample before the estimator
    # and the law (hydraulic-diagnose --write-params writes these names); the LVDT lag is not compensated,
    # so the controller does not declare position_sensor_lag (a parameter it would accept and ignore)
    sensor_params(("pressure_sensor_offset_p1", "pressure_sensor_offset_p2", "pressure_sensor_gain_p1",
                   "pressure_sensor_gain_p2", "position_sensor_quadratic", "position_sensor_centre")),
)
def _uncompensated() -> dict:
    """The model's plant parameters of the effects the law cannot compensate (each effect module says
    why, :func:`hydraulic_ros.diagnose.effects.uncompensated_parameters`)."""
    from ..diagnose.effects import uncompensated_parameters
    from ..model.parameters import PARAMETER_NAMES

    return {k: why for k, why in uncompensated_parameters().items() if k in PARAMETER_NAMES}


UNCOMPENSATED = _uncompensated()
"""Model parameters the law does not use: a non-neutral value is accepted (it is the plant model,
shared with the other nodes) and logged once as not compensated."""


def _pressure_correction(v):
    """The sensor artefacts to undo: pressure offset and gain, LVDT nonlinearity (None when neutral)."""
    a = build_sensor_artefacts(v)
    return None if a.is_neutral() else a


def default_gains() -> SlidingModeGains:
    """The controller's default gains (:data:`GAIN_DEFAULTS`), as the node starts with them."""
    return build_gains(PARAMS.defaults(plant_defaults()))


def _stamp_of(sample) -> float:
    return sample[0]


def trajectory_stamp(lab: str) -> float | None:
    """Sample time (s) from a setpoint trajectory's ``layout.dim[0].label``, ``stamp=SEC.NANOSEC``.

    Parameters
    ----------
    lab : str
        The label.

    Returns
    -------
    float or None
        The time [s], or None if the label carries none.
    """
    k = label_stamp(lab)
    return None if k is None else k[0] + k[1] * 1e-9


class SmcController(RawSensorInput, Node):
    """The chapter 6 sliding-mode controller as a node (module docstring).

    Subscribes to ``joint_states`` (x_p m), ``chamber_1/pressure`` and ``chamber_2/pressure`` (Pa),
    ``setpoint`` (m) and ``setpoint_trajectory`` (m and its derivatives); publishes ``valve_command``
    (V, one per complete sample) and ``controller_diagnostics`` (``topics.DIAGNOSTICS_FIELDS``).

    Parameters
    ----------
    **node_kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).

    Notes
    -----
    ROS parameters: :data:`PARAMS` (gains lambda1 1/s, lambda2 1/s^2, eta m/s^3, eps m/s^2, the
    estimator, the plant model, timing; ``control_rate`` Hz read-only). Not a lifecycle node: it
    computes from the first complete sample on. With ``use_sim_time`` it answers every sample stamp
    exactly once; in real time it counts late, skipped and stale cycles and commands 0 V on late or
    stale data. Exit (SIGINT/SIGTERM, :meth:`destroy_node`): 0 V published first.
    """

    PROGRAM = "smc_controller"

    def __init__(self, **node_kwargs):
        node_kwargs.setdefault("namespace", topics.DEFAULT_NAMESPACE)
        super().__init__("smc_controller", **node_kwargs)
        self.params_binding = b = PARAMS.bind(self, {
            "model": build_plant_parameters, "gains": build_gains, "estimator": build_estimator_config,
            "stale_check": lambda v: int(v["stale_timeout_periods"]), "sensor": _pressure_correction}, self._apply,
            defaults=plant_defaults())
        v = b.values
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        self.rate = v["control_rate"]
        self.period = 1.0 / self.rate
        self.params = b.built["model"]
        self.gains = b.built["gains"]
        self.core = ControllerCore(self.params, self.gains)
        self.estimator = FrictionEstimatorCore(self.params, self.period)
        self.estimator.set_config(b.built["estimator"])
        self.sensor = b.built["sensor"]
        self.core.set_sensor_artefacts(self.sensor)
        self._note_uncompensated(self.params)

        self.pub_cmd = self.create_publisher(Float64, topics.VALVE_COMMAND,
                                             LOCKSTEP_OUTPUT_QOS if self.sim_time else COMMAND_QOS)
        self.pub_diag = self.create_publisher(Float64MultiArray, topics.CONTROLLER_DIAGNOSTICS, STREAM_QOS)
        self.asm = SampleAssembler(("js", "p1", "p2"))
        self.subscribe_sensors()  # raw (serialized) subscriptions, read with struct (cdr.py)
        self.setpoint_input = LatchedInput(self, Float64, topics.SETPOINT, self._on_setpoint)
        self._sub_traj = self.create_subscription(Float64MultiArray, topics.SETPOINT_TRAJECTORY, self._on_trajectory,
                                                  TRAJECTORY_QOS, raw=True)
        # and a transient-local one: `setpoint sine` waits until this reader has acknowledged its first samples
        # (the start handshake, qos.TRAJECTORY_LATCHED_QOS); the two deliver the same samples, which replace
        # each other by stamp. A default-QoS publisher of trajectories meets it as incompatible (not logged here)
        from rclpy.event_handler import SubscriptionEventCallbacks

        self._sub_traj_latched = self.create_subscription(
            Float64MultiArray, topics.SETPOINT_TRAJECTORY, self._on_trajectory, TRAJECTORY_LATCHED_QOS, raw=True,
            event_callbacks=SubscriptionEventCallbacks(incompatible_qos=lambda _e: None))

        self.setpoint = None
        self._traj = []  # kept trajectory samples (t, x_d and its three derivatives), ascending in t
        self._last_key = None
        self._t_sample = time.monotonic()  # stale check counts from start
        self.stale = False
        self.late = False
        self.cycles = 0
        self.late_cycles = 0
        self.skipped_cycles = 0
        self.stale_cycles = 0
        self._prev_ns = None  # stamp (ns) of the previous cycle's sample
        self._hold = 0  # on-time samples still needed before the law's command is used again
        self._t_cmd = SerializedTemplate(Float64(data=SENTINELS[0]), SENTINELS[:1], stamped=False)
        self._stale_timer = None
        self._start_stale_check()
        self.get_logger().info(f"smc_controller at {self.rate:g} Hz{' (sim time)' if self.sim_time else ''}: "
                               f"lambda1 {self.gains.lambda1:g}, lambda2 {self.gains.lambda2:g}, eta {self.gains.eta:g}, "
                               f"eps {self.gains.eps:g}, {self.gains.switching_law}; estimator {v['velocity_estimator']}")
        warm_up(self.params, self.gains, self.period, b.built["estimator"])
        freeze_gc()

    # --- parameters (PARAMS) ------------------------------------------------------------
    def _note_uncompensated(self, params) -> None:
        from ..model.parameters import SPEC_BY_NAME

        for name, why in UNCOMPENSATED.items():
            if params[name] != SPEC_BY_NAME[name].default:
                self.get_logger().warning(f"model {name} = {params[name]:g}: {why}")

    def _apply(self, changes, built) -> None:
        if "sensor" in built:
            self.sensor = built["sensor"]
            self.core.set_sensor_artefacts(self.sensor)
        if "model" in built:
            self._note_uncompensated(built["model"])
            self.params = built["model"]
            self.core.set_parameters(self.params)
            self.estimator.set_parameters(self.params)
        if "gains" in built:
            self.gains = built["gains"]
            self.core.set_gains(self.gains)
        if "estimator" in built:
            self.estimator.set_config(built["estimator"])
        if "stale_check" in built:
            self._start_stale_check()
        if "overrun_hold_periods" in changes:
            self._hold = min(self._hold, changes["overrun_hold_periods"])  # a shorter hold applies at once

    @property
    def traj_timeout(self) -> float:
        """Setpoint trajectory timeout [s] (parameter ``setpoint_trajectory_timeout``)."""
        return self.params_binding.values["setpoint_trajectory_timeout"]

    def _start_stale_check(self) -> None:
        if self.sim_time:
            return  # simulated time stands still while plant_sim waits for us: no wall-clock staleness
        if self._stale_timer is not None:
            self.destroy_timer(self._stale_timer)
        n = self.params_binding.values["stale_timeout_periods"]
        # half the timeout is enough: the check needs no 1 kHz wake-ups
        self._stale_timer = self.create_timer(max(self.period, 0.5 * n * self.period), lambda: self._stale_check(),
                                              clock=Clock(clock_type=ClockType.STEADY_TIME))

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

    def _on_part(self, kind, key, value) -> None:
        if self._last_key is not None and key <= self._last_key:
            return  # this stamp is answered already (re-sent lockstep sample) or older
        d = self.asm.add(kind, key, value)
        if d is None:
            return
        self._last_key = key
        self._t_sample = time.monotonic()
        self._cycle(d["js"], d["p1"], d["p2"], key)

    # --- cycles -------------------------------------------------------------------------
    def _stale_check(self, now: float | None = None) -> None:
        """0 V when no complete sample came for ``stale_timeout_periods`` periods (``now``: monotonic s,
        injectable for tests)."""
        if self._last_key is None:
            return  # no sample yet: nothing to control (plant_sim / bridge watchdog holds 0 V)
        age = (time.monotonic() if now is None else now) - self._t_sample
        if age > self.params_binding.values["stale_timeout_periods"] * self.period:
            if not self.stale:
                self.stale = True
                self.get_logger().warning(f"sensor data stale ({age * 1e3:.1f} ms without a complete sample): valve 0 V")
            self.stale_cycles += 1
            self._hold = self.params_binding.values["overrun_hold_periods"]
            self.pub_cmd.publish(self._t_cmd.pack(0.0))
            diag = [0.0] * N_DIAG
            diag[D["sensor_stale"]] = 1.0
            diag[D["setpoint_m"]] = self.setpoint if self.setpoint is not None else math.nan
            self._counters(diag)
            self.pub_diag.publish(serialize_float64_multiarray(diag))

    def _counters(self, diag) -> None:
        diag[D["late_cycles"]], diag[D["skipped_cycles"]], diag[D["stale_cycles"]] = (
            float(self.late_cycles), float(self.skipped_cycles), float(self.stale_cycles))

    def _overrun(self, key, now_ns: int | None = None) -> bool:
        """Real time only: count skipped periods before this sample; True when the command must be 0 V: the
        sample is late (older than ``max_sample_age_periods`` against the system clock, ``now_ns``
        injectable for tests), or fewer than
        ``overrun_hold_periods`` on-time samples followed the last late or stale cycle."""
        v = self.params_binding.values
        stamp_ns = key[0] * 1_000_000_000 + key[1]
        gap = 1.0
        if self._prev_ns is not None:
            gap = (stamp_ns - self._prev_ns) * 1e-9 / self.period
            if round(gap) > 1:
                self.skipped_cycles += round(gap) - 1
        self._prev_ns = stamp_ns
        age = ((time.time_ns() if now_ns is None else now_ns) - stamp_ns) * 1e-9
        limit = v["max_sample_age_periods"]
        late = age > limit * self.period
        if late:
            self.late_cycles += 1
            if not self.late and self._hold == 0:
                self.get_logger().warning(f"late sensor data ({age * 1e3:.1f} ms old; limit {limit:g} periods): valve 0 V until "
                                          f"{v['overrun_hold_periods']} samples are on time again")
            self._hold = v["overrun_hold_periods"]
        elif self._hold > 0:
            self._hold -= 1
            if self._hold == 0:
                self.get_logger().info(f"sensor data on time again: control resumed ({self.late_cycles} late, "
                                       f"{self.stale_cycles} stale cycles so far)")
        self.late = late
        return late or self._hold > 0

    def destroy_node(self):
        """Publish 0 V (and wait up to 0.5 s for its acknowledgement) before the node goes."""
        try:
            from rclpy.duration import Duration

            self.pub_cmd.publish(self._t_cmd.pack(0.0))
            self.pub_cmd.wait_for_all_acked(Duration(seconds=0.5))
            self.get_logger().info("stopping: valve command 0 V sent")
        except Exception:  # noqa: BLE001 - context already gone: the other side's watchdog holds 0 V
            pass
        return super().destroy_node()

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
            timeout = self.traj_timeout
            if -timeout <= h <= timeout:
                _, x, v, a, j = tr
                xd = x + h * (v + h * (0.5 * a + h * j / 6.0))
                return min(max(xd, 0.0), self.params["stroke"]), v + h * (a + 0.5 * h * j), a + h * j, j
        return self.setpoint, 0.0, 0.0, 0.0

    def _cycle(self, x_p, p1, p2, key) -> None:
        if self.stale:
            self.stale = False
            self.get_logger().info("sensor data back: control resumed")
        if self.setpoint is None:
            self.setpoint = float(x_p)  # hold where the piston is
            self.get_logger().info(f"no setpoint yet: holding x_p = {x_p:.4f} m")
        # known sensor artefacts undone, chamber pressures from the port ones behind hoses (neutral: as measured)
        x_p, p1, p2, pv1, pv2 = self.core.correct_sample(x_p, p1, p2)
        est = self.estimator.update(x_p, p1, p2)
        ref = self.reference(key[0] + key[1] * 1e-9)
        out = self.core.compute(x_p, p1, p2, est, ref, valve_pressures=(pv1, pv2))
        late = False if self.sim_time else self._overrun(key)
        u = float(out.u) if math.isfinite(out.u) and not late else 0.0
        self.pub_cmd.publish(self._t_cmd.pack(u))
        self.cycles += 1
        if self.cycles % self.params_binding.values["diagnostics_decimation"]:
            return
        diag = [float(out.tracking_error), float(out.s), float(out.u_linear), float(out.u_robust), float(out.f_hat),
                float(out.b), u, 1.0 if late else 0.0, float(ref[0]), 0.0, 0.0, 0.0]
        self._counters(diag)
        # the sample this cycle answers, for recorders and the lockstep driver
        self.pub_diag.publish(serialize_float64_multiarray(diag, stamp_label(*key)))


def main(args=None):
    """Entry point of the ``smc_controller`` node; returns the exit code (2: cannot start)."""
    apply_realtime_from_env()
    return run_node(SmcController, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())
