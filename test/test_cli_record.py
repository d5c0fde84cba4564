"""``hydraulic-record`` CLI: conversions, exit codes, live recording over DDS (design: docs/guide/recordings.md)."""
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from hydraulic_ros.cli.record import main


def _own_domain() -> int:
    """A domain of its own: 25 from this worker's rosutil domain (workers are 50 apart)."""
    from rosutil import DOMAIN_ID

    return 1 + (DOMAIN_ID + 24) % 200
from hydraulic_ros.recording import Recording, read_recording, write_recording_csv

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
N = 100


def _rec():
    t = np.arange(N) * 1e-3
    return Recording(t=t, u=np.sin(t * 30), x_v=np.sin(t * 30) * 0.98, x_p=0.05 + 0.01 * t,
                     p1=5e5 + 1e4 * np.cos(t), p2=6e5 - 1e4 * np.cos(t))


@pytest.fixture
def csv_file(tmp_path):
    p = tmp_path / "in.csv"
    write_recording_csv(_rec(), p)
    return p


def test_to_bag_and_back(csv_file, tmp_path, capsys):
    bag, out = tmp_path / "bag", tmp_path / "out.csv"
    assert main(["to-bag", str(csv_file), str(bag)]) == 0
    assert (bag / "metadata.yaml").is_file()
    assert main(["to-csv", str(bag), str(out)]) == 0
    a, b = read_recording(csv_file), read_recording(out)
    np.testing.assert_allclose(b.t, a.t, atol=1e-9, rtol=0)
    np.testing.assert_array_equal(b.p1, a.p1)
    np.testing.assert_array_equal(b.u, a.u)
    assert "wrote" in capsys.readouterr().out


