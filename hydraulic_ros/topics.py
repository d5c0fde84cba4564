"""Topic names, message types, units and QoS of the node graph (no rclpy here).

Names are *relative*: every node of the package starts in the namespace
:data:`DEFAULT_NAMESPACE` (``/hydraulic``), so the defaults resolve to
``/hydraulic/joint_states`` etc., and ``--ros-args -r __ns:=/cyl2`` moves a
whole node (its topics, services and parameters) to ``/cyl2/...``; a second
cylinder is the same graph in another namespace. ``/clock`` is the one absolute
name (ROS sim time is per domain: two lockstep graphs need two domains, or a
``-r /clock:=/cyl2/clock`` remap in every node of one of them).

One sensor sample is three messages with the same header stamp: the joint
state (piston position and spool position) and one FluidPressure per chamber.
QoS profiles and the reasons for them: ``nodes/qos.py``.

::

    | topic (relative) | type | content | QoS |
    |---|---|---|---|
    | ``joint_states`` | sensor_msgs/JointState | name ``[piston, spool]``, position ``[x_p (m), x_v (V, valve LVDT as in the thesis)]`` | reliable, volatile, keep last 10000 (the loop subscribes best effort, keep last 1) |
    | ``chamber_1/pressure`` | sensor_msgs/FluidPressure | p1, Pa gauge (cap side) | reliable, volatile, keep last 10000 (the loop subscribes best effort, keep last 1) |
    | ``chamber_2/pressure`` | sensor_msgs/FluidPressure | p2, Pa gauge (rod side) | reliable, volatile, keep last 10000 (the loop subscribes best effort, keep last 1) |
    | ``supply/pressure`` | sensor_msgs/FluidPressure | supply pressure, Pa gauge, where measured | reliable, volatile, keep last 10000 (the loop subscribes best effort, keep last 1) |
    | ``valve_command`` | std_msgs/Float64 | valve command u, V | reliable, volatile, depth 10 (lockstep: transient local) |
    | ``setpoint`` | std_msgs/Float64 | piston setpoint x_ref, m (absolute) | subscribed reliable, volatile (any publisher); ``setpoint`` publishes transient local |
    | ``setpoint_trajectory`` | std_msgs/Float64MultiArray | optional x_d and its three derivatives (m, m/s, m/s^2, m/s^3), stamp in ``layout.dim[0].label`` (``setpoint sine`` publishes it, `--lead` ahead of the stamp) | ``setpoint sine``: reliable, transient local, depth 64; the controller subscribes volatile and transient local |
    | ``friction_estimate`` | sensor_msgs/JointState | name ``[piston, bristle]``: position ``[x_hat m, z m]``, velocity ``[v_hat m/s, z' m/s]``, effort ``[F_f N, F_lugre N]`` | sensor data (lockstep: reliable, transient local) |
    | ``controller_diagnostics`` | std_msgs/Float64MultiArray | ``DIAGNOSTICS_FIELDS`` in order (the last three: the loop's late, skipped and stale cycle counts), ``layout.dim[0].label`` = ``stamp=SEC.NANOSEC`` of the answered sample | reliable, volatile, keep last 10000 |
    | ``bridge_diagnostics`` | std_msgs/Float64MultiArray | ``BRIDGE_DIAGNOSTICS_FIELDS`` in order (the DAQ link's counters since configure), 1 Hz while configured | reliable, volatile, depth 10 |
    | ``estop``, ``estop_reset`` | std_msgs/Bool | true latches / resets the hardware bridge's e-stop | reliable, volatile |
    | ``/clock`` | rosgraph_msgs/Clock | simulated time (plant_sim in lockstep) | clock QoS |
"""

DEFAULT_NAMESPACE = "/hydraulic"
JOINT_STATES = "joint_states"
CHAMBER_1_PRESSURE = "chamber_1/pressure"
CHAMBER_2_PRESSURE = "chamber_2/pressure"
SUPPLY_PRESSURE = "supply/pressure"
VALVE_COMMAND = "valve_command"
SETPOINT = "setpoint"
SETPOINT_TRAJECTORY = "setpoint_trajectory"  # std_msgs/Float64MultiArray, optional
FRICTION_ESTIMATE = "friction_estimate"
CONTROLLER_DIAGNOSTICS = "controller_diagnostics"
BRIDGE_DIAGNOSTICS = "bridge_diagnostics"  # std_msgs/Float64MultiArray, BRIDGE_DIAGNOSTICS_FIELDS, 1 Hz
ESTOP = "estop"  # std_msgs/Bool: true latches the bridge's e-stop
ESTOP_RESET = "estop_reset"  # std_msgs/Bool: true resets a latched e-stop
CLOCK = "/clock"

PISTON_JOINT = "piston"
SPOOL_JOINT = "spool"
BRISTLE_JOINT = "bristle"

DIAGNOSTICS_FIELDS = (
    "tracking_error_m",
    "sliding_variable",
    "u_linear_V",
    "u_robust_V",
    "f_hat",
    "b",
    "u_V",
    "sensor_stale",  # 1.0 when sensor data is stale or late and the controller commands 0 V
    "setpoint_m",
    "late_cycles",  # cycles on a sample older than max_sample_age_periods (0 V sent), since start
    "skipped_cycles",  # sample periods that never arrived (gaps in the stamps), since start
    "stale_cycles",  # 0 V commands of the stale check (no complete sample for stale_timeout_periods), since start
)
DIAG = {name: i for i, name in enumerate(DIAGNOSTICS_FIELDS)}
"""Index of each controller diagnostics field (``diag[DIAG["u_V"]]``)."""


BRIDGE_DIAGNOSTICS_FIELDS = (
    "received",  # sensor samples published (counts since configure)
    "lost",  # gaps in the device's sequence numbers
    "out_of_order",  # late datagrams dropped (older than the newest)
    "rx_errors",  # malformed datagrams
    "rx_foreign",  # datagrams from another address than the device
    "forged",  # MAC does not verify
    "unsigned",  # protocol version 1 (no MAC) on an authenticated link
    "replayed",  # a sequence number seen before
    "too_old",  # older than the replay window
    "unconfirmed",  # echo not one of the bridge's recent command numbers (start-up round trip, another session)
    "sent",  # command datagrams sent
    "authenticated",  # 1.0: protocol version 2 with the MAC; 0.0: allow_unauthenticated
)


def absolute(name: str, namespace: str = DEFAULT_NAMESPACE) -> str:
    """The fully qualified name of a relative topic ``name`` in ``namespace`` (absolute names unchanged)."""
    if name.startswith("/"):
        return name
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{name}"


def namespace_of(node_name: str) -> str:
    """``/cyl2`` of ``/cyl2/plant_sim`` (``/`` for a node at the root)."""
    ns = node_name.rsplit("/", 1)[0]
    return ns or "/"


def stamp_label(sec: int, nanosec: int) -> str:
    """``stamp=SEC.NANOSEC``: the label (``layout.dim[0].label``) that ties a Float64MultiArray
    (controller diagnostics, setpoint trajectory) to a sample."""
    return f"stamp={sec}.{nanosec:09d}"


def label_stamp(label: str) -> tuple[int, int] | None:
    """``(sec, nanosec)`` from a :func:`stamp_label` label, None if it is not one."""
    if not label.startswith("stamp="):
        return None
    try:
        sec, ns = label[6:].split(".")
        return int(sec), int(ns)
    except ValueError:
        return None
