"""plant_sim: the core simulator behind the hardware_bridge's topics, QoS and units.

Publishes per sample, all with one header stamp: ``/hydraulic/joint_states``
(piston x_p m, spool x_v V), ``/hydraulic/chamber_1/pressure``,
``/hydraulic/chamber_2/pressure`` (and ``/hydraulic/supply/pressure`` when
``publish_supply``); takes ``/hydraulic/valve_command`` (Float64, V).
Optional white sensor noise (``sensor_noise``: the typical levels of
plant-model.md, ``noise_seed``).

Clock modes (parameter ``clock_mode``):

``realtime``
    A sampling thread at ``sample_rate`` (wall clock, stamps from the node
    clock like the bridge): publish sample k, sleep to the next period, apply
    the newest command (held), advance the plant one dt. Watchdog: no command
    within ``watchdog_timeout`` -> 0 V, logged once per episode. Late periods
    (more than one period behind) are counted as missed cycles. For the loop
    benchmark it records, per sample, the wall time from publishing the sample
    to the first command that arrives after it (``latency_log``: a ``.npz``
    written on shutdown, with the missed cycles and the achieved rate).

``lockstep``
    Simulated time, published on ``/clock`` (rosgraph_msgs/Clock); the other
    nodes run with ``use_sim_time:=true``. Ordering of one cycle k:

    1. plant_sim publishes ``/clock`` = t_k = k dt (every ``clock_period``),
       then the sample with stamp t_k, and waits ("pending");
    2. in parallel: friction_estimator, having all three messages of stamp
       t_k, updates its state once and publishes the estimate with stamp t_k;
       smc_controller computes the law once for t_k (with ``estimate_sync``
       catchup, its lockstep default: the newest estimate it holds, advanced
       to t_k with the estimator's own step) and publishes one command
       (reliable);
    3. the first command that plant_sim receives while pending answers sample
       k (the command topic is reliable and in order, and the controller
       answers every stamp exactly once, so counting is the sequence match);
       with ``lockstep_wait_for_estimate`` (default) plant_sim also waits for
       the estimate of stamp t_k, so the estimator has used every sample before
       the next one exists (its keep-last-1 subscriptions never drop one);
    4. plant_sim advances one dt with the command held and goes to 1.

    Two DDS hops per cycle instead of three (plant -> estimator -> controller
    -> plant in series, before); the catch-up reproduces the estimator's
    numbers bit for bit (test_control_smc), so the run stays the in-process
    one. Measured: README, Performance.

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
    wall-timed tick). No watchdog in
    lockstep: simulated time stands still while nobody answers.

    plant_sim --ros-args -p clock_mode:=lockstep
    smc_controller --ros-args -p use_sim_time:=true

Messages per cycle: chamber_1, chamber_2, then joint_states (subscribers
complete a sample on it); the supply pressure only every
``sample_rate / supply_rate`` samples (``supply_rate``, default 10 Hz: it is
constant in the model); lockstep ``/clock`` every ``clock_period`` (default
10 ms simulated, every sample would cost a callback in each ``use_sim_time``
node; the setpoint trajectory makes the 10 ms sampling of ``setpoint sine``
exact enough, see smc_controller).

Performance changes (loop benchmark, ``hydraulic-bench loop``; 2-core machine,
load average 3-11 from other sessions during the measurements, so single runs
vary a lot): the realtime thread no longer busy-waits the last 150 us of each
period (that spin held the GIL the command callback needs and burnt a core),
it only sleeps to the absolute deadline; messages are filled in place instead
of being rebuilt; supply decimated; ``freeze_gc()`` after construction (full
GC passes over rclpy/numba objects paused the process for ms);
``$HYDRAULIC_ROS_RT_PRIORITY`` (SCHED_FIFO, set in ``main()`` before
rclpy.init so the DDS threads inherit it). CPU at 1 kHz: 41 % -> 29 % (same
load, A/B); see bench_loop for the loop numbers.
"""
from __future__ import annotations

import math
import threading
import time

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from rclpy.node import Node

from .. import topics
from ..model.plant import P1, P2, XP, XV
from ..sim.closed_loop import TYPICAL_NOISE
from ..sim.integrator import PlantSimulator
from .common import (COMMAND_QOS, SENSOR_QOS_LATEST, NodeStartupError, apply_realtime_from_env, declare_parameter,
                     SensorSamplePublisher, float_to_stamp, freeze_gc, parse_stamp_raw, run_node)
from .parameters import accepted, declare_plant_parameters, refused, validate_plant_change

# what rclpy's TimeSource subscribes with. (Reliable /clock was tried: a lost sample held every later
# one back until the writer's heartbeat repaired it, stalling `setpoint sine` for ~250 ms.)
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
CLOCK_MODES = ("realtime", "lockstep")