def test_existing_output_needs_force(csv_file, tmp_path, capsys):
    out = tmp_path / "out.csv"
    out.write_text("keep me\n")
    bag = tmp_path / "bag"
    assert main(["to-bag", str(csv_file), str(bag)]) == 0
    capsys.readouterr()
    assert main(["to-csv", str(bag), str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "exists already (use --force" in err
    assert out.read_text() == "keep me\n"
    assert main(["to-csv", str(bag), str(out), "--force"]) == 0
    assert read_recording(out).n == N
    # a bag output is replaced only with --force, and only if it is a bag
    assert main(["to-bag", str(csv_file), str(bag)]) == 2
    assert main(["to-bag", str(csv_file), str(bag), "--force"]) == 0
    assert read_recording(bag).n == N
    other = tmp_path / "notabag"
    other.mkdir()
    (other / "precious.txt").write_text("x")
    assert main(["to-bag", str(csv_file), str(other), "--force"]) == 2
    assert os.listdir(other) == ["precious.txt"]


def test_bad_input_exit_2_nothing_written(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,u,x_v,xp,p1,p2\n0,0,0,0,0,0\n")
    assert main(["to-bag", str(bad), str(tmp_path / "bag")]) == 2
    err = capsys.readouterr().err
    assert err == f"hydraulic-record: error: column 'x_p' missing in {bad} (found 'xp'; did you mean it?)\n"
    assert not (tmp_path / "bag").exists()
    assert main(["to-csv", str(tmp_path / "nobag"), str(tmp_path / "o.csv")]) == 2
    assert "bag folder not found" in capsys.readouterr().err
    assert not (tmp_path / "o.csv").exists()
    assert main(["to-csv", str(tmp_path), str(tmp_path / "o.csv")]) == 2  # folder without metadata.yaml
    assert not (tmp_path / "o.csv").exists()
    assert sorted(os.listdir(tmp_path)) == ["bad.csv"]


def test_min_duration(csv_file, tmp_path, capsys):
    assert main(["to-bag", str(csv_file), str(tmp_path / "bag"), "--min-duration", "5"]) == 2
    assert "too short" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["--bogus"], ["to-csv", "a"], ["live", "x", "--format", "xml"], [],
                                  ["to-csv", "a", "b", "--nope"]])
def test_usage_errors_one_line(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("hydraulic-record") and err.count("\n") == 1


def test_live_refuses_existing_output(tmp_path, capsys):
    out = tmp_path / "o.csv"
    out.write_text("x\n")
    assert main(["live", str(out), "--duration", "1"]) == 2
    assert "exists already" in capsys.readouterr().err and out.read_text() == "x\n"


PUBLISHER = textwrap.dedent("""
    import time, rclpy
    from rclpy.qos import qos_profile_sensor_data, QoSProfile, DurabilityPolicy, ReliabilityPolicy
    from sensor_msgs.msg import JointState, FluidPressure
    from std_msgs.msg import Float64
    from builtin_interfaces.msg import Time
    rclpy.init()
    n = rclpy.create_node("fake_rig")
    js = n.create_publisher(JointState, "/hydraulic/joint_states", qos_profile_sensor_data)
    p1 = n.create_publisher(FluidPressure, "/hydraulic/chamber_1/pressure", qos_profile_sensor_data)
    p2 = n.create_publisher(FluidPressure, "/hydraulic/chamber_2/pressure", qos_profile_sensor_data)
    cmd = n.create_publisher(Float64, "/hydraulic/valve_command", 10)
    sp = n.create_publisher(Float64, "/hydraulic/setpoint", 10)  # default QoS, as ros2 topic pub
    deadline = time.time() + 8
    while time.time() < deadline and (js.get_subscription_count() == 0 or cmd.get_subscription_count() == 0
                                      or p2.get_subscription_count() == 0 or sp.get_subscription_count() == 0):
        time.sleep(0.05)
    time.sleep(0.3)
    sp.publish(Float64(data=0.07))
    for k in range(300):
        ns = 1_000_000_000 + k * 5_000_000
        st = Time(sec=ns // 10**9, nanosec=ns % 10**9)
        m = JointState(name=["piston", "spool"], position=[0.05 + 1e-5 * k, 0.01 * k],
                       velocity=[0.0, 0.0], effort=[0.0, 0.0])
        m.header.stamp = st
        js.publish(m)
        for pub, base in ((p1, 5e5), (p2, 6e5)):
            f = FluidPressure(fluid_pressure=base + k, variance=0.0)
            f.header.stamp = st
            pub.publish(f)
        cmd.publish(Float64(data=float(k % 7)))
        time.sleep(0.002)
    time.sleep(0.5)
    print("published", flush=True)
    n.destroy_node()
    rclpy.shutdown()
""")


def test_live_records_until_sigterm(tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(_own_domain()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = tmp_path / "live.csv"
    rec_proc = subprocess.Popen([sys.executable, "-m", "hydraulic_ros.cli.record", "live", str(out), "--quiet"],
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pub = subprocess.run([sys.executable, "-c", PUBLISHER], env=env, capture_output=True, text=True, timeout=90)
        assert "published" in pub.stdout, pub.stderr
        rec_proc.send_signal(signal.SIGTERM)
        _, err = rec_proc.communicate(timeout=10)
    finally:
        if rec_proc.poll() is None:
            rec_proc.kill()
    assert rec_proc.returncode == 0, err
    rec = read_recording(out)  # uniform stamps from the publisher: passes full validation
    assert rec.n >= 250  # best effort on localhost: at most a few lost at the start
    k = np.round((rec.t - 1.0) / 5e-3).astype(int)
    np.testing.assert_allclose(rec.x_p, 0.05 + 1e-5 * k)
    np.testing.assert_array_equal(rec.p1, 5e5 + k)
    np.testing.assert_array_equal(rec.p2, 6e5 + k)
    np.testing.assert_allclose(rec.x_v, 0.01 * k)
    assert set(np.unique(rec.u)) <= set(range(7)) and rec.u.max() > 0
    np.testing.assert_array_equal(rec.x_ref, np.full(rec.n, 0.07))  # default-QoS setpoint received


def test_live_bag_with_duration_and_empty_velocity(tmp_path):
    """--format bag keeps the messages as received; JointState with empty velocity/effort (as rclpy
    nodes often publish) is decoded too. The recorder stops by itself after --duration."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(_own_domain()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = tmp_path / "live_bag"
    rec_proc = subprocess.Popen([sys.executable, "-m", "hydraulic_ros.cli.record", "live", str(out),
                                 "--format", "bag", "--duration", "5", "--quiet"],
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        script = PUBLISHER.replace("velocity=[0.0, 0.0], effort=[0.0, 0.0]", "")
        pub = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=90)
        assert "published" in pub.stdout, pub.stderr
        _, err = rec_proc.communicate(timeout=60)
    finally:
        if rec_proc.poll() is None:
            rec_proc.kill()
    assert rec_proc.returncode == 0, err  # it ended by itself (no signal was sent), after the whole stream below
    assert "storage_identifier: mcap" in (out / "metadata.yaml").read_text()  # as ros2 bag record writes
    csv = tmp_path / "from_live.csv"
    assert main(["to-csv", str(out), str(csv)]) == 0
    rec = read_recording(csv)
    assert rec.n >= 250
    k = np.round((rec.t - 1.0) / 5e-3).astype(int)
    np.testing.assert_array_equal(rec.p1, 5e5 + k)
    np.testing.assert_allclose(rec.x_p, 0.05 + 1e-5 * k)
