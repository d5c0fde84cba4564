"""``hydraulic-record``: convert and make recordings (design: docs/guide/recordings.md).

    hydraulic-record to-csv BAG_DIR OUT.csv      rosbag2 (MCAP or sqlite3) of the graph's topics -> recording CSV
    hydraulic-record to-bag IN.csv OUT_BAG_DIR   recording CSV -> rosbag2 (MCAP; --storage sqlite3)
    hydraulic-record live OUT [--duration S] [--format csv|bag] [--storage mcap|sqlite3]
                         [--ros-args -r __ns:=/cyl2]
                                                 subscribe to the graph's topics and record

``live`` is the recorder for plain-pip installs without ``ros2 bag`` (``ros2
bag record -o OUT /hydraulic/joint_states ...`` writes the same MCAP bag). It
records the topics of the graph in its namespace (``/hydraulic``, or
``--ros-args -r __ns:=/cyl2``) and keeps every message it receives: on
``--duration``, Ctrl-C or SIGTERM it writes what it has. ``--format bag``
stores the messages as received (receive time as bag time); ``--format csv``
assembles samples like ``to-csv``. Bad input: one line on stderr, exit 2,
nothing written; an existing output is only replaced with ``--force``.
"""
from __future__ import annotations

import os
import shutil
import signal
import sys
import time

from ..recording import RecordingError, read_recording, validate_recording, write_recording_csv

from .common import CliError, OneLineParser, run_cli

PROG = "hydraulic-record"


def _parser() -> OneLineParser:
    p = OneLineParser(prog=PROG, description="Convert and make hydraulic_ros recordings (CSV / rosbag2).")
    sub = p.add_subparsers(dest="command", metavar="{to-csv,to-bag,live}", parser_class=OneLineParser)
    sub.required = True
    a = sub.add_parser("to-csv", help="rosbag2 folder -> recording CSV")
    a.add_argument("bag_dir")
    a.add_argument("out_csv")
    b = sub.add_parser("to-bag", help="recording CSV -> rosbag2 folder")
    b.add_argument("in_csv")
    b.add_argument("out_bag_dir")
    b.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap",
                   help="rosbag2 storage (default mcap, as ros2 bag record writes)")
    for s in (a, b):
        s.add_argument("--force", action="store_true", help="replace an existing output")
        s.add_argument("--min-duration", type=float, default=0.0, metavar="S",
                       help="reject recordings shorter than S seconds")
    lv = sub.add_parser("live", help="record the graph's topics with rclpy")
    lv.add_argument("out")
    lv.add_argument("--duration", type=float, default=None, metavar="S",
                    help="stop after S seconds (default: until Ctrl-C / SIGTERM)")
    lv.add_argument("--format", choices=("csv", "bag"), default=None,
                    help="output format (default: csv if OUT ends in .csv, else bag)")
    lv.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="bag storage (default mcap)")
    lv.add_argument("--force", action="store_true", help="replace an existing output")
    lv.add_argument("--use-sim-time", action="store_true", help="receive times from /clock")
    lv.add_argument("--quiet", action="store_true")
    return p


def _check_output(path: str, force: bool, is_bag: bool) -> None:
    """Refuse an existing output unless --force; with --force clear it (bags: only rosbag2 folders)."""
    if not os.path.lexists(path):
        parent = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(parent):
            raise CliError(f"output folder {parent} does not exist")
        return
    if not force:
        raise CliError(f"{path} exists already (use --force to replace it)")
    if is_bag:
        if os.path.isdir(path) and not os.path.islink(path):
            if os.listdir(path) and not os.path.isfile(os.path.join(path, "metadata.yaml")):
                raise CliError(f"{path} is a non-empty folder that is not a rosbag2 folder; not replacing it")
        elif os.path.isfile(path) or os.path.islink(path):
            raise CliError(f"{path} is a file, not a rosbag2 folder; not replacing it")
    elif os.path.isdir(path):
        raise CliError(f"{path} is a folder, expected a CSV file path")


def _replace_bag(path: str, write) -> None:
    """Write a bag to a fresh name, then swap it in for an existing one (keeps the old on failure)."""
    if not os.path.exists(path):
        write(path)
        return
    new = path.rstrip("/") + ".new-%d" % os.getpid()
    write(new)
    old = path.rstrip("/") + ".old-%d" % os.getpid()
    os.rename(path, old)
    os.rename(new, path)
    shutil.rmtree(old, ignore_errors=True)


def _to_csv(args) -> int:
    from ..recording.rosbag_io import read_rosbag

    _check_output(args.out_csv, args.force, is_bag=False)
    rec = read_rosbag(args.bag_dir, min_duration_s=args.min_duration)
    write_recording_csv(rec, args.out_csv)
    print(f"wrote {args.out_csv}: {rec.n} samples, {rec.duration:.6g} s, columns {','.join(rec.columns)}")
    return 0


def _to_bag(args) -> int:
    from ..recording.rosbag_io import write_rosbag

    if os.path.isdir(args.in_csv):
        raise CliError(f"{args.in_csv} is a folder; to-bag takes a recording CSV")
    _check_output(args.out_bag_dir, args.force, is_bag=True)
    rec = read_recording(args.in_csv, min_duration_s=args.min_duration)
    _replace_bag(args.out_bag_dir, lambda p: write_rosbag(rec, p, storage=args.storage))
    print(f"wrote {args.out_bag_dir}: {rec.n} samples, {rec.duration:.6g} s")
    return 0


# ----------------------------------------------------------------------------- live

