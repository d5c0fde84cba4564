"""setpoint: publish the piston setpoint the smc_controller consumes.

    setpoint step --target 0.07            # absolute, m
    setpoint step --amplitude 0.02         # relative to the measured position (reads /hydraulic/joint_states)
    setpoint sine --amplitude 0.02 --omega 0.5 --phase 0.785 --offset 0.05 --duration 12 [--rate 100]
    setpoint sine ... --ros-args -p use_sim_time:=true   # sample the sine on /clock (plant_sim lockstep)

Topic ``setpoint`` (relative: ``/hydraulic/setpoint`` by default, ``--ros-args
-r __ns:=/cyl2`` for another graph), std_msgs/Float64 (absolute piston
position, m), published reliable, transient local, depth 1 (the controller
subscribes reliable + volatile, which meets every publisher, and takes the last
sample of a transient-local one when it starts later: ``nodes/qos.py``).
Every start is a handshake, never a timed wait: ``step`` waits until the
controller's transient-local reader for its publisher (``qos.LatchedInput``)
is matched, publishes, waits until the controller acknowledged the sample and
exits;
``sine`` publishes ``offset + amplitude sin(omega t + phase)`` sampled at
``--rate`` Hz (t from the first sample, node clock: wall time, or simulated
time with ``use_sim_time``) for ``--duration`` s and exits; the controller
holds the last value.

``sine`` waits until the controller's transient-local trajectory reader is
matched, publishes its first samples and waits for their acknowledgement
before the sine goes on (then it logs ``sine started``: the lockstep driver
waits for that line). ``sine`` also publishes, with every sample,
``setpoint_trajectory`` (std_msgs/Float64MultiArray, reliable, transient
local, depth 64, one sample every 10 ms): ``data = [x_d, x_d', x_d'', x_d''']`` (m, m/s, m/s^2, m/s^3, the
analytic derivatives of the sine), ``layout.dim[0].label`` =
``stamp=SEC.NANOSEC``, the node-clock time the sample belongs to. The
controller extrapolates it to each sensor sample while it is fresh and so
tracks with the analytic derivatives, as the in-process simulation does; a
plain Float64 setpoint (``step``, ``ros2 topic pub``) is held with
derivatives 0. ``--no-trajectory`` publishes the Float64 samples only.

A plain step also works with any default-QoS publisher, e.g.
``ros2 topic pub --once /hydraulic/setpoint std_msgs/msg/Float64 "{data: 0.07}"``.

Bad input (outside the stroke 0..L of ``config/hydraulic_ros.yaml`` or
``--stroke``, non-positive duration/amplitude/omega/rate, non-finite values)
ends with one line on stderr and exit code 2.
"""
from __future__ import annotations

import math
import sys
import time

from ..arguments import OneLineParser
from ..topics import SETPOINT_TRAJECTORY  # std_msgs/Float64MultiArray [x_d, x_d1, x_d2, x_d3]

ERR = 2
SINE_STARTED = "sine started"  # the log line once the controller acknowledged the first samples (LockstepGraph waits for it)
TRAJECTORY_STEP = 0.01  # s between setpoint_trajectory samples (the controller keeps 128: > (lead + timeout) / step)


def sine_sample(opts, t: float) -> tuple[float, float, float, float]:
    """``offset + A sin(omega t + phase)`` and its first three derivatives at t (s from the start).

    Parameters
    ----------
    opts : argparse.Namespace
        ``amplitude`` [m], ``omega`` [rad/s], ``phase`` [rad], ``offset`` [m].
    t : float
        Time since the start [s].

    Returns
    -------
    tuple of float
        (x_d [m], x_d' [m/s], x_d'' [m/s^2], x_d''' [m/s^3]).
    """
    a, w = opts.amplitude, opts.omega
    ph = w * t + opts.phase
    s, c = math.sin(ph), math.cos(ph)
    return opts.offset + a * s, a * w * c, -a * w * w * s, -a * w * w * w * c


def build_parser() -> OneLineParser:
    """Argument parser of the ``setpoint`` command (``step`` and ``sine``; positions [m], omega [rad/s], phase [rad], wait [s])."""
    ap = OneLineParser(prog="setpoint", description="Publish the piston setpoint on setpoint (m; /hydraulic/setpoint "
                       "unless --ros-args -r __ns:=/OTHER).")
    ap.add_argument("--wait", type=float, default=15.0, help="seconds to wait for a subscriber / joint state (default 15)")
    ap.add_argument("--stroke", type=float, default=None, help="stroke L in m (default: config/hydraulic_ros.yaml)")
    sub = ap.add_subparsers(dest="kind", required=True)
    st = sub.add_parser("step", help="one setpoint")
    g = st.add_mutually_exclusive_group(required=True)
    g.add_argument("--target", type=float, help="absolute setpoint, m")
    g.add_argument("--amplitude", type=float, help="step relative to the measured position, m (non-zero)")
    sn = sub.add_parser("sine", help="sampled sine")
    sn.add_argument("--amplitude", type=float, required=True, help="m, > 0")
    sn.add_argument("--omega", type=float, required=True, help="rad/s, > 0")
    sn.add_argument("--phase", type=float, default=0.0, help="rad")
    sn.add_argument("--offset", type=float, required=True, help="m")
    sn.add_argument("--duration", type=float, required=True, help="s, > 0")
    sn.add_argument("--rate", type=float, default=100.0, help="samples per second (default 100)")
    sn.add_argument("--lead", type=float, default=0.25,
                    help="publish each trajectory sample this many seconds before its stamp (default 0.25), so the "
                         "controller always holds one for the current sample even when this process runs late")
    sn.add_argument("--no-trajectory", action="store_true",
                    help=f"do not publish {SETPOINT_TRAJECTORY} (derivatives); the controller then holds each sample")
    for p in (st, sn):
        p.error = ap.error  # type: ignore[method-assign]
    return ap


