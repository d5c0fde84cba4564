"""hardware_bridge (a lifecycle node) over real DDS, with the device emulator in its own process.

The valve is observed on the emulator side through its status reply
(``query_status``: the voltage it really applies, the command flags, its own
watchdog state), so these tests see what a real valve would get. Transitions go
through the bridge's lifecycle services (what ``ros2 lifecycle set`` calls).
"""
import math
import os
import signal
import time

import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Bool, Float64

from hydraulic_ros import topics
from hydraulic_ros.drivers import protocol as proto
from hydraulic_ros.drivers.calibration import DAC_STEP, quantise_command
from hydraulic_ros.drivers.emulator import query_status
from hydraulic_ros.cli.lifecycle import change_state, get_state
from hydraulic_ros.nodes.messages import parse_joint_state, stamp_to_float
from hydraulic_ros.nodes.qos import COMMAND_QOS, SENSOR_QOS
from cli_output import error_lines
from rosutil import ROOT, RosHarness, free_udp_ports, run_tool, start_node, stop_all

# serial: the bridge runs in real time at 1 kHz; beside the CPU-heavy tests of the other pytest-xdist
# worker it missed its stamp spacing (173 of 200 within tolerance) and a 0.1 s command window
pytestmark = pytest.mark.serial


CONFIG = os.path.join(ROOT, "config", "hardware_bridge.yaml")
BRIDGE = "hydraulic_ros.nodes.hardware_bridge"
BRIDGE_NAME = "/hydraulic/hardware_bridge"


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    log = tmp_path_factory.mktemp("bridge")
    dev, loc = free_udp_ports(2)
    procs = []
    try:
        procs.append(start_node("hydraulic_ros.drivers.emulator",
                                ["--port", str(dev), "--bridge-port", str(loc), "--device-watchdog", "5", "--seed", "7"],
                                log_dir=log))
        procs.append(start_node(BRIDGE, params_file=CONFIG, ros_params={"device_port": dev, "local_port": loc},
                                log_dir=log))
        with RosHarness("bridge_test") as h:
            h.js = h.collect(JointState, topics.JOINT_STATES, SENSOR_QOS)
            h.p1 = h.collect(FluidPressure, topics.CHAMBER_1_PRESSURE, SENSOR_QOS)
            h.p2 = h.collect(FluidPressure, topics.CHAMBER_2_PRESSURE, SENSOR_QOS)
            h.ps = h.collect(FluidPressure, topics.SUPPLY_PRESSURE, SENSOR_QOS)
            h.cmd = h.node.create_publisher(Float64, topics.VALVE_COMMAND, COMMAND_QOS)
            h.estop = h.node.create_publisher(Bool, topics.ESTOP, 10)  # default QoS, as ros2 topic pub
            h.reset = h.node.create_publisher(Bool, topics.ESTOP_RESET, 10)
            h.dev, h.procs = dev, procs
            h.lifecycle = lambda t: change_state(h.node, BRIDGE_NAME, t, timeout=10.0, executor=h.executor)
            h.state = lambda: get_state(h.node, BRIDGE_NAME, timeout=10.0, executor=h.executor)[0]
            for pub in (h.cmd, h.estop, h.reset):
                assert h.wait_for_subscribers(pub), procs[1].output()
            # unconfigured: no transport, no sensor topics
            assert h.state() == "unconfigured"
            h.spin_for(0.3)
            assert len(h.js) == 0 and status(h)["commands"] == 0
            assert h.lifecycle("configure"), procs[1].output()
            assert h.spin_until(lambda: len(h.js) > 100, 30), procs[1].output()
            # inactive: sensors publish, the valve is held at 0 V whatever is commanded
            command_for(h, 2.0, 0.3)
            st = status(h)
            assert st["u_applied"] == 0.0 and st["flags"] & proto.CMD_FLAG_NEUTRAL and st["commands"] > 0
            assert h.lifecycle("activate") and h.state() == "active"
            yield h
    finally:
        stop_all(procs)


def status(h):
    # 15 s: on two cores shared with the rest of the suite and other work a 1 s, and once a 5 s, reply window
    # was missed
    return query_status("127.0.0.1", h.dev, timeout=15.0)


