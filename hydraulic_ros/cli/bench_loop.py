"""``hydraulic-bench loop``: the real-time graph at 1 kHz (plant_sim realtime, friction_estimator,
smc_controller, each in its own process, namespace /hydraulic) for ``duration_s``.

Measured in plant_sim (``latency_log``): for every sample, the wall time from
publishing it to the first valve command arriving after it (the command
answering it: the controller computes once per complete sample); the rate of
samples and of answered samples; periods the sampling thread missed. CPU per
node from /proc/PID/stat (utime + stime) over the measurement window.

The plant and the controller run with SCHED_FIFO priority ``rt_priority``
(default 50, from ``$HYDRAULIC_ROS_RT_PRIORITY`` if set; 0 = normal), as a
real-time loop on a rig would; the friction estimator runs 10 below, since the
controller runs its own estimator and does not wait for it (it is off the
sensor-to-command path). The JSON reports the priorities and the policy the
processes got, plus the load average (other work on the 2-core machine
dominates runs without priority). ``load`` (``--load N``) starts N busy
processes (``python3 -c 'while 1: pass'``) beside the graph for the run; the
result then also has the controller's own overrun counts (late, skipped, stale
cycles, from its diagnostics). Measured figures: ``docs/results/graph.md``.

:func:`run_rig_step` (``hydraulic-bench rig-step --load N``): the rig graph
(device emulator + hardware_bridge + smc_controller, real time, authenticated
link) with N busy processes, a 20 mm step: did it settle within 0.5 mm, stop
safely, or oscillate at the valve's limits.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager

import numpy as np

from ..nodes.realtime import RT_PRIORITY_ENV

TICKS = os.sysconf("SC_CLK_TCK")
RT_ENV = RT_PRIORITY_ENV  # read by the nodes' main() before rclpy.init
DEFAULT_RT_PRIORITY = 50


def _cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS  # utime, stime (fields 14, 15)


def _policy(pid: int) -> str:
    try:
        pol = os.sched_getscheduler(pid)
    except OSError:
        return "?"
    return {os.SCHED_FIFO: "fifo", os.SCHED_RR: "rr"}.get(pol, "other")


def _warm_numba_cache() -> None:
    """Compile (or load) the plant, estimator and law once here, so that the nodes load them from
    the on-disk cache instead of compiling for seconds inside the measurement's warm-up."""
    from ..control.runtime import ControllerCore, FrictionEstimatorCore
    from ..model.parameters import load_parameters
    from ..sim.integrator import PlantSimulator
    from ..sim.thesis_runs import STEP_GAINS_1KHZ

    params = load_parameters()
    sim = PlantSimulator(params, position=0.05, n_sub=2)
    sim.step(0.0, 1e-3)
    est = FrictionEstimatorCore(params).update(0.05, 1e5, 1e5)
    ControllerCore(params, STEP_GAINS_1KHZ).compute(0.05, 1e5, 1e5, est, (0.06, 0.0, 0.0, 0.0))


def estimator_priority(rt_priority: int) -> int:
    """The friction estimator is off the sensor-to-command path (the controller runs its own): below the
    plant and the controller, so its callbacks never hold a core they need.

    Parameters
    ----------
    rt_priority : int
        The plant's and controller's SCHED_FIFO priority (0: none).

    Returns
    -------
    int
        The estimator's priority (0: none).
    """
    return rt_priority if rt_priority <= 0 else max(1, rt_priority - 10)


@contextmanager
def busy_processes(n: int):
    """``n`` CPU-bound processes (``python3 -c 'while 1: pass'``, normal scheduling) for the block; each
    stopped by its own handle at the end.

    Parameters
    ----------
    n : int
        Number of processes.
    """
    procs = [subprocess.Popen([sys.executable, "-c", "while 1: pass"], start_new_session=True) for _ in range(int(n))]
    try:
        yield procs
    finally:
        for p in procs:
            p.kill()
            p.wait()


