"""Building and reading the graph's messages (topics.py table), and the sensor sample publisher
shared by plant_sim and hardware_bridge."""
from __future__ import annotations

import struct
from collections import OrderedDict

from builtin_interfaces.msg import Time as TimeMsg
from sensor_msgs.msg import FluidPressure, JointState

from .. import topics
from .cdr import SENTINELS, SerializedTemplate, parse_joint_state_raw, parse_pressure_raw
from .qos import STREAM_QOS


# --- time -------------------------------------------------------------------------
def stamp_to_float(stamp: TimeMsg) -> float:
    """Time of a ``builtin_interfaces/Time`` message [s]."""
    return stamp.sec + stamp.nanosec * 1e-9


def float_to_stamp(t: float) -> TimeMsg:
    """``builtin_interfaces/Time`` message of a time [s] (rounded to the nanosecond)."""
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
    """``joint_states``: name [piston, spool], position [x_p m, x_v V].
    ``stamp``: builtin_interfaces/Time, rclpy Time or float seconds.

    Parameters
    ----------
    stamp : builtin_interfaces.msg.Time, rclpy.time.Time or float
        Sample time (float: [s]).
    x_p : float
        Piston position [m].
    x_v : float
        Spool position [V].

    Returns
    -------
    sensor_msgs.msg.JointState
        The message.
    """
    msg = JointState()
    msg.header.stamp = _as_stamp(stamp)
    msg.name = [topics.PISTON_JOINT, topics.SPOOL_JOINT]
    msg.position = [float(x_p), float(x_v)]
    return msg


def parse_joint_state(msg: JointState) -> tuple[float, float, float]:
    """``(t, x_p, x_v)``; looks the joints up by name. Raises ValueError if absent.

    Parameters
    ----------
    msg : sensor_msgs.msg.JointState
        The message.

    Returns
    -------
    tuple of float
        (t [s], x_p [m], x_v [V]).
    """
    names = list(msg.name)
    try:
        x_p = msg.position[names.index(topics.PISTON_JOINT)]
        x_v = msg.position[names.index(topics.SPOOL_JOINT)]
    except (ValueError, IndexError):
        raise ValueError(f"joint state without {topics.PISTON_JOINT}/{topics.SPOOL_JOINT} positions: {names}") from None
    return stamp_to_float(msg.header.stamp), float(x_p), float(x_v)


def make_pressure(stamp, pa: float, frame: str, variance: float = 0.0) -> FluidPressure:
    """FluidPressure in Pa gauge (variance 0 = unknown, as in sensor_msgs).

    Parameters
    ----------
    stamp : builtin_interfaces.msg.Time, rclpy.time.Time or float
        Sample time (float: [s]).
    pa : float
        Pressure [Pa gauge].
    frame : str
        ``header.frame_id``, e.g. ``"chamber_1"``.
    variance : float, optional
        Variance [Pa^2] (0: unknown).

    Returns
    -------
    sensor_msgs.msg.FluidPressure
        The message.
    """
    msg = FluidPressure()
    msg.header.stamp = _as_stamp(stamp)
    msg.header.frame_id = frame
    msg.fluid_pressure = float(pa)
    msg.variance = float(variance)
    return msg


def parse_pressure(msg: FluidPressure) -> tuple[float, float]:
    """``(t, pa)``.

    Parameters
    ----------
    msg : sensor_msgs.msg.FluidPressure
        The message.

    Returns
    -------
    tuple of float
        (t [s], pressure [Pa]).
    """
    return stamp_to_float(msg.header.stamp), float(msg.fluid_pressure)


def make_estimate(stamp, est, msg: JointState | None = None) -> JointState:
    """``friction_estimate`` from a :class:`~hydraulic_ros.control.runtime.FrictionEstimate`;
    ``msg``: a message from an earlier call to fill again (names kept).

    Parameters
    ----------
    stamp : builtin_interfaces.msg.Time, rclpy.time.Time or float
        Sample time (float: [s]).
    est : FrictionEstimate
        Position [m], velocity [m/s], bristle state [m] and rate [m/s], forces [N].
    msg : sensor_msgs.msg.JointState, optional
        Message to fill again.

    Returns
    -------
    sensor_msgs.msg.JointState
        The message.
    """
    if msg is None:
        msg = JointState()
        msg.name = [topics.PISTON_JOINT, topics.BRISTLE_JOINT]
    msg.header.stamp = _as_stamp(stamp)
    msg.position = [float(est.position), float(est.bristle)]
    msg.velocity = [float(est.velocity), float(est.bristle_rate)]
    msg.effort = [float(est.friction), float(est.friction_lugre)]
    return msg