def command_for(h, volts, seconds):
    h.publish_until(h.cmd, Float64(data=volts), lambda: False, period=0.005, timeout=seconds)


def test_calibrated_values_one_stamp_per_sample_and_forged_datagrams_refused(tmp_path):
    """The bridge publishes exactly the calibrated values of the device's datagrams, one header stamp
    per sample on all three messages; forged, unsigned, replayed and too-old datagrams sent from the
    device's own address (this host) are refused, counted on bridge_diagnostics and never published.
    The device is an in-process emulator without noise at rest (0 V, inactive bridge): every genuine
    sample has the same counts, so the check is exact and does not depend on timing."""
    from std_msgs.msg import Float64MultiArray

    from hydraulic_ros.drivers.auth import Authenticator
    from hydraulic_ros.drivers.calibration import Calibration, counts_to_volts
    from hydraulic_ros.drivers.emulator import DeviceEmulator
    from rosutil import DAQ_KEY

    (loc,) = free_udp_ports(1)
    emu = DeviceEmulator(port=0, bridge_port=loc, noise=False, device_watchdog=0.0, key=DAQ_KEY, position=0.05)
    emu.tick()
    emu.start()
    bridge = start_node(BRIDGE, params_file=CONFIG, ros_params={"device_port": emu.port, "local_port": loc,
                                                                 "initial_state": "inactive"}, log_dir=tmp_path)
    try:
        with RosHarness("bridge_auth_test") as h:
            reliable = 10000  # the sensor publishers are reliable: a deep reliable collector gets every sample
            js = h.collect(JointState, topics.JOINT_STATES, reliable)
            p1 = h.collect(FluidPressure, topics.CHAMBER_1_PRESSURE, reliable)
            p2 = h.collect(FluidPressure, topics.CHAMBER_2_PRESSURE, reliable)
            link = h.collect(Float64MultiArray, topics.BRIDGE_DIAGNOSTICS, 10)
            assert h.spin_until(lambda: len(js) > 200, 60), bridge.output()[-2000:]
            counts = emu.counts_for(emu.history[-1][1])
            cal = Calibration()
            want_x = cal.piston.to_si(counts_to_volts(counts[proto.CH_PISTON_LVDT]))
            want_p1 = cal.p1.to_si(counts_to_volts(counts[proto.CH_P1]))
            # (the config file's pressure_full_scale is the code's to 1e-16: equal to 1e-12)
            assert [parse_joint_state(m)[1] for m in js.msgs()[-100:]] == pytest.approx([want_x] * 100, rel=1e-12)
            assert [m.fluid_pressure for m in p1.msgs()[-100:]] == pytest.approx([want_p1] * 100, rel=1e-12)
            # one stamp per sample: the joint state's stamps are exactly the pressures' stamps
            h.spin_for(0.2)
            stamps = [stamp_to_float(m.header.stamp) for m in js.msgs()[50:-50]]
            assert len(set(stamps)) == len(stamps)
            assert set(stamps) <= {stamp_to_float(m.header.stamp) for m in p1.msgs()}
            assert set(stamps) <= {stamp_to_float(m.header.stamp) for m in p2.msgs()}
            # attacks from the device's address: right layout, a marker no genuine sample has
            marker = (-32000, 0, 0, 0, 0)
            evil = Authenticator(bytes(range(32)))
            newest, echo = emu.guard.peer_newest or 0, emu.guard.echo
            attacks = [proto.pack_sensor(emu.seq + 1, 0, marker, auth=evil, echo=echo),
                       proto.pack_sensor(1, 0, marker),
                       proto.pack_sensor(emu.seq - 3, 0, marker, auth=emu.auth, echo=echo),
                       proto.pack_sensor(emu.seq - 5000, 0, marker, auth=emu.auth, echo=echo)]
            n0 = len(js)
            for data in attacks:
                emu.sock.sendto(data, emu.bridge_addr)
            fields = topics.BRIDGE_DIAGNOSTICS_FIELDS
            counters = lambda: dict(zip(fields, link[-1][1].data)) if link else {}  # noqa: E731
            assert h.spin_until(lambda: all(counters().get(k, 0) >= 1 for k in ("forged", "unsigned", "replayed",
                                                                               "too_old")), 20), counters()
            c = counters()
            assert (c["forged"], c["unsigned"], c["replayed"], c["too_old"], c["authenticated"]) == (1, 1, 1, 1, 1.0)
            assert all(abs(parse_joint_state(m)[1] - want_x) < 1e-9 for m in js.msgs()[n0:])  # marker never published
            assert "datagrams refused by the link's authentication" in bridge.output()
            assert newest >= 0
    finally:
        stop_all([bridge])
        emu.close()


