"""plant_sim: the core simulator behind the hardware_bridge's topics, QoS and units.

Publishes per sample, all with one header stamp: ``joint_states`` (piston x_p
m, spool x_v V), ``chamber_1/pressure``, ``chamber_2/pressure`` (and
``supply/pressure`` when ``publish_supply``); takes ``valve_command``
(Float64, V). Relative names, default namespace ``/hydraulic``. Optional white
sensor noise (``sensor_noise``: the typical levels of docs/design/plant_model.md,
``noise_seed``).

The simulated plant is plant_sim's own: its plant parameters (the table's
``plant`` group, defaults ``config/hydraulic_ros.yaml``) are the *true* plant,
separate from the controller's model parameters (the controller's ``model``
group), even where both start from the same file. Every catalogue effect is one
of them (valve null bias, deadband, asymmetry, delay; leakage, payload as
``mass``, load spring, friction forms), and the true sensor chain is too:
``pressure_sensor_offset_p1/_p2``, ``pressure_sensor_gain_p1/_p2`` (measured =
gain p + offset), ``position_sensor_quadratic`` and ``_centre`` (LVDT nonlinearity),
``position_sensor_lag`` and ``_order`` (LVDT 1/(tau s + 1)^n); behind hoses
(``line_resistance`` > 0) the pressure sensors read the valve ports.
A file keyed ``/**/plant_sim:`` (``config/effects/*.yaml``) reaches plant_sim
only, so it hides an effect from everything else in the graph. Every accepted change
rebuilds the simulator from the next step on, state kept (a new
``valve_delay`` fills the delay line with the command in force).

If the simulator cannot meet its tolerance (``IntegrationError``), plant_sim
logs one line, sets the valve to 0 V and publishes no samples (never a frozen
state as if it were valid); it tries one step with 0 V every 0.1 s wall time
and after every accepted plant-parameter change, and resumes publishing once a
step succeeds.

Clock modes (parameter ``clock_mode``):

``realtime``
    A sampling thread at ``sample_rate`` (wall clock): publish sample k, sleep
    to the next period, apply the newest command (held), advance the plant one
    dt. Stamps are the sample's place on the period grid (system time at the
    start plus k dt), so a recording's samples are uniformly spaced; a late
    period (more than one period behind) is counted as missed, publishes no
    sample, and the plant still advances through it (plant time = wall time).
    Watchdog: no command within ``watchdog_timeout`` -> 0 V, logged once per
    episode. For the loop benchmark it records, per sample, the wall time from
    publishing it to the first command that arrives after it (``latency_log``:
    a ``.npz`` written on shutdown, with the missed cycles and the achieved
    rate).

``lockstep``
    Simulated time, published on ``/clock`` (rosgraph_msgs/Clock); the other
    nodes run with ``use_sim_time:=true``. Ordering of one cycle k:

    1. plant_sim publishes ``/clock`` = t_k = k dt (every ``clock_period``),
       then the sample with stamp t_k, and waits ("pending");
    2. in parallel: friction_estimator, having all three messages of stamp
       t_k, updates its state once and publishes the estimate with stamp t_k;
       smc_controller runs its own estimator and the law once for t_k and
       publishes one command (reliable);
    3. the first command that plant_sim receives while pending answers sample
       k (the command topic is reliable and in order, and the controller
       answers every stamp exactly once, so counting is the sequence match);
       with ``lockstep_wait_for_estimate`` (default) plant_sim also waits for
       the estimate of stamp t_k, so the estimator has used every sample
       before the next one exists (its keep-last-1 subscriptions never drop
       one);
    4. plant_sim advances one dt with the command held and goes to 1.

    This is the order of the in-process simulator (measure -> estimator ->
    law -> plant advance). Sensor topics are best effort: if no answer comes
    within ``lockstep_resend_timeout`` (wall s) plant_sim re-publishes the same
    sample; the estimator re-sends its cached estimate for a stamp it already
    processed (never updates twice), the controller ignores a stamp it already
    answered. ``run_until`` (sim s, < 0: forever) pauses the simulation at that
    time; it is a run-time parameter, so a driver can hold the plant, change
    setpoints, then let it run on. While paused or waiting, /clock is
    re-published at 10 Hz so late joiners learn the time (while running: the
    last value, never a new one, so nothing sampling on /clock sees a
    wall-timed tick). No watchdog in lockstep: simulated time stands still
    while nobody answers. ``lockstep_max_speed`` (> 0) caps the pace at that
    many simulated seconds per wall second: a free-running lockstep graph takes
    every CPU cycle it gets, and a recorder beside it on a busy machine then
    loses bursts of best-effort messages (measured: 133 samples in a row).

    plant_sim --ros-args -p clock_mode:=lockstep
    smc_controller --ros-args -p use_sim_time:=true

Messages per cycle: chamber_1, chamber_2, then joint_states (subscribers
complete a sample on it); the supply pressure only every ``sample_rate /
supply_rate`` samples (default 10 Hz: it is constant in the model); lockstep
``/clock`` every ``clock_period`` (default 10 ms simulated; every sample would
cost a callback in each ``use_sim_time`` node).

Performance (loop benchmark): the realtime thread sleeps to the absolute
deadline, never spins (a busy-wait held the GIL the command callback needs);
pre-serialized messages (``cdr.py``); ``freeze_gc()`` after construction;
``$HYDRAULIC_ROS_RT_PRIORITY`` (``realtime.py``).
"""
from __future__ import annotations

