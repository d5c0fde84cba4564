"""Running a node: rclpy init, the executor, signals and a clean shutdown.

A node module follows the ros2/demos ``demo_nodes_py`` shape: one ``Node``
subclass, and ``main(args=None)`` that returns ``run_node(MyNode, args)``::

    class Talker(Node):
        PROGRAM = "talker"

        def __init__(self, **node_kwargs):
            super().__init__("talker", namespace=DEFAULT_NAMESPACE, **node_kwargs)
            ...

    def main(args=None):
        apply_realtime_from_env()
        return run_node(Talker, args)

Startup errors (a parameter out of range, a port in use, a bad file) end the
process with one line on stderr and exit code 2; SIGINT/SIGTERM end it with 0.
A node also stops cleanly (SIGINT to itself, Linux ``PR_SET_PDEATHSIG``) when
the process that started it dies: the real ``ros2 launch`` exits on SIGTERM
without stopping its children (measured: the controller went on commanding
10 V), and a node must never outlive its launcher still driving the valve.
Executor: rclpy's EventsExecutor (one thread, the lowest per-callback cost we
measured), spun with a finite timeout (see :func:`run_node`).
"""
from __future__ import annotations

import logging
import os
import signal
import sys
from typing import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.task import Future

from ..exceptions import NodeStartupError


class _PackageWarningsToRosLog(logging.Handler):
    """The package's own warnings (``hydraulic_ros.*`` loggers: LuGre passivity, a recording's
    dropped line, ...) as ROS log lines of the node (``[WARN] [...] [NAME]: ...``)."""

    def __init__(self, name: str):
        super().__init__(logging.WARNING)
        self.name = name

    def emit(self, record):
        """Log the record's message as a ROS warning of the node (never raises)."""
        try:
            rclpy.logging.get_logger(self.name).warning(record.getMessage())
        except Exception:  # noqa: BLE001 - a warning must never end the node
            self.handleError(record)


def forward_package_warnings(name: str) -> None:
    """Route the package's warnings to the ROS log of node ``name`` (idempotent)."""
    root = logging.getLogger("hydraulic_ros")
    for h in list(root.handlers):
        if isinstance(h, _PackageWarningsToRosLog):
            root.removeHandler(h)
    root.addHandler(_PackageWarningsToRosLog(name))
    root.propagate = False


def _stop_with_parent(parent: int) -> None:
    """SIGINT to this process when ``parent`` dies (Linux; elsewhere nothing)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGINT)  # PR_SET_PDEATHSIG
    except OSError:
        return
    if os.getppid() != parent:  # it died before the request was in place
        os.kill(os.getpid(), signal.SIGINT)


def run_node(node_factory: Callable[[], object], args=None) -> int:
    """Init rclpy, build the node, spin it on an EventsExecutor, shut down cleanly.

    Returns the process exit code: 0 after SIGINT/SIGTERM or a normal end, 2
    (with one line on stderr) when the node cannot start.

    Parameters
    ----------
    node_factory : callable
        Builds the node (after ``rclpy.init``).
    args : list of str, optional
        Command-line arguments for rclpy (None: ``sys.argv``).

    Returns
    -------
    int
        The exit code.
    """
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    prog = getattr(node_factory, "PROGRAM", None) or getattr(node_factory, "__name__", "node")
    argv = list(sys.argv if args is None else args)
    for i, a in enumerate(argv[:-1]):  # rcl would log its own error line before ours
        if a == "--params-file" and not os.path.isfile(argv[i + 1]):
            print(f"{prog}: error: --params-file {argv[i + 1]} does not exist", file=sys.stderr)
            return 2
    # rclpy's own signal handler shuts the context down at once, under a callback
    # that may be publishing ("publisher's context is invalid" tracebacks). Ours only
    # sets a flag: the spin loop below returns within 0.1 s, the node is destroyed
    # (threads stopped, 0 V sent) while the context is still valid, then rclpy shuts down.
    stop = {"flag": False}

    def _on_signal(_sig, _frame):
        stop["flag"] = True

    parent = os.getppid()
    if parent != 1:
        _stop_with_parent(parent)

    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, _on_signal)
    except Exception as exc:  # noqa: BLE001 - RCLError for malformed --ros-args
        print(f"{prog}: error: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}", file=sys.stderr)
        return 2
    node = None
    code = 0
    forward_package_warnings(prog)
    try:
        try:
            node = node_factory()
        except (NodeStartupError, ParameterException, ValueError, OSError) as exc:
            print(f"{prog}: error: {exc}", file=sys.stderr)
            code = 2
        else:
            executor = EventsExecutor()
            executor.add_node(node)
            never = Future()
            try:
                # EventsExecutor.spin() and spin_until_future_complete() without a timeout
                # busy-loop without dispatching in rclpy 9.1.2 (PyPI wheels); with a finite
                # timeout they work, and a signal shuts the context down and wakes them.
                while rclpy.ok() and not stop["flag"]:
                    executor.spin_until_future_complete(never, timeout_sec=0.1)
            except (KeyboardInterrupt, ExternalShutdownException):
                pass
            finally:
                executor.shutdown()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 - context already gone
                pass
        try:
            rclpy.try_shutdown()
        except Exception:  # noqa: BLE001
            pass
    return code