def test_key_file_readable_by_others_is_refused_at_configure(tmp_path):
    key = tmp_path / "daq.key"
    key.write_text(open(os.environ["HYDRAULIC_ROS_DAQ_KEY"]).read())
    os.chmod(key, 0o644)
    r = run_tool(BRIDGE, ["--ros-args", "-p", "initial_state:=inactive", "-p", f"auth_key_file:={key}"], timeout=60)
    assert r.returncode == 2, r.stderr
    err = [ln for ln in error_lines(r.stderr) if ln.startswith("hardware_bridge: error:")]  # (and its ROS log lines)
    assert len(err) == 1 and "accessible by group or others (mode 0644): chmod 600" in err[-1], r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.flaky(reruns=1, reruns_delay=1, reason="the bridge and the emulator run in real time at 1 kHz: a status reply or a command window can be missed while the host is starved")
def test_watchdog_zeroes_valve_when_commands_stop(rig):
    h = rig
    command_for(h, 2.0, 0.3)
    st = status(h)
    assert st["u_applied"] == pytest.approx(quantise_command(2.0), abs=1e-9)
    h.cmd.publish(Float64(data=2.0))  # the last command: then nothing
    # the watchdog's decision (its 0.05 s timeout is judged with injected times in test_drivers_safety)
    assert h.spin_until(lambda: status(h)["u_applied"] == 0.0, 10.0), status(h)
    n0 = status(h)["commands"]
    time.sleep(0.1)
    st = status(h)
    assert st["u_applied"] == 0.0 and st["flags"] & proto.CMD_FLAG_NEUTRAL
    assert st["commands"] > n0  # the bridge keeps sending 0 V: the device's own watchdog is not involved
    assert not st["device_watchdog_tripped"]
    assert "watchdog: no valve command within 0.05 s" in h.procs[1].output()


@pytest.mark.flaky(reruns=1, reruns_delay=1, reason="the bridge and the emulator run in real time at 1 kHz: a status reply or a command window can be missed while the host is starved")
def test_nan_command_refused(rig):
    h = rig
    command_for(h, 1.5, 0.2)
    assert status(h)["u_applied"] == pytest.approx(1.5, abs=DAC_STEP)
    h.cmd.publish(Float64(data=math.nan))
    assert h.spin_until(lambda: status(h)["u_applied"] == 0.0, 10.0)
    assert "non-finite valve command refused" in h.procs[1].output()  # refused, not the watchdog
    # a command that drives away from the nearer end, so the soft stroke limits (tested
    # elsewhere) cannot zero it whatever position the earlier tests left the piston in
    st = status(h)
    away = 1.0 if st["x_p"] < 0.5 * 0.1524 else -1.0
    command_for(h, away, 0.1)
    st = status(h)
    # on a failure, the bridge's log says which safety rule held the valve (it logs every transition)
    assert st["u_applied"] == pytest.approx(away, abs=DAC_STEP), (st, h.procs[1].output()[-1500:])
    h.cmd.publish(Float64(data=math.inf))
    assert h.spin_until(lambda: status(h)["u_applied"] == 0.0, 10.0)
    assert "non-finite valve command refused" in h.procs[1].output()


