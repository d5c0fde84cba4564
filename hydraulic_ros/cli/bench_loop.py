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
dominates runs without priority). Measured figures: README, Benchmarks.
"""
from __future__ import annotations

import os
import tempfile
import time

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
    plant and the controller, so its callbacks never hold a core they need."""
    return rt_priority if rt_priority <= 0 else max(1, rt_priority - 10)


def run_loop_benchmark(duration_s: float = 20.0, rate_hz: float = 1000.0, warmup_s: float = 2.0,
                       rt_priority: int | None = None, cpu_latency_us: int = 0) -> dict:
    """``rt_priority``: SCHED_FIFO priority of the plant and controller processes (default:
    $HYDRAULIC_ROS_RT_PRIORITY, else 50; 0 = normal scheduling; the estimator: :func:`estimator_priority`).
    ``cpu_latency_us``: PM QoS wake-up latency held by this process during the run (``-1``: none).
    Both are reported in the JSON with what the processes actually got."""
    from ..nodes.realtime import CpuWakeupLatency

    from .bench_echo import measure_round_trip

    _warm_numba_cache()
    request = CpuWakeupLatency(max(0, cpu_latency_us))
    latency_held = cpu_latency_us >= 0 and request.__enter__()
    if rt_priority is None:
        rt_priority = int(os.environ.get(RT_ENV, DEFAULT_RT_PRIORITY) or 0)
    try:
        # the machine's own two-hop DDS round trip right now (bench_echo): the floor under the loop's latency
        baseline = measure_round_trip(rt_priority=rt_priority)
        res = _run(duration_s, rate_hz, warmup_s, int(rt_priority), int(cpu_latency_us) if latency_held else None)
    finally:
        request.release()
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
        # the graph is up when the controller answers (plant log shows no watchdog after start) - just wait
        time.sleep(warmup_s + 3.0)
        names = ("plant_sim", "friction_estimator", "smc_controller")
        policies = {n: _policy(p.pid) for n, p in zip(names, procs)}
        cpu0 = {n: _cpu_seconds(p.pid) for n, p in zip(names, procs)}
        t0 = time.monotonic()
        ns0 = time.monotonic_ns()
        time.sleep(duration_s)
        wall = time.monotonic() - t0
        cpu1 = {n: _cpu_seconds(p.pid) for n, p in zip(names, procs)}
        ns1 = time.monotonic_ns()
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
        "plant_missed_periods_total": int(st["missed_cycles"]),
        "cpu_percent": {n: 100.0 * (cpu1[n] - cpu0[n]) / wall for n in cpu0},
        "duration_s": wall,
        "rt_priority": int(rt_priority),
        "scheduling": policies,
        "cpu_wakeup_latency_us": latency_us,
        "load_average_1min": os.getloadavg()[0],
    }


def run_lockstep_benchmark(sim_seconds: float = 8.0, cpu_latency_us: int = 0) -> dict:
    """Steady-state speed of the lockstep graph (plant_sim lockstep, friction_estimator, smc_controller,
    the recorder of graph_demo.LockstepGraph): a 20 mm step, 0.5 s of start-up, then ``sim_seconds``
    timed. ``cpu_latency_us`` >= 0: the driver holds the wake-up latency request (its default)."""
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
