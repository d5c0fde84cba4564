"""Helpers for tests over real DDS (shared by every ``test_nodes_*`` / graph test).

Isolation: at import this module picks one ``ROS_DOMAIN_ID`` per test run
(random in 1..200; one per worker under pytest-xdist) and sets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` in this
process; :func:`ros_env` gives the same environment to every subprocess.
(``ROS_LOCALHOST_ONLY`` is ignored by this rclpy.) Import it before any
``rclpy.init``.

Typical use::

    from rosutil import RosHarness, start_node, free_udp_ports

    def test_x(tmp_path):
        dev, loc = free_udp_ports(2)
        procs = []
        try:
            procs.append(start_node("hydraulic_ros.drivers.emulator", ["--port", str(dev), ...], log_dir=tmp_path))
            procs.append(start_node("hydraulic_ros.nodes.hardware_bridge", ros_params={"device_port": dev}, log_dir=tmp_path))
            with RosHarness() as h:
                js = h.collect(JointState, topics.JOINT_STATES, SENSOR_QOS)
                pub = h.node.create_publisher(Float64, topics.VALVE_COMMAND, COMMAND_QOS)
                h.wait_for_subscribers(pub)
                h.spin_until(lambda: len(js) > 10, timeout=10)
        finally:
            stop_all(procs)

``RosHarness`` uses its own ``rclpy.Context``, so it never clashes with other
tests' ``rclpy.init()``.
"""
from __future__ import annotations