def _check(opts, stroke: float) -> str | None:
    nums = {k: v for k, v in vars(opts).items() if isinstance(v, float)}
    for k, v in nums.items():
        if not math.isfinite(v):
            return f"--{k} must be finite, got {v}"
    if opts.wait <= 0:
        return f"--wait must be > 0 s, got {opts.wait:g}"
    if opts.kind == "step":
        if opts.target is not None and not 0.0 <= opts.target <= stroke:
            return f"--target {opts.target:g} m is outside the stroke 0..{stroke:g} m"
        if opts.amplitude is not None and opts.amplitude == 0.0:
            return "--amplitude must be non-zero"
        return None
    for k in ("amplitude", "omega", "duration", "rate"):
        if getattr(opts, k) <= 0:
            return f"--{k} must be > 0, got {getattr(opts, k):g}"
    if not 0.0 <= opts.lead <= 1.0:
        return f"--lead must be 0..1 s, got {opts.lead:g}"
    lo, hi = opts.offset - opts.amplitude, opts.offset + opts.amplitude
    if lo < 0.0 or hi > stroke:
        return f"sine {lo:g}..{hi:g} m (offset +- amplitude) leaves the stroke 0..{stroke:g} m"
    return None


def main(args=None) -> int:
    """Entry point of the ``setpoint`` command; returns the exit code."""
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv if args is None else ["setpoint", *args])
    ros_argv = argv
    try:
        opts = build_parser().parse_args(remove_ros_args(argv)[1:])
    except SystemExit as exc:
        return int(exc.code or 0)
    stroke = opts.stroke
    if stroke is None:
        from ..model.parameters import ParameterError, load_parameters

        try:
            stroke = load_parameters()["stroke"]
        except ParameterError as exc:
            print(f"setpoint: error: {exc}", file=sys.stderr)
            return ERR
    reason = _check(opts, stroke)
    if reason:
        print(f"setpoint: error: {reason}", file=sys.stderr)
        return ERR
    return _run(opts, stroke, ros_argv)


