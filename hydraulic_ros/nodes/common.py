"""Shared pieces of the hydraulic_ros nodes (QoS, messages, parameters, main loop).

A node module follows the ros2/demos ``demo_nodes_py`` shape: one ``Node``
subclass, and ``main(args=None)`` that returns ``run_node(MyNode, args)``.

    class Talker(Node):
        def __init__(self):
            super().__init__("talker")
            self.gain = declare_parameter(self, "gain", 1.0, "loop gain, V/m", low=0.0, high=100.0)
            self.pub = self.create_publisher(Float64, topics.VALVE_COMMAND, COMMAND_QOS)
            self.add_on_set_parameters_callback(make_validator({"gain": lambda v: None if v != 13 else "unlucky"}))

    def main(args=None):
        return run_node(Talker, args)

Startup errors (a parameter out of range, a port in use, a bad file) end the
process with one line on stderr and exit code 2; SIGINT/SIGTERM end it with 0.
"""
from __future__ import annotations

import math
import os
import signal
import sys
from typing import Callable, Mapping

import rclpy
from builtin_interfaces.msg import Time as TimeMsg
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.task import Future
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data)
from sensor_msgs.msg import FluidPressure, JointState

from .. import topics

# --- QoS (topics.py table) ------------------------------------------------------
SENSOR_QOS = qos_profile_sensor_data  # best effort, keep last 5, volatile
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
SETPOINT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
ESTOP_QOS = COMMAND_QOS  # /hydraulic/estop and /hydraulic/estop_reset


class NodeStartupError(Exception):
    """Raised by a node constructor for unusable configuration; the message is one line."""


# --- time -------------------------------------------------------------------------
def stamp_to_float(stamp: TimeMsg) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def float_to_stamp(t: float) -> TimeMsg:
    ns = int(round(t * 1e9))
    return TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _as_stamp(stamp) -> TimeMsg:
    if isinstance(stamp, TimeMsg):
        return stamp
    if hasattr(stamp, "to_msg"):  # rclpy.time.Time
        return stamp.to_msg()
    return float_to_stamp(float(stamp))


# --- messages ------------------------------------------------------------------------
def make_joint_state(stamp, x_p: float, x_v: float) -> JointState:
    """``/hydraulic/joint_states``: name [piston, spool], position [x_p m, x_v V].
    ``stamp``: builtin_interfaces/Time, rclpy Time or float seconds."""
    msg = JointState()
    msg.header.stamp = _as_stamp(stamp)
    msg.name = [topics.PISTON_JOINT, topics.SPOOL_JOINT]
    msg.position = [float(x_p), float(x_v)]
    return msg


def parse_joint_state(msg: JointState) -> tuple[float, float, float]:
    """``(t, x_p, x_v)``; looks the joints up by name. Raises ValueError if absent."""
    names = list(msg.name)
    try:
        x_p = msg.position[names.index(topics.PISTON_JOINT)]
        x_v = msg.position[names.index(topics.SPOOL_JOINT)]
    except (ValueError, IndexError):
        raise ValueError(f"joint state without {topics.PISTON_JOINT}/{topics.SPOOL_JOINT} positions: {names}") from None
    return stamp_to_float(msg.header.stamp), float(x_p), float(x_v)


def make_pressure(stamp, pa: float, frame: str, variance: float = 0.0) -> FluidPressure:
    """FluidPressure in Pa gauge (variance 0 = unknown, as in sensor_msgs)."""
    msg = FluidPressure()
    msg.header.stamp = _as_stamp(stamp)
    msg.header.frame_id = frame
    msg.fluid_pressure = float(pa)
    msg.variance = float(variance)
    return msg


def parse_pressure(msg: FluidPressure) -> tuple[float, float]:
    """``(t, pa)``."""
    return stamp_to_float(msg.header.stamp), float(msg.fluid_pressure)


# --- parameters ------------------------------------------------------------------------
def declare_parameter(node, name: str, default, description: str, *, low=None, high=None, unit: str = "",
                      read_only: bool = False):
    """Declare a parameter with a descriptor (description, range) and return its value.

    ``low``/``high`` make a FloatingPointRange (float default) or IntegerRange
    (int default). A value from a params file that is out of range or of the
    wrong type raises :class:`NodeStartupError` naming the parameter and range.
    """
    desc = ParameterDescriptor(description=f"{description}{f' [{unit}]' if unit else ''}", read_only=read_only)
    is_int = isinstance(default, int) and not isinstance(default, bool)
    rng = ""
    if low is not None or high is not None:
        if is_int:
            lo, hi = int(low if low is not None else -2**63), int(high if high is not None else 2**63 - 1)
            desc.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=0)]
        else:
            lo, hi = float(low if low is not None else -math.inf), float(high if high is not None else math.inf)
            desc.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
        rng = f"{lo:g}..{hi:g}{f' {unit}' if unit else ''}"
    try:
        value = node.declare_parameter(name, default, desc).value
    except ParameterException as exc:
        override = getattr(node, "_parameter_overrides", {}).get(name)
        got = f" got {override.value!r}" if override is not None else ""
        kind = "an integer" if is_int else type(default).__name__ if not isinstance(default, float) else "a floating-point number (e.g. 1.0, not 1)"
        from rclpy.exceptions import InvalidParameterTypeException

        allowed = f"allowed range {rng}" if rng and not isinstance(exc, InvalidParameterTypeException) else f"expected {kind}"
        raise NodeStartupError(f"parameter {name}: {allowed},{got} ({type(exc).__name__})") from None
    if isinstance(default, float) and not math.isfinite(value):
        raise NodeStartupError(f"parameter {name}: must be finite, got {value!r}")
    return value