class DiagnosticsTap:
    """A private rclpy context with one subscription to ``controller_diagnostics`` (the last message's
    fields by name) and, optionally, to ``joint_states`` and ``valve_command`` (time series), for the
    benchmarks' own look at the graph."""

    def __init__(self, namespace: str = "/hydraulic", series: bool = False):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64, Float64MultiArray

        from .. import topics
        from ..nodes.cdr import parse_float64_multiarray_raw, parse_joint_state_raw
        from ..nodes.qos import SENSOR_QOS

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("bench_tap", namespace=namespace, context=self.context)
        self.ex = SingleThreadedExecutor(context=self.context)
        self.ex.add_node(self.node)
        self.last: dict = {}
        self.x: list = []  # (monotonic s, x_p m)
        self.u: list = []  # (monotonic s, u V)

        def on_diag(b):
            self.last = dict(zip(topics.DIAGNOSTICS_FIELDS, parse_float64_multiarray_raw(b)[1]))

        self.node.create_subscription(Float64MultiArray, topics.CONTROLLER_DIAGNOSTICS, on_diag, SENSOR_QOS, raw=True)
        if series:
            self.node.create_subscription(JointState, topics.JOINT_STATES,
                                          lambda b: self.x.append((time.monotonic(), parse_joint_state_raw(b)[3][0])),
                                          SENSOR_QOS, raw=True)
            self.node.create_subscription(Float64, topics.VALVE_COMMAND,
                                          lambda m: self.u.append((time.monotonic(), m.data)), 10)

    def spin(self, seconds: float) -> None:
        """Spin the tap's executor for ``seconds`` [s] of wall time."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.01)

    def overruns(self) -> dict:
        """The controller's overrun counters from its last diagnostics message (-1: not received)."""
        return {k: int(self.last.get(k, -1)) for k in ("late_cycles", "skipped_cycles", "stale_cycles")}

    def close(self) -> None:
        """Shut down the tap's executor, node and context."""
        self.ex.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def run_loop_benchmark(duration_s: float = 20.0, rate_hz: float = 1000.0, warmup_s: float = 2.0,
                       rt_priority: int | None = None, cpu_latency_us: int = 0, load: int = 0) -> dict:
    """The real-time loop's rate, latency and overruns (module docstring).

    Parameters
    ----------
    duration_s, warmup_s : float
        Measured window and the warm-up before it, s.
    rate_hz : float
        Sample rate of plant_sim and the controller, Hz.
    rt_priority : int, optional
        SCHED_FIFO priority of the plant and controller processes (default: $HYDRAULIC_ROS_RT_PRIORITY,
        else 50; 0 = normal scheduling; the estimator: :func:`estimator_priority`).
    cpu_latency_us : int
        PM QoS wake-up latency held by this process during the run, us (``-1``: none).
    load : int
        Busy processes beside the graph for the run (:func:`busy_processes`).

    Returns
    -------
    dict
        ``rate_ratio``, ``latency_p50/p99/max_period_fraction`` (periods), ``missed_cycles``,
        ``overruns`` (the controller's late / skipped / stale cycle counts), CPU per node (%), the
        scheduling the processes got, the load average, ``busy_processes``.
    """
    from ..nodes.realtime import CpuWakeupLatency

    from .bench_echo import measure_round_trip

    _warm_numba_cache()
    request = CpuWakeupLatency(max(0, cpu_latency_us))
    latency_held = cpu_latency_us >= 0 and request.__enter__()
    if rt_priority is None:
        rt_priority = int(os.environ.get(RT_ENV, DEFAULT_RT_PRIORITY) or 0)
    try:
        with busy_processes(load):
            # the machine's own two-hop DDS round trip right now (bench_echo): the floor under the loop's latency
            baseline = measure_round_trip(rt_priority=rt_priority)
            res = _run(duration_s, rate_hz, warmup_s, int(rt_priority), int(cpu_latency_us) if latency_held else None)
    finally:
        request.release()
    res["busy_processes"] = int(load)
    res["baseline_round_trip_p50_period_fraction"] = baseline["p50_ms"] * 1e-3 * rate_hz
    res["baseline_round_trip_p99_period_fraction"] = baseline["p99_ms"] * 1e-3 * rate_hz
    return res