import gc
import os
import random
import socket
import subprocess
import tempfile
import time
from typing import Callable, Iterable

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
def _domain_id() -> int:
    """Random in 1..200 per run; under pytest-xdist the workers of one run share the random part
    (the run's uid) and take domains 50 apart, so no two workers ever share a domain."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    uid = os.environ.get("PYTEST_XDIST_TESTRUNUID")
    if worker.startswith("gw") and uid:
        return 1 + (int(uid[:8], 16) + 50 * int(worker[2:])) % 200
    return random.SystemRandom().randint(1, 200)


DOMAIN_ID = _domain_id()
ROS_ENV = {
    "ROS_DOMAIN_ID": str(DOMAIN_ID),
    "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    "NUMBA_CACHE_DIR": os.environ.get("NUMBA_CACHE_DIR", os.path.join(ROOT, ".numba_cache")),
    "PYTHONUNBUFFERED": "1",
    "RCUTILS_LOGGING_BUFFERED_STREAM": "0",
    "RCUTILS_COLORIZED_OUTPUT": "0",
}
# the DAQ link is authenticated (drivers/auth.py): one key per test run, never the user's own
_KEY_DIR = tempfile.mkdtemp(prefix="hydraulic_daq_key_")
ROS_ENV["HYDRAULIC_ROS_DAQ_KEY"] = os.path.join(_KEY_DIR, "daq.key")
os.environ.update(ROS_ENV)
from hydraulic_ros.drivers.auth import generate_key_file, load_key  # noqa: E402

generate_key_file(ROS_ENV["HYDRAULIC_ROS_DAQ_KEY"])
DAQ_KEY = load_key()

# the package's own child-process helpers (no rclpy at import): the tests use them as they are
from hydraulic_ros.cli.processes import ChildProcess, module_command, ros_args, stop_all  # noqa: E402,F401
from hydraulic_ros.topics import DEFAULT_NAMESPACE  # noqa: E402


def ros_env(extra: dict | None = None) -> dict:
    """Environment for a node subprocess: this one plus the isolation variables and ``extra``."""
    env = dict(os.environ)
    env.update(ROS_ENV)
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    if extra:
        env.update({k: str(v) for k, v in extra.items()})
    return env


def free_udp_ports(n: int = 1) -> list[int]:
    """``n`` distinct UDP ports free on 127.0.0.1 right now (bound together, then released)."""
    socks = []
    try:
        for _ in range(n):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", 0))
            socks.append(s)
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


NodeProcess = ChildProcess  # a node or tool in a subprocess (cli/processes.py)


def start_node(module: str, args: Iterable[str] = (), *, ros_params: dict | None = None,
               params_file: str | None = None, namespace: str | None = None, ros_extra: Iterable[str] = (),
               env: dict | None = None, log_dir: str | None = None, name: str | None = None) -> ChildProcess:
    """Run ``module.main()`` (e.g. ``"hydraulic_ros.nodes.hardware_bridge"``) with ``sys.executable``, in
    the test's ROS domain.

    ``args`` go first; ``namespace`` (``-r __ns:=``), ``params_file`` and ``ros_params`` (``-p
    name:=value``) and ``ros_extra`` after ``--ros-args``. ``env``: extra variables.
    """
    cmd = module_command(module, args) + ros_args(ros_params, [params_file] if params_file else [], namespace, ros_extra)
    name = name or module.rsplit(".", 1)[-1]
    log_dir = log_dir or tempfile.mkdtemp(prefix="rosutil_")
    log_path = os.path.join(str(log_dir), f"{name}_{os.getpid()}_{time.monotonic_ns()}.log")
    return ChildProcess(cmd, ros_env(env), log_path, name)


def run_tool(module: str, args: Iterable[str] = (), timeout: float = 30.0, env: dict | None = None):
    """Run ``module.main()`` to completion: ``CompletedProcess`` with text stdout/stderr."""
    return subprocess.run(module_command(module, args), env=ros_env(env), capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


class Collector(list):
    """Messages of one topic, as ``(time.monotonic(), msg)`` pairs, appended by a subscription."""

    def __init__(self, node, msg_type, topic: str, qos):
        super().__init__()
        self.sub = node.create_subscription(msg_type, topic, self._on_msg, qos)

    def _on_msg(self, m) -> None:
        self.append((time.monotonic(), m))
        if len(self) % 1000 == 0:
            # a module-scoped rig collects ~4000 messages/s for minutes; full garbage collections over
            # all of them paused this process for tens of ms (command gaps near the bridge's 50 ms
            # watchdog). Frozen objects are never scanned again (they stay alive here anyway).
            gc.freeze()

    def msgs(self) -> list:
        return [m for _, m in self]

    def since(self, t: float) -> list:
        return [m for tm, m in self if tm >= t]


class RosHarness:
    """A test-side node in a private ``rclpy.Context``, in ``namespace`` (default ``/hydraulic``, so the
    package's relative topic names resolve as the nodes' do); use as a context manager."""

    def __init__(self, name: str = "test_harness", namespace: str = DEFAULT_NAMESPACE):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, namespace=namespace, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def __enter__(self) -> "RosHarness":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        try:
            self.executor.shutdown()
            self.node.destroy_node()
        finally:
            self.context.try_shutdown()

    def collect(self, msg_type, topic: str, qos) -> Collector:
        return Collector(self.node, msg_type, topic, qos)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, end - time.monotonic())))

    def spin_until(self, predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Spin until ``predicate()`` is true (True) or ``timeout`` s pass (False)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return bool(predicate())

    def wait_for_subscribers(self, pub, count: int = 1, timeout: float = 10.0) -> bool:
        """Spin until ``pub`` is matched by ``count`` subscriptions (call before publishing)."""
        return self.spin_until(lambda: pub.get_subscription_count() >= count, timeout)

    def wait_for_publishers(self, topic: str, count: int = 1, timeout: float = 10.0) -> bool:
        """Spin until ``topic`` has ``count`` publishers in the graph."""
        return self.spin_until(lambda: self.node.count_publishers(topic) >= count, timeout)

    def publish_until(self, pub, msg, predicate: Callable[[], bool], period: float = 0.01, timeout: float = 5.0) -> bool:
        """Publish ``msg`` every ``period`` s while spinning, until ``predicate()`` or timeout."""
        end = time.monotonic() + timeout
        nxt = 0.0
        was_enabled = gc.isenabled()
        gc.disable()  # a collection pause here is a gap in the command stream (watchdog tests)
        try:
            while time.monotonic() < end:
                if predicate():
                    return True
                if time.monotonic() >= nxt:
                    pub.publish(msg)
                    nxt = time.monotonic() + period
                self.executor.spin_once(timeout_sec=min(0.005, period))
            return bool(predicate())
        finally:
            if was_enabled:
                gc.enable()