def make_validator(checks: Mapping[str, Callable[[object], str | None]]):
    """An ``add_on_set_parameters_callback`` callback from per-name checks.

    Each check returns None (accept) or a reason; one refusal refuses the whole
    set, the old values stay. Apply accepted values in an
    ``add_post_set_parameters_callback``.
    """
    def callback(params) -> SetParametersResult:
        for p in params:
            check = checks.get(p.name)
            if check is None:
                continue
            reason = check(p.value)
            if reason:
                return SetParametersResult(successful=False, reason=f"{p.name}: {reason}")
        return SetParametersResult(successful=True)
    return callback


# --- main loop ---------------------------------------------------------------------------
def run_node(node_factory: Callable[[], object], args=None) -> int:
    """Init rclpy, build the node, spin it on an EventsExecutor, shut down cleanly.

    Returns the process exit code: 0 after SIGINT/SIGTERM or a normal end, 2
    (with one line on stderr) when the node cannot start.
    """
    from rclpy.experimental import EventsExecutor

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
    from rclpy.signals import SignalHandlerOptions

    stop = {"flag": False}

    def _on_signal(_sig, _frame):
        stop["flag"] = True

    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, _on_signal)
    except Exception as exc:  # noqa: BLE001 - RCLError for malformed --ros-args
        print(f"{prog}: error: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}", file=sys.stderr)
        return 2
    node = None
    code = 0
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


# --- fast paths for the 1 kHz loop (added for the loop benchmark; see plant_sim / smc_controller) ----------
# Measured on the 2-core machine: about half of a subscriber's busy time per message went into converting
# the message to Python (``*_convert_to_py``, ``Header.__init__`` ...). Subscriptions created with
# ``raw=True`` hand the callback the serialized CDR bytes; the parsers below read the few fields the loop
# needs with ``struct`` and fall back to ``deserialize_message`` for any encoding they do not know.
import gc as _gc
import struct as _struct

SENSOR_QOS_LATEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                               durability=DurabilityPolicy.VOLATILE)
"""Sensor-data QoS for *subscriptions* of the control loop: best effort, keep only the newest sample
(compatible with publishers on :data:`SENSOR_QOS`)."""
TRAJECTORY_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.VOLATILE)
"""``/hydraulic/setpoint_trajectory``: reliable, volatile, depth 1 (an old sample is worthless)."""

_CDR_LE = b"\x00\x01"
_U32 = _struct.Struct("<I")
_STAMP = _struct.Struct("<iI")
_DD = _struct.Struct("<dd")


def _cdr_string_end(b, o: int) -> int:
    """Offset just after the CDR string whose length word is at ``o`` (4-aligned)."""
    return o + 4 + _U32.unpack_from(b, o)[0]


def _align(o: int, n: int) -> int:
    """Align absolute offset ``o`` to ``n`` relative to the CDR body (which starts at byte 4)."""
    return 4 + ((o - 4 + n - 1) & ~(n - 1))


def parse_pressure_raw(b) -> tuple[int, int, float]:
    """``(sec, nanosec, pa)`` of a serialized sensor_msgs/FluidPressure (``raw=True`` subscription)."""
    if b[:2] != _CDR_LE:
        m = _deserialize(b, FluidPressure)
        return m.header.stamp.sec, m.header.stamp.nanosec, float(m.fluid_pressure)
    sec, ns = _STAMP.unpack_from(b, 4)
    o = _align(_cdr_string_end(b, 12), 8)
    return sec, ns, _DD.unpack_from(b, o)[0]


def parse_joint_state_raw(b):
    """``(sec, nanosec, names, position, velocity, effort)`` of a serialized sensor_msgs/JointState
    (tuples of str / float)."""
    if b[:2] != _CDR_LE:
        m = _deserialize(b, JointState)
        return (m.header.stamp.sec, m.header.stamp.nanosec, tuple(m.name), tuple(m.position), tuple(m.velocity),
                tuple(m.effort))
    sec, ns = _STAMP.unpack_from(b, 4)
    o = _align(_cdr_string_end(b, 12), 4)
    n = _U32.unpack_from(b, o)[0]
    o += 4
    names = []
    for _ in range(n):
        o = _align(o, 4)
        L = _U32.unpack_from(b, o)[0]
        names.append(bytes(b[o + 4:o + 3 + L]).decode())
        o += 4 + L
    seqs = []
    for _ in range(3):
        o = _align(o, 4)
        n = _U32.unpack_from(b, o)[0]
        o += 4
        if n:
            o = _align(o, 8)
            seqs.append(_struct.unpack_from(f"<{n}d", b, o))
            o += 8 * n
        else:
            seqs.append(())
    return sec, ns, tuple(names), seqs[0], seqs[1], seqs[2]


def _deserialize(b, msg_type):
    from rclpy.serialization import deserialize_message

    return deserialize_message(b, msg_type)


def freeze_gc() -> None:
    """Move everything allocated so far (rclpy, numba, numpy: some 10^5 objects) out of the cyclic
    garbage collector's reach. Call once the node is built: full collections then scan only what the
    loop allocates, instead of pausing the process for tens of ms every few seconds."""
    _gc.collect()
    _gc.freeze()


def apply_rt_priority_from_env(var: str = "HYDRAULIC_ROS_RT_PRIORITY") -> int:
    """Opt-in real-time scheduling: if ``$HYDRAULIC_ROS_RT_PRIORITY`` is 1..99, switch this thread to
    SCHED_FIFO at that priority *before* rclpy.init, so the DDS and executor threads created later inherit
    it. Returns the priority applied (0: none; failures, e.g. no CAP_SYS_NICE, are ignored)."""
    try:
        prio = int(os.environ.get(var, "0") or 0)
    except ValueError:
        return 0
    if not 1 <= prio <= 99:
        return 0
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
    except (AttributeError, OSError):
        return 0
    return prio