def _run(duration_s, rate_hz, warmup_s, rt_priority, latency_us) -> dict:
    from .processes import start_module, stop_all

    log_dir = tempfile.mkdtemp(prefix="hydraulic_bench_loop_")
    lat_path = os.path.join(log_dir, "latency.npz")
    procs = []
    loop_env = {RT_ENV: str(rt_priority)}
    try:
        plant = start_module("hydraulic_ros.nodes.plant_sim", params={"sample_rate": float(rate_hz), "latency_log": lat_path},
                             log_dir=log_dir, env=loop_env)
        procs.append(plant)
        procs.append(start_module("hydraulic_ros.nodes.friction_estimator", params={"sample_rate": float(rate_hz)},
                                  log_dir=log_dir, env={RT_ENV: str(estimator_priority(rt_priority))}))
        procs.append(start_module("hydraulic_ros.nodes.smc_controller", params={"control_rate": float(rate_hz)},
                                  log_dir=log_dir, env=loop_env))
        sp = start_module("hydraulic_ros.nodes.setpoint", args=["sine", "--amplitude", "0.02", "--omega", "0.5", "--phase",
                                                                 "0.785", "--offset", "0.06",
                                                                 "--duration", str(duration_s + warmup_s + 30)],
                          log_dir=log_dir, name="setpoint")
        procs.append(sp)
        tap = DiagnosticsTap()
        try:
            # the graph is up when the controller answers (plant log shows no watchdog after start) - just wait
            tap.spin(warmup_s + 3.0)
            names = ("plant_sim", "friction_estimator", "smc_controller")
            policies = {n: _policy(p.pid) for n, p in zip(names, procs)}
            cpu0 = {n: _cpu_seconds(p.pid) for n, p in zip(names, procs)}
            over0 = tap.overruns()
            t0 = time.monotonic()
            ns0 = time.monotonic_ns()
            tap.spin(duration_s)
            wall = time.monotonic() - t0
            cpu1 = {n: _cpu_seconds(p.pid) for n, p in zip(names, procs)}
            ns1 = time.monotonic_ns()
            over1 = tap.overruns()
        finally:
            tap.close()
        plant.stop()  # writes the latency log
    finally:
        stop_all(procs)
    st = np.load(lat_path)
    pub, lat = st["pub_ns"], st["latency_ns"]
    m = (pub >= ns0) & (pub < ns1)
    period = 1.0 / rate_hz
    lw, ans = lat[m], lat[m] >= 0
    answered = lw[ans] * 1e-9
    n_samples = int(m.sum())
    # missed periods inside the window: expected samples minus published ones
    expected = (ns1 - ns0) * 1e-9 * rate_hz
    missed = int(max(0, round(expected - n_samples))) + int((~ans).sum())
    return {
        "requested_rate_hz": rate_hz,
        "sample_rate_hz": n_samples / ((ns1 - ns0) * 1e-9),
        "command_rate_hz": int(ans.sum()) / ((ns1 - ns0) * 1e-9),
        "rate_ratio": int(ans.sum()) / expected,
        "latency_p50_period_fraction": float(np.percentile(answered, 50) / period) if answered.size else float("nan"),
        "latency_p99_period_fraction": float(np.percentile(answered, 99) / period) if answered.size else float("nan"),
        "latency_max_period_fraction": float(answered.max() / period) if answered.size else float("nan"),
        "missed_cycles": missed,
        "unanswered_samples": int((~ans).sum()),
        "overruns": {k: over1[k] - over0[k] for k in over1},  # the controller's counts over the window
        "plant_missed_periods_total": int(st["missed_cycles"]),
        "cpu_percent": {n: 100.0 * (cpu1[n] - cpu0[n]) / wall for n in cpu0},
        "duration_s": wall,
        "rt_priority": int(rt_priority),
        "scheduling": policies,
        "cpu_wakeup_latency_us": latency_us,
        "load_average_1min": os.getloadavg()[0],
    }


