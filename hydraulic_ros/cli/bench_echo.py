"""The machine's own DDS round trip, for reading the loop benchmark: an echo node in its own process
answers every std_msgs/Float64 on ``/hydraulic_bench/ping`` on ``/hydraulic_bench/pong`` (reliable);
:func:`measure_round_trip` pings it at ``rate_hz`` and returns the round-trip percentiles.

Nothing of the control loop is in it (no parsing, no numba, two hops of one small message), so it is
the floor under ``hydraulic-bench loop``'s sensor-to-command latency on this machine at this moment:
on the same KVM guest it moved from 0.43 to 0.60 ms p50 within two hours while other guests loaded
the host, and the loop's latency moved with it.
"""
from __future__ import annotations

import os
import time

import numpy as np

PING = "/hydraulic_bench/ping"
PONG = "/hydraulic_bench/pong"


def _qos():
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)


def bench_echo():
    """The echo node (run by :func:`main` through nodes.spin.run_node)."""
    from rclpy.node import Node
    from std_msgs.msg import Float64

    node = Node("hydraulic_bench_echo")
    pub = node.create_publisher(Float64, PONG, _qos())
    node.create_subscription(Float64, PING, pub.publish, _qos())
    return node


def main(args=None) -> int:
    """Entry point of the echo node of the loop benchmark; returns the exit code."""
    from ..nodes.realtime import apply_realtime_from_env
    from ..nodes.spin import run_node

    apply_realtime_from_env()
    return run_node(bench_echo, args)


def measure_round_trip(n: int = 2000, rate_hz: float = 1000.0, log_dir: str | None = None,
                       rt_priority: int = 0) -> dict:
    """Ping the echo process ``n`` times at ``rate_hz``; ``{"p50_ms", "p99_ms", "lost"}``.
    ``rt_priority``: SCHED_FIFO for the echo process and, during the measurement, this thread.

    Parameters
    ----------
    n : int, optional
        Pings.
    rate_hz : float, optional
        Ping rate [Hz].
    log_dir : str, optional
        Folder of the echo process' log.
    rt_priority : int, optional
        SCHED_FIFO priority, 0: none.

    Returns
    -------
    dict
        Round-trip percentiles [ms] and lost pings.
    """
    import rclpy
    from rclpy.experimental import EventsExecutor
    from std_msgs.msg import Float64

    from ..nodes.realtime import RT_PRIORITY_ENV
    from .processes import start_module

    env = {RT_PRIORITY_ENV: str(rt_priority)}
    echo = start_module("hydraulic_ros.cli.bench_echo", log_dir=log_dir, name="bench_echo", env=env)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    old_policy = os.sched_getscheduler(0)
    old_param = os.sched_getparam(0)
    try:
        node = rclpy.create_node("hydraulic_bench_ping", context=ctx)
        ex = EventsExecutor(context=ctx)
        ex.add_node(node)
        got = []
        node.create_subscription(Float64, PONG, lambda m: got.append(time.monotonic_ns()), _qos())
        pub = node.create_publisher(Float64, PING, _qos())
        end = time.monotonic() + 20.0
        while time.monotonic() < end and (pub.get_subscription_count() < 1 or node.count_publishers(PONG) < 1):
            ex.spin_once(timeout_sec=0.01)
        if rt_priority > 0:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt_priority))
            except OSError:
                pass
        msg = Float64()
        rtt = []
        lost = 0
        period = 1.0 / rate_hz
        for i in range(n + 100):  # the first 100 warm up
            got.clear()
            t0 = time.monotonic_ns()
            msg.data = float(i)
            pub.publish(msg)
            deadline = time.monotonic() + 0.1
            while not got and time.monotonic() < deadline:
                ex.spin_once(timeout_sec=0.01)
            if i >= 100:
                if got:
                    rtt.append(got[0] - t0)
                else:
                    lost += 1
            rest = period - (time.monotonic_ns() - t0) * 1e-9
            if rest > 0:
                time.sleep(rest)
        ex.shutdown()
        node.destroy_node()
    finally:
        try:
            os.sched_setscheduler(0, old_policy, old_param)
        except OSError:
            pass
        ctx.try_shutdown()
        echo.stop()
    r = np.asarray(rtt, dtype=float) * 1e-6
    return {"p50_ms": float(np.percentile(r, 50)) if r.size else float("nan"),
            "p99_ms": float(np.percentile(r, 99)) if r.size else float("nan"), "lost": int(lost), "pings": int(n)}


if __name__ == "__main__":
    import sys

    sys.exit(main())