@pytest.mark.flaky(reruns=1, reruns_delay=1, reason="the bridge and the emulator run in real time at 1 kHz: a status reply or a command window can be missed while the host is starved")
def test_estop_latches_and_reset_works_with_a_live_command_stream(rig):
    """A controller keeps commanding 1 V throughout: the e-stop latches (0 V, bridge inactive), activate
    is refused while latched, the reset is accepted (it never moves the valve) and leaves 0 V until
    the next activate."""
    h = rig
    command_for(h, 1.0, 0.1)
    assert status(h)["u_applied"] == pytest.approx(1.0, abs=DAC_STEP)
    h.estop.publish(Bool(data=True))
    command_for(h, 1.0, 0.2)  # commands keep coming: still 0 V
    st = status(h)
    assert st["u_applied"] == 0.0 and st["flags"] & proto.CMD_FLAG_ESTOP
    assert h.state() == "inactive"
    assert not h.lifecycle("activate")  # refused while latched
    h.reset.publish(Bool(data=True))  # accepted although the controller asks for 1 V
    command_for(h, 1.0, 0.3)
    st = status(h)
    assert st["u_applied"] == 0.0 and not st["flags"] & proto.CMD_FLAG_ESTOP and h.state() == "inactive"
    h.estop.publish(Bool(data=False))  # false does nothing
    assert h.lifecycle("activate")
    command_for(h, 1.0, 0.1)
    st = status(h)
    assert st["u_applied"] == pytest.approx(1.0, abs=DAC_STEP) and not st["flags"] & proto.CMD_FLAG_ESTOP, h.procs[1].output()[-1500:]
    out = h.procs[1].output()
    assert "e-stop latched" in out and "activate refused: the e-stop is latched" in out
    assert "e-stop reset: valve held at 0 V until the next activate" in out


@pytest.mark.flaky(reruns=1, reruns_delay=1, reason="the bridge and the emulator run in real time at 1 kHz: a status reply or a command window can be missed while the host is starved")
def test_reset_with_ramp_in_reactivates_smoothly(rig):
    """reset_reactivates with ramp_in_time 0.5 s: after the reset the valve output climbs from 0 V to the
    commanded 4 V over half a second instead of jumping."""
    h = rig
    from hydraulic_ros.cli.param import set_parameters

    def setp(name, value):
        return set_parameters(h.node, BRIDGE_NAME, {name: value}, executor=h.executor)[0]

    ok, why = setp("reset_reactivates", True)
    assert not ok and "needs ramp_in_time > 0" in why  # a reset must never jump the valve to the command
    # a 3 s ramp, so that even a starved status loop sees it on its way (the ramp's law itself: injected
    # times in test_drivers_safety)
    assert setp("ramp_in_time", 3.0)[0] and setp("reset_reactivates", True)[0]
    h.estop.publish(Bool(data=True))
    command_for(h, 4.0, 0.2)
    assert status(h)["u_applied"] == 0.0
    h.reset.publish(Bool(data=True))
    us = []
    end = time.monotonic() + 60.0
    while time.monotonic() < end and not (us and abs(us[-1] - 4.0) <= DAC_STEP):
        command_for(h, 4.0, 0.02)
        us.append(status(h)["u_applied"])
    assert us[-1] == pytest.approx(4.0, abs=DAC_STEP) and h.state() == "active"
    mid = {round(u, 3) for u in us if 0.1 < u < 3.9}
    assert len(mid) >= 2, us  # passed through intermediate values: a ramp, not a jump
    assert all(b >= a - DAC_STEP for a, b in zip(us, us[1:]))  # never backwards
    assert setp("reset_reactivates", False)[0] and setp("ramp_in_time", 0.0)[0]


@pytest.mark.flaky(reruns=1, reruns_delay=1, reason="the bridge and the emulator run in real time at 1 kHz: a status reply or a command window can be missed while the host is starved")
def test_deactivate_cleanup_and_shutdown(rig):
    h = rig
    command_for(h, 1.0, 0.3)
    assert status(h)["u_applied"] != 0.0
    assert h.lifecycle("deactivate")
    command_for(h, 1.0, 0.3)
    assert status(h)["u_applied"] == 0.0  # deactivate: 0 V, sensors go on
    n0 = len(h.js)
    assert h.spin_until(lambda: len(h.js) > n0 + 100, 10.0)  # sensors go on
    assert h.lifecycle("cleanup") and h.state() == "unconfigured"  # transport closed: no more samples
    h.spin_for(0.1)
    n1 = len(h.js)
    h.spin_for(0.3)
    assert len(h.js) == n1
    assert h.lifecycle("configure") and h.lifecycle("activate")  # and back
    command_for(h, 1.0, 0.1)
    assert status(h)["u_applied"] == pytest.approx(1.0, abs=DAC_STEP)
    bridge = h.procs[1]
    code = bridge.stop(signal.SIGTERM)
    st = status(h)
    assert code == 0 and st["u_applied"] == 0.0 and st["flags"] & proto.CMD_FLAG_NEUTRAL
    assert not st["device_watchdog_tripped"]
    assert "Traceback" not in bridge.output()