def run_rig_step(load: int = 2, duration_s: float = 8.0, start: float = 0.05, step: float = 0.02,
                 rt_priority: int = 0, log_dir: str | None = None) -> dict:
    """The rig graph (emulator + hardware_bridge + smc_controller, real time, authenticated link) with
    ``load`` busy processes beside it: a ``step`` (m) from ``start`` held ``duration_s`` s.

    Returns
    -------
    dict
        ``outcome``: ``settled`` (within 0.5 mm of the target over the last second), ``stopped`` (the
        valve held at 0 V over the last second, the piston still), or ``oscillating``; the final
        error (m), the seconds the command spent at the valve's limits (|u| >= 9.9 V) after the first
        second, the controller's late / skipped / stale cycles, the bridge's watchdog trips and the
        1-min load average before the run.
    """
    from .processes import start_module, stop_all
    from .launch import package_config

    load_before = os.getloadavg()[0]
    _warm_numba_cache()
    log_dir = log_dir or tempfile.mkdtemp(prefix="hydraulic_rig_step_")
    from ..drivers.auth import generate_key_file

    key = generate_key_file(os.path.join(log_dir, "daq.key"))  # the run's own key (mode 0600)
    env = {RT_ENV: str(rt_priority)}
    dev, loc = _free_ports(2)
    procs = []
    target = start + step
    try:
        with busy_processes(load):
            procs.append(start_module("hydraulic_ros.drivers.emulator", args=["--port", str(dev), "--bridge-port", str(loc),
                                      "--position", repr(start), "--key-file", key],
                                      log_dir=log_dir, env=env, name="device_emulator"))
            procs.append(start_module("hydraulic_ros.nodes.hardware_bridge", params={"device_port": dev, "local_port": loc,
                                      "initial_state": "active", "auth_key_file": key}, params_files=[package_config("hardware_bridge.yaml")],
                                      log_dir=log_dir, env=env))
            procs.append(start_module("hydraulic_ros.nodes.smc_controller", params_files=[
                package_config("hydraulic_ros.yaml"), package_config("smc_controller.yaml")], log_dir=log_dir, env=env))
            tap = DiagnosticsTap(series=True)
            try:
                tap.spin(6.0)  # up, holding the start position
                sp = start_module("hydraulic_ros.nodes.setpoint", args=["step", "--target", repr(target)], log_dir=log_dir,
                                  name="setpoint")
                procs.append(sp)
                while sp.proc.poll() is None:
                    tap.spin(0.1)
                t_step = time.monotonic()
                tap.spin(duration_s)
                over = tap.overruns()
                x = [(t - t_step, v) for t, v in tap.x if t >= t_step]
                u = [(t - t_step, v) for t, v in tap.u if t >= t_step]
            finally:
                tap.close()
    finally:
        stop_all(list(reversed(procs)))
    last_x = [v for t, v in x if t >= duration_s - 1.0]
    last_u = [v for t, v in u if t >= duration_s - 1.0]
    err = float(np.mean(np.abs(np.asarray(last_x) - target))) if last_x else float("nan")
    at_limits = sum(1 for t, v in u if t >= 1.0 and abs(v) >= 9.9) * 1e-3  # commands at 1 kHz
    if last_x and max(abs(v - target) for v in last_x) <= 5e-4:
        outcome = "settled"
    elif last_u and max(abs(v) for v in last_u) == 0.0 and last_x and max(last_x) - min(last_x) < 1e-4:
        outcome = "stopped"
    else:
        outcome = "oscillating" if at_limits > 0.5 else "unsettled"
    np.savetxt(os.path.join(log_dir, "x_p.csv"), np.asarray(x).reshape(-1, 2), delimiter=",", header="t_s,x_p_m", comments="")
    np.savetxt(os.path.join(log_dir, "u.csv"), np.asarray(u).reshape(-1, 2), delimiter=",", header="t_s,u_V", comments="")
    bridge_log = next((p.output() for p in procs if p.name == "hardware_bridge"), "")
    return {"outcome": outcome, "final_error_m": err, "seconds_at_valve_limits": at_limits,
            "controller_overruns": over, "bridge_watchdog_trips": bridge_log.count("watchdog: no valve command"),
            "samples_seen": len(x), "busy_processes": int(load), "rt_priority": int(rt_priority),
            "load_average_1min_before": load_before, "log_dir": log_dir}