def _run(opts, stroke: float, ros_argv) -> int:
    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.task import Future
    from rosgraph_msgs.msg import Clock as ClockMsg
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, Float64MultiArray

    from .. import topics
    from ..topics import stamp_label
    from .cdr import serialize_float64_multiarray
    from .messages import float_to_stamp, parse_joint_state, stamp_to_float
    from .qos import CLOCK_QOS, SENSOR_QOS, SETPOINT_LATCHED_QOS, TRAJECTORY_LATCHED_QOS, reader_matched

    try:
        rclpy.init(args=ros_argv)
    except Exception as exc:  # noqa: BLE001
        print(f"setpoint: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return ERR
    node = rclpy.create_node("setpoint", namespace=topics.DEFAULT_NAMESPACE)
    ex = EventsExecutor()
    ex.add_node(node)
    pub = node.create_publisher(Float64, topics.SETPOINT, SETPOINT_LATCHED_QOS)
    code = 0

    def spin_until(pred, timeout):
        end = time.monotonic() + timeout
        while not pred() and time.monotonic() < end and rclpy.ok():
            ex.spin_until_future_complete(Future(), timeout_sec=0.005)
        return pred()

    try:
        def controller_reader(p, durability=None) -> bool:
            return reader_matched(node, p, durability=durability)

        if not spin_until(lambda: controller_reader(pub), opts.wait):
            print(f"setpoint: error: no subscriber on {pub.topic_name} within {opts.wait:g} s (is smc_controller running?)",
                  file=sys.stderr)
            return ERR
        latched = SETPOINT_LATCHED_QOS.durability
        if opts.kind == "step":
            target = opts.target
            if target is None:
                pos = []
                node.create_subscription(JointState, topics.JOINT_STATES, lambda m: pos.append(parse_joint_state(m)[1]), SENSOR_QOS)
                if not spin_until(lambda: bool(pos), opts.wait):
                    print(f"setpoint: error: no {node.resolve_topic_name(topics.JOINT_STATES)} within {opts.wait:g} s to take "
                          "--amplitude from",
                          file=sys.stderr)
                    return ERR
                target = pos[-1] + opts.amplitude
                if not 0.0 <= target <= stroke:
                    print(f"setpoint: error: x_p {pos[-1]:g} + amplitude {opts.amplitude:g} = {target:g} m is outside the "
                          f"stroke 0..{stroke:g} m", file=sys.stderr)
                    return ERR
            # the handshake: the controller's transient-local reader for this publisher (qos.LatchedInput) is
            # matched before the sample exists, so it gets the sample whatever the order of discovery; the
            # acknowledgement then says it has it
            if not (spin_until(lambda: controller_reader(pub, latched), opts.wait) and (pub.publish(
                    Float64(data=float(target))) or True) and pub.wait_for_all_acked(Duration(seconds=opts.wait))):
                print(f"setpoint: error: smc_controller did not acknowledge the setpoint within {opts.wait:g} s",
                      file=sys.stderr)
                return ERR
            node.get_logger().info(f"setpoint {target:g} m published and acknowledged")
            return 0
        # sine
        sim = bool(node.get_parameter("use_sim_time").value)
        state = {"t0": None, "next": 0.0, "done": False, "n": 0, "tau_j": -1, "failed": False}
        period = 1.0 / opts.rate
        tpub = None
        if not opts.no_trajectory:
            tpub = node.create_publisher(Float64MultiArray, SETPOINT_TRAJECTORY, TRAJECTORY_LATCHED_QOS)
        # the start handshake: the controller's transient-local reader is matched before the first sample
        # exists (the trajectory: its permanent one; the Float64 alone: qos.LatchedInput's); the first tick
        # publishes the first samples and waits for their acknowledgement (tick below)
        handshake = tpub if tpub is not None else pub
        if not spin_until(lambda: controller_reader(handshake, latched), opts.wait):
            print(f"setpoint: error: smc_controller's transient-local reader of {handshake.topic_name} did not appear "
                  f"within {opts.wait:g} s", file=sys.stderr)
            return ERR
        # realtime: stamp = node clock (system time, as the sensor stamps); t from time.monotonic()
        wall_offset = time.time() - time.monotonic()

        def tick(now: float):
            if state["done"]:
                return
            if state["t0"] is None:
                state["t0"] = now
            t = now - state["t0"]
            if t + 1e-9 < state["next"]:
                return
            if t > opts.duration + 1e-9:
                state["done"] = True
                return
            x = sine_sample(opts, t)[0]
            if tpub is not None:  # first: the controller holds the Float64 only when no trajectory sample is in
                # the samples on the grid lead + j TRAJECTORY_STEP up to t + lead (at the start also 0 .. lead in
                # eighths, so no sample is more than lead / 8 from the one before it): the controller extrapolates
                # the newest sample stamped at or before each sensor sample, which is then always in already.
                # Every grid sample up to t + lead, not one per tick: ticks this process skipped (starved on a busy
                # machine, a lost /clock) would leave the controller extrapolating 10x further (measured 5e-9 m)
                j_end = math.floor((t + 1e-9) / TRAJECTORY_STEP)
                taus = [opts.lead + j * TRAJECTORY_STEP for j in range(state["tau_j"] + 1, j_end + 1)]
                if state["n"] == 0 and opts.lead > 0:
                    taus = [opts.lead * i / 8.0 for i in range(8)] + taus
                state["tau_j"] = max(state["tau_j"], j_end)
                t_abs0 = (now if sim else now + wall_offset) - t  # the stamp of t = 0
                for tau in taus:
                    if tau > opts.duration + 1e-9:
                        continue
                    st = float_to_stamp(t_abs0 + tau)
                    tpub.publish(serialize_float64_multiarray(sine_sample(opts, tau), stamp_label(st.sec, st.nanosec)))
            pub.publish(Float64(data=x))
            if state["n"] == 0:
                if not handshake.wait_for_all_acked(Duration(seconds=opts.wait)):
                    state["failed"] = state["done"] = True
                    return
                node.get_logger().info(f"{SINE_STARTED} at t = {now:.6f} s ({'simulated' if sim else 'monotonic'}): "
                                       f"smc_controller acknowledged the first samples")
            state["n"] += 1
            state["next"] = (math.floor(t / period + 1e-6) + 1) * period

        if sim:
            # sample on every /clock message (plant_sim lockstep: every clock_period of simulated time);
            # best effort as /clock is published: a lost tick is made up at the next (the trajectory grid)
            node.create_subscription(ClockMsg, topics.CLOCK, lambda m: tick(stamp_to_float(m.clock)), CLOCK_QOS)
        else:
            node.create_timer(period, lambda: tick(time.monotonic()))
        if not spin_until(lambda: state["done"], opts.duration + 3600.0 if sim else opts.duration + opts.wait):
            return ERR
        if state["failed"]:
            print(f"setpoint: error: smc_controller did not acknowledge the first samples within {opts.wait:g} s",
                  file=sys.stderr)
            return ERR
        pub.wait_for_all_acked(Duration(seconds=2.0))
        if tpub is not None:
            tpub.wait_for_all_acked(Duration(seconds=2.0))
        node.get_logger().info(f"sine done: {state['n']} setpoints")
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    finally:
        try:
            ex.shutdown()
            node.destroy_node()
        except Exception:  # noqa: BLE001
            pass
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