import math
import threading
import time

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from .. import topics
from ..exceptions import IntegrationError, NodeStartupError
from ..model.plant import XP, XV
from ..model.sensors import TYPICAL_NOISE
from ..sim.integrator import PlantSimulator
from .cdr import parse_stamp_raw
from .messages import SensorSamplePublisher, float_to_stamp
from ..model.sensors import PositionLag
from .param_table import (
    Param, ParamTable, build_plant_parameters, build_sensor_artefacts, plant_defaults, plant_model_params, sensor_params,
)
from .qos import CLOCK_QOS, COMMAND_QOS, LOCKSTEP_INPUT_QOS
from .realtime import apply_realtime_from_env, freeze_gc
from .spin import run_node

CLOCK_MODES = ("realtime", "lockstep")
RETRY_PERIOD = 0.1  # s wall, between attempts to step a failed simulator

PARAMS = ParamTable(
    Param("clock_mode", str, "realtime", "realtime (wall-clock sampling thread) or lockstep (publishes /clock, "
          "advances when the controller answered)", choices=CLOCK_MODES, read_only=True),
    Param("sample_rate", float, 1000.0, "sensor sample rate = plant step 1/dt", "Hz", low=1.0, high=20000.0, read_only=True),
    Param("initial_position", float, 0.05, "piston position at start (rest state)", "m", low=0.0, high=10.0, read_only=True),
    Param("n_sub", int, 2, "integrator substeps per sample", low=1, high=1000, rebuild="plant"),
    Param("sensor_noise", bool, False, "add white sensor noise (docs/design/plant_model.md typical levels)"),
    Param("noise_seed", int, -1, "noise seed (-1: random); a new seed restarts the noise sequence", low=-1,
          high=2**31 - 1, rebuild="noise"),
    Param("watchdog_timeout", float, 0.05, "realtime: 0 V when no valve command within this time", "s", low=1e-3, high=10.0),
    Param("publish_supply", bool, True, "publish supply/pressure", read_only=True),
    Param("supply_rate", float, 10.0, "rate of supply/pressure (the supply is constant in the model; a sample-rate "
          "stream would cost a message per cycle)", "Hz", low=0.1, high=20000.0, rebuild="decimation"),
    Param("run_until", float, -1.0, "lockstep: pause at this simulated time (< 0: run forever)", "s", low=-1.0, high=1e9),
    Param("clock_period", float, 0.01, "lockstep: publish /clock every this much simulated time (and at 10 Hz wall time "
          "while waiting); each /clock costs a callback in every use_sim_time node", "s", low=0.0, high=10.0,
          rebuild="decimation"),
    Param("lockstep_resend_timeout", float, 0.5, "lockstep: re-publish an unanswered sample after this wall time", "s",
          low=0.01, high=60.0),
    Param("lockstep_max_speed", float, 0.0, "lockstep: at most this many simulated seconds per wall second (0: as "
          "fast as the graph answers; 1: real time, which leaves CPU to a recorder on a busy machine)",
          low=0.0, high=1000.0, rebuild="pace"),
    Param("lockstep_wait_for_estimate", bool, True, "lockstep: advance only once the friction estimate of the sample has "
          "arrived as well as the command (the estimator then uses every sample); false for a graph without "
          "friction_estimator"),
    Param("latency_log", str, "", "realtime: write per-sample latency statistics (.npz) here on shutdown"),
    plant_model_params("plant"),
    sensor_params(),  # the true sensor chain (pressure offset and gain, LVDT lag), neutral by default
)