def _free_ports(n: int) -> list[int]:
    import socket

    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def run_lockstep_benchmark(sim_seconds: float = 8.0, cpu_latency_us: int = 0) -> dict:
    """Steady-state speed of the lockstep graph (plant_sim lockstep, friction_estimator, smc_controller,
    the recorder of graph_demo.LockstepGraph): a 20 mm step, 0.5 s of start-up, then ``sim_seconds``
    timed. ``cpu_latency_us`` >= 0: the driver holds the wake-up latency request (its default).

    Parameters
    ----------
    sim_seconds : float, optional
        Simulated time measured [s].
    cpu_latency_us : int, optional
        Wake-up latency requested [us] (< 0: none).

    Returns
    -------
    dict
        Simulated and wall times [s], real-time factor [1], samples recorded, latency request [us],
        load average.
    """
    _warm_numba_cache()
    from .graph_demo import LockstepGraph

    with LockstepGraph(low_latency=cpu_latency_us >= 0) as g:
        g.setpoint(["step", "--target", "0.07"])  # exits once the controller acknowledged it
        g.run_to(0.5)
        t0 = time.monotonic()
        g.run_to(0.5 + sim_seconds)
        wall = time.monotonic() - t0
        held = g.low_latency
        samples = len(g.x_p)
    return {"sim_time_s": sim_seconds, "wall_time_s": wall, "lockstep_real_time_factor": sim_seconds / wall,
            "samples_recorded": samples, "cpu_wakeup_latency_us": 0 if held else None,
            "load_average_1min": os.getloadavg()[0]}


if __name__ == "__main__":
    import json
    import sys

    print(json.dumps(run_loop_benchmark(float(sys.argv[1]) if len(sys.argv) > 1 else 20.0), indent=2))


def run_controller_cycle_benchmark(samples: int = 10000, repeats: int = 5) -> dict:
    """The controller's own work per sample, without DDS: ``samples`` serialized sensor samples (both
    pressures, then the joint state, as plant_sim publishes them) fed straight to a
    :class:`~hydraulic_ros.nodes.smc_controller.SmcController`'s raw-message callbacks in this process;
    each completes a cycle (parse, assemble, correct, estimate, the law, the command and the diagnostics
    serialized and published to no subscriber). Stamps lie ahead of the clock, so no cycle is late.

    Parameters
    ----------
    samples : int, optional
        Samples per repeat.
    repeats : int, optional
        Repeats (the median is reported).

    Returns
    -------
    dict
        ``cycle_us`` (median over the repeats, [us]), ``cycle_period_fraction`` (of the 1 kHz period),
        every repeat's figure, ``cycles`` run.
    """
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from rclpy.serialization import serialize_message

    from ..nodes.messages import make_joint_state, make_pressure
    from ..nodes.smc_controller import SmcController

    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=["--ros-args", "--log-level", "warn"])
    try:
        node = SmcController(context=ctx)
        t0 = time.time() + 3600.0
        total = samples * (repeats + 1)
        msgs = [(serialize_message(make_pressure(t0 + i * node.period, 2.0e6, "chamber_1")),
                 serialize_message(make_pressure(t0 + i * node.period, 1.5e6, "chamber_2")),
                 serialize_message(make_joint_state(t0 + i * node.period, 0.05 + 1e-4 * (i % 7), 0.1)))
                for i in range(total)]
        walls = []
        for r in range(repeats + 1):  # the first repeat warms up
            t = time.perf_counter()
            for p1, p2, js in msgs[r * samples:(r + 1) * samples]:
                node._on_p1(p1)
                node._on_p2(p2)
                node._on_js(js)
            walls.append((time.perf_counter() - t) / samples)
        cycles = node.cycles
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    us = [w * 1e6 for w in walls[1:]]
    med = float(np.median(us))
    return {"cycle_us": round(med, 2), "cycle_period_fraction": round(med * 1e-3, 4),
            "repeats_us": [round(u, 2) for u in us], "cycles": cycles, "late_cycles": node.late_cycles}