def _live(args) -> int:
    from ..recording import rosbag_io
    from .. import topics

    fmt = args.format or ("csv" if args.out.lower().endswith(".csv") else "bag")
    if args.duration is not None and not args.duration > 0:
        raise CliError(f"--duration must be > 0, got {args.duration:g}")
    _check_output(args.out, args.force, is_bag=(fmt == "bag"))

    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import FluidPressure, JointState
    from std_msgs.msg import Float64, Float64MultiArray

    stop = {"flag": False, "why": "duration"}

    def on_signal(signum, _frame):
        stop["flag"] = True
        stop["why"] = signal.Signals(signum).name

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    received: list[tuple[str, str, int, bytes]] = []
    rclpy.init(args=args.ros_argv, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node("hydraulic_record", namespace=topics.DEFAULT_NAMESPACE, parameter_overrides=[
            Parameter("use_sim_time", Parameter.Type.BOOL, bool(args.use_sim_time))])
        clock = node.get_clock()
        # sensor-data QoS (best effort, volatile) with a deep queue so bursts are not dropped
        sensor = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                            reliability=qos_profile_sensor_data.reliability,
                            durability=qos_profile_sensor_data.durability)
        command = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                             reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        setpoint = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.VOLATILE)  # meets every publisher (nodes/qos.py)
        subs = [
            (topics.JOINT_STATES, JointState, sensor),
            (topics.CHAMBER_1_PRESSURE, FluidPressure, sensor),
            (topics.CHAMBER_2_PRESSURE, FluidPressure, sensor),
            (topics.SUPPLY_PRESSURE, FluidPressure, sensor),
            (topics.VALVE_COMMAND, Float64, command),
            (topics.SETPOINT, Float64, setpoint),
            (topics.CONTROLLER_DIAGNOSTICS, Float64MultiArray, sensor),
        ]
        keep = []
        # receive time: the node clock (sim time with --use-sim-time); time.time_ns() is that clock
        # without an rclpy Time per message (a live 1 kHz graph sends ~5000 messages/s: the recorder
        # must keep up, or best-effort messages are lost)
        now_ns = (lambda: clock.now().nanoseconds) if args.use_sim_time else time.time_ns
        for topic, mtype, qos in subs:
            msgtype = rosbag_io.TOPIC_TYPES[topic]

            def cb(data, rel=topic, msgtype=msgtype):
                received.append((rel, msgtype, now_ns(), data))

            keep.append(node.create_subscription(mtype, topic, cb, qos, raw=True))
        names = {t: node.resolve_topic_name(t) for t, _, _ in subs}
        if not args.quiet:
            print(f"recording {', '.join(names.values())} -> {args.out} ({fmt}); Ctrl-C to stop",
                  file=sys.stderr, flush=True)
        t_end = None if args.duration is None else time.monotonic() + args.duration
        executor = EventsExecutor()  # the cheapest dispatch per message in rclpy (spun with timeouts only)
        executor.add_node(node)
        while not stop["flag"]:
            if t_end is not None and time.monotonic() >= t_end:
                break
            executor.spin_once(timeout_sec=0.05)
        # drain what is already queued, without waiting for more
        for _ in range(100000):
            n_before = len(received)
            executor.spin_once(timeout_sec=0.0)
            if len(received) == n_before:
                break
        executor.shutdown()
        node.destroy_node()
    finally:
        if rclpy.ok():
            rclpy.shutdown()
        for s, h in old.items():
            signal.signal(s, h)
    return _write_live(args, fmt, received, names)


def _write_live(args, fmt: str, received, names: dict) -> int:
    """``received``: (relative topic, msgtype, receive ns, CDR bytes); ``names``: relative -> absolute."""
    from ..recording import rosbag_io

    if not received:
        print(f"{PROG}: error: no messages received on the graph's topics; nothing written", file=sys.stderr)
        return 1
    received.sort(key=lambda m: m[2])  # stable: keeps arrival order for equal receive times
    absolute = [(names[t], mt, st, d) for t, mt, st, d in received]
    if fmt == "bag":
        _replace_bag(args.out, lambda p: rosbag_io.write_raw_bag(p, absolute, storage=args.storage))
        if not args.quiet:
            print(f"wrote {args.out}: {len(received)} messages", file=sys.stderr)
        return 0
    msgs = [(topic, stamp, rosbag_io.deserialize(data, msgtype))
            for topic, msgtype, stamp, data in received]
    try:
        rec = rosbag_io.recording_from_messages(msgs, args.out, strict=False)
    except RecordingError as exc:
        # never lose data: keep the raw messages as a bag next to the requested CSV
        raw = args.out + ".bag"
        if os.path.exists(raw):
            raw = f"{raw}-{os.getpid()}"
        rosbag_io.write_raw_bag(raw, absolute, storage=args.storage)
        print(f"{PROG}: error: cannot form a CSV recording ({exc}); {len(received)} raw messages saved to {raw}",
              file=sys.stderr)
        return 1
    write_recording_csv(rec, args.out)
    try:
        validate_recording(rec)
    except RecordingError as exc:
        print(f"{PROG}: warning: {exc}", file=sys.stderr)
    if not args.quiet:
        print(f"wrote {args.out}: {rec.n} samples, {rec.duration:.6g} s", file=sys.stderr)
    return 0


def main_impl(argv=None) -> int:
    """The command: one of to-csv, to-bag, live."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_argv = []
    if "--ros-args" in argv:  # rcl's own arguments (remaps such as __ns), after ours
        i = argv.index("--ros-args")
        argv, ros_argv = argv[:i], argv[i:]
    args = _parser().parse_args(argv)
    args.ros_argv = ["hydraulic-record", *ros_argv]
    return {"to-csv": _to_csv, "to-bag": _to_bag, "live": _live}[args.command](args)


def main(argv=None) -> int:
    """Entry point; returns the exit code (0 ok, 1 failed at run time, 2 bad input)."""
    return run_cli(main_impl, argv, prog=PROG)


if __name__ == "__main__":
    sys.exit(main())