class SensorSamplePublisher:
    """The sensor streams of one sample (topics.py table), shared by plant_sim and hardware_bridge so
    the two are indistinguishable downstream: both chamber pressures first, the joint state last
    (subscribers complete a sample on whichever message arrives last; the order only saves them a
    wake-up), one header stamp, sensor-data QoS, pre-serialized (:class:`~.cdr.SerializedTemplate`).
    ``publish_supply``: also ``supply/pressure``, when :meth:`publish` gets a supply value."""

    def __init__(self, node, publish_supply: bool = True, lockstep: bool = False):
        """``lockstep``: reliable transient-local publishers (``qos.LOCKSTEP_STREAM_QOS``)."""
        from .qos import LOCKSTEP_STREAM_QOS

        create = node.create_publisher
        S = SENTINELS
        q = LOCKSTEP_STREAM_QOS if lockstep else STREAM_QOS
        self.pub_joint = create(JointState, topics.JOINT_STATES, q)
        self.pub_p1 = create(FluidPressure, topics.CHAMBER_1_PRESSURE, q)
        self.pub_p2 = create(FluidPressure, topics.CHAMBER_2_PRESSURE, q)
        self.pub_ps = create(FluidPressure, topics.SUPPLY_PRESSURE, q) if publish_supply else None
        self._js = SerializedTemplate(make_joint_state(0.0, S[0], S[1]), S[:2])
        self._p1 = SerializedTemplate(make_pressure(0.0, S[0], "chamber_1"), S[:1])
        self._p2 = SerializedTemplate(make_pressure(0.0, S[0], "chamber_2"), S[:1])
        self._ps = SerializedTemplate(make_pressure(0.0, S[0], "supply"), S[:1])

    def publishers(self) -> list:
        """The publishers created (joint state, chamber pressures, supply pressure if published)."""
        return [p for p in (self.pub_joint, self.pub_p1, self.pub_p2, self.pub_ps) if p is not None]

    def publish(self, sec: int, nanosec: int, x_p: float, x_v: float, p1: float, p2: float,
                p_supply: float | None = None) -> None:
        """x_p m, x_v V (spool LVDT), pressures Pa gauge; ``p_supply`` None: no supply message this sample."""
        self.pub_p1.publish(self._p1.pack(sec, nanosec, float(p1)))
        self.pub_p2.publish(self._p2.pack(sec, nanosec, float(p2)))
        if p_supply is not None and self.pub_ps is not None:
            self.pub_ps.publish(self._ps.pack(sec, nanosec, float(p_supply)))
        self.pub_joint.publish(self._js.pack(sec, nanosec, float(x_p), float(x_v)))


# --- one sensor sample from its three messages (estimator, controller) ----------------
class SampleAssembler:
    """Collects the messages of one sensor sample by header stamp.

    ``add(kind, key, value)`` returns the complete dict once every kind in
    ``kinds`` has arrived for ``key``; older incomplete samples are dropped.
    """

    def __init__(self, kinds, keep: int = 8):
        self.kinds = frozenset(kinds)
        self.keep = keep
        self.parts: OrderedDict = OrderedDict()

    def add(self, kind: str, key, value):
        """Add one message's value to the sample it belongs to.

        Parameters
        ----------
        kind : str
            Which message it is (one of ``kinds``).
        key : hashable
            The sample's identity, e.g. its header stamp.
        value : object
            The message's value (SI units, e.g. a pressure [Pa]).

        Returns
        -------
        dict or None
            ``{kind: value}`` of the sample once every kind has arrived (it and older samples are then
            dropped), else None.
        """
        d = self.parts.get(key)
        if d is None:
            d = self.parts[key] = {}
            while len(self.parts) > self.keep:
                self.parts.popitem(last=False)
        d[kind] = value
        if self.kinds.issubset(d):
            # complete: drop it and everything older
            while self.parts:
                k, v = self.parts.popitem(last=False)
                if k == key:
                    break
            return d
        return None


class RawSensorInput:
    """Raw-CDR subscriptions to the joint state and both chamber pressures (the estimator's and the
    controller's input): :meth:`subscribe_sensors` creates them (keep-last-1, the newest sample is what
    matters); each message calls ``self._on_part(kind, (sec, ns), value)`` with kind ``js`` (x_p),
    ``p1`` or ``p2``."""

    _js_names = None
    _js_index = 0

    def subscribe_sensors(self) -> None:
        """Best effort keep-last-1; with ``use_sim_time`` (lockstep) reliable transient-local depth 1
        (``qos.LOCKSTEP_INPUT_QOS``: the sample plant_sim waits on is never lost)."""
        from .qos import LOCKSTEP_INPUT_QOS, SENSOR_QOS_LATEST

        q = LOCKSTEP_INPUT_QOS if self.get_parameter("use_sim_time").value else SENSOR_QOS_LATEST
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_js, q, raw=True)
        self.create_subscription(FluidPressure, topics.CHAMBER_1_PRESSURE, self._on_p1, q, raw=True)
        self.create_subscription(FluidPressure, topics.CHAMBER_2_PRESSURE, self._on_p2, q, raw=True)

    def _on_js(self, b) -> None:
        try:
            sec, ns, names, pos, _, _ = parse_joint_state_raw(b)
            if names != self._js_names:
                self._js_index = names.index(topics.PISTON_JOINT)
                names.index(topics.SPOOL_JOINT)
                self._js_names = names
            x_p = pos[self._js_index]
        except (ValueError, IndexError, struct.error):
            self._js_names = None
            self.get_logger().warning(f"joint state without {topics.PISTON_JOINT}/{topics.SPOOL_JOINT} positions ignored",
                                      throttle_duration_sec=5.0)
            return
        self._on_part("js", (sec, ns), x_p)

    def _on_p1(self, b) -> None:
        sec, ns, pa = parse_pressure_raw(b)
        self._on_part("p1", (sec, ns), pa)

    def _on_p2(self, b) -> None:
        sec, ns, pa = parse_pressure_raw(b)
        self._on_part("p2", (sec, ns), pa)