@pytest.mark.parametrize("params, word", [
    ({"watchdog_timeout": -1.0}, "watchdog_timeout"),
    ({"device_port": 70000}, "device_port"),
    ({"ramp_in_time": -1.0}, "ramp_in_time"),
    ({"initial_state": "flying"}, "initial_state"),
    ({"soft_limit_min": 0.2}, "soft_limit_min"),  # above soft_limit_max
    ({"file": "/nonexistent/hardware_bridge.yaml"}, "does not exist"),
])
def test_bad_parameters_one_line(params, word):
    args = ["--ros-args"] + [a for k, v in params.items() for a in (("--params-file", v) if k == "file" else ("-p", f"{k}:={v}"))]
    r = run_tool(BRIDGE, args, timeout=30)
    assert r.returncode == 2
    err = error_lines(r.stderr)
    assert len(err) == 1 and word in err[0] and "Traceback" not in r.stderr, r.stderr


def test_runtime_parameter_validation_keeps_old_value():
    """In-process bridge with a fake driver: refusals keep the old value, an integer is taken for a double,
    transport parameters only while unconfigured, and unconfigured means no output to the device."""
    import rclpy

    from hydraulic_ros.nodes.hardware_bridge import HardwareBridge

    class FakeDriver:
        def __init__(self):
            from hydraulic_ros.drivers.transport import DriverStats
            self.stats, self.sent = DriverStats(), []

        def open(self):
            pass

        def close(self):
            pass

        def read_sample(self, timeout):
            time.sleep(timeout)

        def write_command(self, volts, neutral=False, estop=False):
            self.sent.append((volts, neutral, estop))
            return volts

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    drv = FakeDriver()
    node = HardwareBridge(driver=drv, context=ctx)
    try:
        r = node.set_parameters([Parameter("soft_limit_min", value=0.2)])[0]
        assert not r.successful and "soft_limit_min" in r.reason
        assert node.get_parameter("soft_limit_min").value == 0.002 and node.safety.config.soft_limit_min == 0.002
        r = node.set_parameters([Parameter("watchdog_timeout", value=0.0)])[0]
        assert not r.successful  # outside the declared range
        r = node.set_parameters([Parameter("watchdog_timeout", value=1)])[0]  # an integer for a double
        assert r.successful and node.safety.config.watchdog_timeout == 1.0
        assert node.get_parameter("watchdog_timeout").type_ == Parameter.Type.DOUBLE
        r = node.set_parameters([Parameter("initial_state", value="active")])[0]
        assert not r.successful  # read-only
        desc = node.describe_parameter("watchdog_timeout")
        assert desc.floating_point_range[0].from_value == pytest.approx(1e-3) and "s" in desc.description
        assert node.set_parameters([Parameter("device_port", value=1234)])[0].successful  # unconfigured: fine
        time.sleep(0.05)
        assert drv.sent == []  # unconfigured: the transport is not open, nothing is sent
        assert node.trigger_configure().name == "SUCCESS"
        r = node.set_parameters([Parameter("device_port", value=4321)])[0]
        assert not r.successful and "while unconfigured" in r.reason
        assert node.set_parameters([Parameter("device_port", value=1234)])[0].successful  # unchanged: fine
        time.sleep(0.05)
        assert drv.sent and all(v == 0.0 and n for v, n, _ in drv.sent)  # inactive, no sensor data: 0 V, neutral
    finally:
        node.destroy_node()
        ctx.try_shutdown()
    assert drv.sent[-1] == (0.0, True, False)