class PlantSim(Node):
    PROGRAM = "plant_sim"

    def __init__(self, **node_kwargs):
        super().__init__("plant_sim", **node_kwargs)
        dp = lambda *a, **k: declare_parameter(self, *a, **k)  # noqa: E731
        self.params = declare_plant_parameters(self)
        self.clock_mode = dp("clock_mode", "realtime", "realtime (wall-clock timer) or lockstep (publishes /clock, "
                             "advances when the controller answered)", read_only=True)
        if self.clock_mode not in CLOCK_MODES:
            raise NodeStartupError(f"parameter clock_mode: '{self.clock_mode}' unknown; allowed: realtime, lockstep")
        rate = dp("sample_rate", 1000.0, "sensor sample rate = plant step 1/dt", low=1.0, high=20000.0, unit="Hz", read_only=True)
        self.dt = 1.0 / rate
        x0 = dp("initial_position", 0.05, "piston position at start (rest state)", low=0.0, high=10.0, unit="m", read_only=True)
        if x0 > self.params["stroke"]:
            raise NodeStartupError(f"parameter initial_position: {x0:g} m outside the stroke 0..{self.params['stroke']:g} m")
        n_sub = dp("n_sub", 2, "integrator substeps per sample", low=1, high=1000, read_only=True)
        self.noise = dp("sensor_noise", False, "add white sensor noise (plant-model.md typical levels)")
        seed = dp("noise_seed", -1, "noise seed (-1: random)", low=-1, high=2**31 - 1, read_only=True)
        self.watchdog_timeout = dp("watchdog_timeout", 0.05, "realtime: 0 V when no valve command within this time",
                                   low=1e-3, high=10.0, unit="s")
        self.publish_supply = dp("publish_supply", True, "publish /hydraulic/supply/pressure", read_only=True)
        supply_rate = dp("supply_rate", 10.0, "rate of /hydraulic/supply/pressure (the supply is constant in the model; "
                         "a sample-rate stream would cost a message per cycle)", low=0.1, high=20000.0, unit="Hz", read_only=True)
        self._supply_every = max(1, int(round(rate / supply_rate)))
        self.run_until = dp("run_until", -1.0, "lockstep: pause at this simulated time (< 0: run forever)", low=-1.0, high=1e9, unit="s")
        clock_period = dp("clock_period", 0.01, "lockstep: publish /clock every this much simulated time (and at 10 Hz "
                          "wall time while waiting); each /clock costs a callback in every use_sim_time node",
                          low=0.0, high=10.0, unit="s", read_only=True)
        self._clock_every = max(1, int(round(clock_period * rate)))
        self.resend_timeout = dp("lockstep_resend_timeout", 0.5, "lockstep: re-publish an unanswered sample after this wall time",
                                 low=0.01, high=60.0, unit="s")
        self.wait_for_estimate = dp("lockstep_wait_for_estimate", True, "lockstep: advance only once the friction estimate "
                                    "of the sample has arrived as well as the command (every node has used every sample; "
                                    "the controller then catches the estimate up instead of waiting for it)", read_only=True)
        self.latency_log = dp("latency_log", "", "realtime: write per-sample latency statistics (.npz) here on shutdown",
                              read_only=True)
        self.sim = PlantSimulator(self.params, position=x0, n_sub=n_sub)
        self.rng = np.random.default_rng(None if seed < 0 else seed)

        self.sensors = SensorSamplePublisher(self, self.publish_supply)
        self.create_subscription(Float64, topics.VALVE_COMMAND, self._on_command, COMMAND_QOS)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)

        self._wall_stamps = not self.get_parameter("use_sim_time").value
        self.commands = 0

        self._lock = threading.Lock()
        self.u = 0.0
        self._t_cmd = -math.inf  # monotonic time of the last command
        self._watchdog_tripped = False
        self.k = 0
        self._stop = threading.Event()
        self._thread = None
        # realtime statistics
        n = int(3600 * rate)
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

        wall = Clock(clock_type=ClockType.STEADY_TIME)
        if self.clock_mode == "lockstep":
            self.pub_clock = self.create_publisher(ClockMsg, topics.CLOCK, CLOCK_QOS)
            if self.wait_for_estimate:
                self.create_subscription(JointState, topics.FRICTION_ESTIMATE, self._on_estimate, SENSOR_QOS_LATEST, raw=True)
            self.create_timer(0.1, self._lockstep_tick, clock=wall)
            self._lockstep_advance_or_pause(first=True)
        else:
            self._thread = threading.Thread(target=self._realtime_loop, name="plant_sim_rt", daemon=True)
            self._thread.start()
        self.get_logger().info(f"plant_sim {self.clock_mode} at {rate:g} Hz, x_p(0) = {x0:g} m, "
                               f"watchdog {self.watchdog_timeout:g} s, noise {'on' if self.noise else 'off'}")
        freeze_gc()

    # --- parameters ---------------------------------------------------------------------
    def _validate(self, params):
        new, reason = validate_plant_change(self.params, params)
        if new is None:
            return refused(reason)
        return accepted()

    def _apply(self, params):
        new, _ = validate_plant_change(self.params, params)
        with self._lock:
            for p in params:
                if p.name == "sensor_noise":
                    self.noise = bool(p.value)
                elif p.name == "watchdog_timeout":
                    self.watchdog_timeout = float(p.value)
                elif p.name == "lockstep_resend_timeout":
                    self.resend_timeout = float(p.value)
                elif p.name == "run_until":
                    self.run_until = float(p.value)
            if new is not None and new is not self.params:
                self.params = new
                self.sim.params, self.sim.P = new, new.to_array()
                self.get_logger().info("plant parameters updated")
        if self.clock_mode == "lockstep" and any(p.name == "run_until" for p in params):
            self._lockstep_advance_or_pause()

    # --- sample ----------------------------------------------------------------------------
    def _measure(self):
        y = self.sim.state
        x_p, p1, p2, x_v = y[XP], y[P1], y[P2], y[XV]
        if self.noise:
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
            self.get_logger().warning(f"non-finite valve command {u} refused: 0 V")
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
        if not self._pending or self._have_est or len(b) < 12:
            return
        if parse_stamp_raw(b) == self._stamp_key:
            self._have_est = True
            self._lockstep_answered()

    def _lockstep_answered(self) -> None:
        if not self._have_cmd or (self.wait_for_estimate and not self._have_est):
            return
        self._pending = False
        u = self._u_answer
        self.sim.step(u, self.dt)
        self.u = u
        self.k += 1
        self._lockstep_advance_or_pause()

    def _sim_time(self) -> float:
        return self.k * self.dt

    def _publish_clock(self, t: float | None = None) -> None:
        self._clock_t = self._sim_time() if t is None else t
        self.pub_clock.publish(ClockMsg(clock=float_to_stamp(self._clock_t)))

    def _lockstep_advance_or_pause(self, first: bool = False) -> None:
        if self._pending:
            return
        if 0.0 <= self.run_until <= self._sim_time() + 1e-9:
            return  # paused
        stamp = float_to_stamp(self._sim_time())
        if first or self.k % self._clock_every == 0:
            self._publish_clock()
        self._last_meas = self._measure()
        self._stamp_key = (stamp.sec, stamp.nanosec)
        self._have_cmd = self._have_est = False
        self._pending = True
        self._publish_sample(stamp.sec, stamp.nanosec, self._last_meas)
        self._t_published = time.monotonic()

    def _lockstep_tick(self) -> None:
        # 10 Hz wall: late joiners learn the time. While running, the last /clock value again, never
        # a new one: a wall-timed tick at some simulated time would add a timing-dependent sample
        # to everything that samples on /clock (setpoint sine) and make runs differ
        self._publish_clock(None if not self._pending else self._clock_t)
        if self._pending and time.monotonic() - self._t_published > self.resend_timeout:
            # best-effort sample (or its estimate) lost: same sample again (the state has not moved)
            self._publish_sample(*self._stamp_key, self._last_meas, resend=True)
            self._t_published = time.monotonic()

    # --- realtime -----------------------------------------------------------------------------
    def _realtime_loop(self) -> None:
        dt_ns = int(round(self.dt * 1e9))
        t_next = time.monotonic_ns()
        self._t_start = t_next
        self._t_cmd = t_next * 1e-9  # the watchdog counts from start
        while not self._stop.is_set():
            try:
                # stamp: the node clock (system time, as the bridge's); time_ns() is that clock without
                # the rclpy Time objects (~5 us per sample)
                t_ns = time.time_ns() if self._wall_stamps else self.get_clock().now().nanoseconds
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
            if now > t_next + dt_ns:  # more than one period late: skip the lost periods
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
                now_s = time.monotonic()
                if now_s - self._t_cmd > self.watchdog_timeout:
                    if not self._watchdog_tripped:
                        self.get_logger().warning(f"watchdog: no valve command for {self.watchdog_timeout:g} s: valve to 0 V")
                        self._watchdog_tripped = True
                    u = 0.0
                else:
                    if self._watchdog_tripped:
                        self.get_logger().info("watchdog: valve commands resumed")
                        self._watchdog_tripped = False
                    u = self.u
                self.k += 1
            self.sim.step(u, self.dt)
        self._t_end = time.monotonic_ns()

    def statistics(self) -> dict:
        n = min(self.k, self._pub_ns.size)
        lat = self._lat_ns[:n]
        dur = ((self._t_end or time.monotonic_ns()) - (self._t_start or time.monotonic_ns())) * 1e-9
        return {"samples": int(self.k), "duration_s": dur, "missed_cycles": int(self.missed),
                "rate_hz": self.k / dur if dur > 0 else 0.0, "latency_ns": lat, "period_s": self.dt,
                "commands": int(self.commands),
                "pub_ns": self._pub_ns[:n]}

    def destroy_node(self):
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        if self.latency_log and self.clock_mode == "realtime":
            try:
                st = self.statistics()
                np.savez(self.latency_log, **{k: np.asarray(v) for k, v in st.items()})
            except Exception as exc:  # noqa: BLE001
                self.get_logger().error(f"cannot write {self.latency_log}: {exc}")
        return super().destroy_node()


def main(args=None):
    apply_realtime_from_env()
    return run_node(PlantSim, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())