def _sensor_chain(v):
    """(artefacts, LVDT lag filter) of the values; the filter starts settled at the next sample."""
    a = build_sensor_artefacts(v)
    return (None if a.is_neutral() else a), PositionLag(a.position_lag, a.position_lag_order, 1.0 / v["sample_rate"])


def _decimation(v) -> tuple[int, int]:
    """(supply every N samples, /clock every M samples)."""
    rate = v["sample_rate"]
    return max(1, int(round(rate / v["supply_rate"]))), max(1, int(round(v["clock_period"] * rate)))


class PlantSim(Node):
    """The simulated cylinder behind the hardware bridge's topics (module docstring).

    Publishes ``joint_states`` (x_p m, x_v V), ``chamber_1/pressure``, ``chamber_2/pressure`` and
    ``supply/pressure`` (Pa gauge), one stamp per sample, and in lockstep ``/clock``; subscribes to
    ``valve_command`` (V) and, in lockstep, ``friction_estimate``.

    Parameters
    ----------
    **node_kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).

    Notes
    -----
    ROS parameters: :data:`PARAMS` (``clock_mode`` realtime | lockstep, ``sample_rate`` Hz,
    ``initial_position`` m, the true plant and sensor chain, the watchdog in s, the lockstep's
    ``run_until`` s, ``lockstep_resend_timeout`` s and ``lockstep_max_speed``). Not a lifecycle node:
    it samples from construction on (realtime) or holds sample 0 until ``run_until`` lets it run
    (lockstep). On stop (:meth:`destroy_node`, SIGINT/SIGTERM) its valve goes to 0 V and the latency
    log is written.
    """

    PROGRAM = "plant_sim"

    def __init__(self, **node_kwargs):
        node_kwargs.setdefault("namespace", topics.DEFAULT_NAMESPACE)
        super().__init__("plant_sim", **node_kwargs)
        self.params_binding = b = PARAMS.bind(self, {
            "plant": lambda v: (build_plant_parameters(v), int(v["n_sub"])),
            "noise": lambda v: np.random.default_rng(None if v["noise_seed"] < 0 else v["noise_seed"]),
            "decimation": _decimation, "pace": lambda v: float(v["lockstep_max_speed"]), "sensor": _sensor_chain},
            self._apply,
            defaults=plant_defaults())
        v = b.values
        self.clock_mode = v["clock_mode"]
        self.dt = 1.0 / v["sample_rate"]
        self.params, n_sub = b.built["plant"]
        x0 = v["initial_position"]
        if x0 > self.params["stroke"]:
            raise NodeStartupError(f"parameter initial_position: {x0:g} m outside the stroke 0..{self.params['stroke']:g} m")
        self.sim = PlantSimulator(self.params, position=x0, n_sub=n_sub)
        self.rng = b.built["noise"]
        self.sensor_chain = b.built["sensor"]
        self._supply_every, self._clock_every = b.built["decimation"]

        lockstep = self.clock_mode == "lockstep"
        self.sensors = SensorSamplePublisher(self, v["publish_supply"], lockstep=lockstep)
        self.create_subscription(Float64, topics.VALVE_COMMAND, self._on_command,
                                 LOCKSTEP_INPUT_QOS if lockstep else COMMAND_QOS)
        self._wall_stamps = not self.get_parameter("use_sim_time").value
        self.commands = 0

        self._lock = threading.Lock()  # command state
        self._sim_lock = threading.Lock()  # the simulator (stepped in the sampling thread, rebuilt on set)
        self.u = 0.0
        self._t_cmd = -math.inf  # monotonic time of the last command
        self._watchdog_tripped = False
        self.k = 0
        self.failed: IntegrationError | None = None
        self._t_retry = 0.0
        self._stop = threading.Event()
        self._thread = None
        # realtime statistics
        n = int(3600 * v["sample_rate"])
        self._pub_ns = np.zeros(min(n, 2_000_000), dtype=np.int64)
        self._lat_ns = np.full(self._pub_ns.size, -1, dtype=np.int64)
        self._answered = True
        self._pend = 0
        self.missed = 0
        self._t_start = None
        self._t_end = None
        # lockstep: sample k is pending until its command (and, if waited for, its estimate) is in
        self._pending = False
        self._clock_t = 0.0
        self._have_cmd = False
        self._have_est = False
        self._u_answer = 0.0
        self._stamp_key = (0, 0)
        self._t_published = 0.0
        self._pace_ref = None  # (wall monotonic s, simulated s) the lockstep_max_speed pace counts from
        self.resends = 0  # lockstep samples published again because no answer came (logged)
        self._wall, self._wall_sleep = time.monotonic, time.sleep  # wall clock of the pace, resends, watchdog (tests inject)

        wall = Clock(clock_type=ClockType.STEADY_TIME)
        if self.clock_mode == "lockstep":
            self.pub_clock = self.create_publisher(ClockMsg, topics.CLOCK, CLOCK_QOS)
            self.create_subscription(JointState, topics.FRICTION_ESTIMATE, self._on_estimate, LOCKSTEP_INPUT_QOS, raw=True)
            self.create_timer(0.1, self._lockstep_tick, clock=wall)
            self._lockstep_advance_or_pause(first=True)
        else:
            self._thread = threading.Thread(target=self._realtime_loop, name="plant_sim_rt", daemon=True)
            self._thread.start()
        self.get_logger().info(f"plant_sim {self.clock_mode} at {v['sample_rate']:g} Hz, x_p(0) = {x0:g} m, "
                               f"watchdog {v['watchdog_timeout']:g} s, noise {'on' if v['sensor_noise'] else 'off'}")
        freeze_gc()

    # --- parameters (PARAMS) -------------------------------------------------------------
    def value(self, name: str):
        """Current value of parameter ``name`` (SI units, as the parameter table)."""
        return self.params_binding.values[name]

    def _apply(self, changes, built) -> None:
        if "plant" in built:
            params, n_sub = built["plant"]
            with self._sim_lock:
                self.sim.set_parameters(params, u_held=self.u)
                self.sim.n_sub = n_sub
                self.params = params
                self._t_retry = 0.0  # a failed simulator tries again at once with the new plant
        if "noise" in built:
            self.rng = built["noise"]
        if "sensor" in built:
            self.sensor_chain = built["sensor"]
        if "decimation" in built:
            self._supply_every, self._clock_every = built["decimation"]
        if "pace" in built or "run_until" in changes:
            self._pace_ref = None
        if self.clock_mode == "lockstep" and ("run_until" in changes or "plant" in built):
            if self.failed is not None:
                self._lockstep_retry()
            self._lockstep_advance_or_pause()

    # --- the simulator ---------------------------------------------------------------------
    def _advance(self, u: float, steps: int = 1) -> bool:
        """``steps`` plant steps with ``u`` held; False (valve to 0 V, no samples) if the simulator
        cannot meet its tolerance."""
        with self._sim_lock:
            try:
                for _ in range(steps):
                    self.sim.step(u, self.dt)
            except IntegrationError as exc:
                if self.failed is None:
                    self.get_logger().error(f"simulator failed at t = {getattr(exc, 't', math.nan):.6f} s ({exc}): "
                                            "valve to 0 V, no samples until it steps again")
                self.failed = exc
                self._t_retry = time.monotonic() + RETRY_PERIOD
                with self._lock:
                    self.u = 0.0
                return False
        if self.failed is not None:
            self.failed = None
            self.get_logger().info(f"simulator steps again at t = {self.sim.t:.6f} s: samples resume")
        return True

    def _retry_due(self) -> bool:
        return self.failed is not None and time.monotonic() >= self._t_retry

    # --- sample ----------------------------------------------------------------------------
    def _measure(self):
        y = self.sim.state
        x_p, x_v = y[XP], y[XV]
        p1, p2 = self.sim.sensor_pressures()  # the valve ports' behind hoses, else the chambers'
        artefacts, lag = self.sensor_chain
        if artefacts is not None:  # the true sensor chain (parameters pressure_sensor_* / position_sensor_*)
            x_p = lag(artefacts.measured_position(x_p))
            p1, p2 = artefacts.measured_pressure(p1, "p1"), artefacts.measured_pressure(p2, "p2")
        if self.value("sensor_noise"):
            r = self.rng.standard_normal(4)
            x_p += TYPICAL_NOISE["x_p"] * r[0]
            p1 += TYPICAL_NOISE["p1"] * r[1]
            p2 += TYPICAL_NOISE["p2"] * r[2]
            x_v += TYPICAL_NOISE["x_v"] * r[3]
        return x_p, p1, p2, x_v

    def _publish_sample(self, sec: int, ns: int, meas, resend: bool = False) -> None:
        """Pressures first, the joint state last: subscribers complete the sample on the joint state."""
        x_p, p1, p2, x_v = meas
        supply = self.params["supply_pressure"] if not resend and self.k % self._supply_every == 0 else None
        self.sensors.publish(sec, ns, x_p, x_v, p1, p2, supply)

    # --- command ---------------------------------------------------------------------------
    def _on_command(self, msg: Float64) -> None:
        now_ns = time.monotonic_ns()
        self.commands += 1
        u = float(msg.data)
        if not math.isfinite(u):
            self.get_logger().warning(f"non-finite valve command {u} refused: 0 V", throttle_duration_sec=1.0)
            u = 0.0
        if self.clock_mode == "lockstep":
            if not self._pending or self._have_cmd:
                return  # not an answer to a sample (nobody waits for it)
            self._have_cmd, self._u_answer = True, u
            self._lockstep_answered()
            return
        with self._lock:
            self.u = u
            self._t_cmd = now_ns * 1e-9
            if not self._answered:
                i = self._pend
                if i < self._lat_ns.size:
                    self._lat_ns[i] = now_ns - self._pub_ns[i]
                self._answered = True

    # --- lockstep ----------------------------------------------------------------------------
    def _on_estimate(self, b) -> None:
        """Raw friction estimate: only its stamp matters here (it answers the pending sample)."""
        if not self.value("lockstep_wait_for_estimate") or not self._pending or self._have_est or len(b) < 12:
            return
        if parse_stamp_raw(b) == self._stamp_key:
            self._have_est = True
            self._lockstep_answered()

    def _lockstep_answered(self) -> None:
        if not self._have_cmd or (self.value("lockstep_wait_for_estimate") and not self._have_est):
            return
        self._pending = False
        u = self._u_answer
        if not self._advance(u):
            return  # no next sample; the 10 Hz tick retries
        self.u = u
        self.k += 1
        self._lockstep_advance_or_pause()

    def _lockstep_retry(self) -> None:
        if self._advance(0.0):
            self.u = 0.0
            self.k += 1

    def _sim_time(self) -> float:
        return self.k * self.dt

    def _publish_clock(self, t: float | None = None) -> None:
        self._clock_t = self._sim_time() if t is None else t
        self.pub_clock.publish(ClockMsg(clock=float_to_stamp(self._clock_t)))

    def _lockstep_advance_or_pause(self, first: bool = False) -> None:
        if self._pending or self.failed is not None:
            return
        run_until = self.value("run_until")
        if 0.0 <= run_until <= self._sim_time() + 1e-9:
            return  # paused
        self._pace()
        stamp = float_to_stamp(self._sim_time())
        if first or self.k % self._clock_every == 0:
            self._publish_clock()
        self._last_meas = self._measure()
        self._stamp_key = (stamp.sec, stamp.nanosec)
        self._have_cmd = self._have_est = False
        self._pending = True
        self._publish_sample(stamp.sec, stamp.nanosec, self._last_meas)
        self._t_published = self._wall()

    def _pace(self) -> None:
        """lockstep_max_speed: hold the next sample until its simulated time is due at that speed (a
        wait of at most a period or so, in the executor thread, which has nothing else to do meanwhile)."""
        speed = self.params_binding.built["pace"]
        if speed <= 0.0:
            return
        now, t = self._wall(), self._sim_time()
        if self._pace_ref is None or now - self._pace_ref[0] - (t - self._pace_ref[1]) / speed > 0.1:
            self._pace_ref = (now, t)  # start, resume after a pause, or fallen behind: count from here
            return
        wait = self._pace_ref[0] + (t - self._pace_ref[1]) / speed - now
        if wait > 0.0:
            self._wall_sleep(wait)

    def _lockstep_tick(self) -> None:
        # 10 Hz wall: late joiners learn the time. While running, the last /clock value again, never
        # a new one: a wall-timed tick at some simulated time would add a timing-dependent sample
        # to everything that samples on /clock (setpoint sine) and make runs differ
        self._publish_clock(None if not self._pending else self._clock_t)
        if self._retry_due():
            self._lockstep_retry()
            self._lockstep_advance_or_pause()
        elif self._pending and self._wall() - self._t_published > self.value("lockstep_resend_timeout"):
            # best-effort sample (or its estimate) lost: same sample again (the state has not moved)
            self._publish_sample(*self._stamp_key, self._last_meas, resend=True)
            self._t_published = self._wall()
            self.resends += 1
            self.get_logger().warning(f"lockstep: sample at t = {self._sim_time():.3f} s re-sent ({self.resends} in all): "
                                      f"no answer within {self.value('lockstep_resend_timeout'):g} s",
                                      throttle_duration_sec=1.0)

    # --- realtime -----------------------------------------------------------------------------
    def _realtime_loop(self) -> None:
        dt_ns = int(round(self.dt * 1e9))
        t_next = time.monotonic_ns()
        # stamps: the node clock (system time, as the bridge's) of the period's start on the grid
        wall_offset = time.time_ns() - t_next
        self._t_start = t_next
        self._t_cmd = t_next * 1e-9  # the watchdog counts from start
        while not self._stop.is_set():
            try:
                if self.failed is None:
                    t_ns = t_next + wall_offset if self._wall_stamps else self.get_clock().now().nanoseconds
                    meas = self._measure()
                    with self._lock:
                        self._answered = False
                        self._pend = self.k
                        if self.k < self._pub_ns.size:
                            self._pub_ns[self.k] = time.monotonic_ns()
                    self._publish_sample(t_ns // 1_000_000_000, t_ns % 1_000_000_000, meas)
            except Exception:  # noqa: BLE001 - context shut down by a signal
                if not self.context.ok():
                    break
                raise
            t_next += dt_ns
            now = time.monotonic_ns()
            late = 0
            if now > t_next + dt_ns:  # more than one period late: those periods publish nothing
                late = (now - t_next) // dt_ns
                self.missed += int(late)
                t_next += late * dt_ns
            else:
                # sleep, never spin: a busy-wait here holds the GIL that the command callback (executor
                # thread) needs, and burns one of the two cores; the overshoot of the sleep (tens of us)
                # shifts the sample, not the schedule (t_next is absolute)
                rem = t_next - now
                if rem > 0:
                    time.sleep(rem * 1e-9)
            with self._lock:
                u = self._watchdog(time.monotonic())
                self.k += 1 + int(late)
            if self.failed is None:
                self._advance(u, 1 + int(late))  # the plant moves through missed periods too
            elif self._retry_due():
                self._advance(0.0)
        self._t_end = time.monotonic_ns()

    def _watchdog(self, now: float) -> float:
        """The command to hold for the next period at monotonic time ``now`` (s): the newest one, or
        0 V when none came within ``watchdog_timeout`` (logged once per episode). Caller holds the lock."""
        if now - self._t_cmd > self.value("watchdog_timeout"):
            if not self._watchdog_tripped:
                self.get_logger().warning(f"watchdog: no valve command for {self.value('watchdog_timeout'):g} s: "
                                          "valve to 0 V")
                self._watchdog_tripped = True
            return 0.0
        if self._watchdog_tripped:
            self.get_logger().info("watchdog: valve commands resumed")
            self._watchdog_tripped = False
        return self.u

    def statistics(self) -> dict:
        """Run statistics: samples published, ``duration_s`` [s], ``missed_cycles``, ``rate_hz`` [Hz],
        ``latency_ns`` and ``pub_ns`` arrays [ns], ``period_s`` [s], ``commands`` received.
        """
        n = min(self.k, self._pub_ns.size)
        lat = self._lat_ns[:n]
        pub = self._pub_ns[:n]
        dur = ((self._t_end or time.monotonic_ns()) - (self._t_start or time.monotonic_ns())) * 1e-9
        return {"samples": int(np.count_nonzero(pub)), "duration_s": dur, "missed_cycles": int(self.missed),
                "rate_hz": np.count_nonzero(pub) / dur if dur > 0 else 0.0, "latency_ns": lat, "period_s": self.dt,
                "commands": int(self.commands), "pub_ns": pub}

    def destroy_node(self):
        """Stop the sampling thread, valve to 0 V, write the latency log (realtime, if asked)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        with self._lock:
            self.u = 0.0
        log = self.params_binding.values.get("latency_log") if hasattr(self, "params_binding") else ""
        if log and self.clock_mode == "realtime":
            try:
                st = self.statistics()
                np.savez(log, **{k: np.asarray(v) for k, v in st.items()})
            except Exception as exc:  # noqa: BLE001
                self.get_logger().error(f"cannot write {log}: {exc}")
        return super().destroy_node()


def main(args=None):
    """Entry point of the ``plant_sim`` node; returns the exit code (2: cannot start)."""
    apply_realtime_from_env()
    return run_node(PlantSim, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())
