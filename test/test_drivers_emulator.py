"""DeviceEmulator + UdpDaqDriver over loopback UDP, and the emulator executable."""
import signal
import socket
import time

import numpy as np
import pytest

from hydraulic_ros.drivers import protocol as proto
from hydraulic_ros.drivers.calibration import DAC_STEP
from hydraulic_ros.drivers.emulator import NOISE_P, NOISE_X_P, NOISE_X_V, DeviceEmulator, query_status
from hydraulic_ros.drivers.transport import UdpDaqDriver
from rosutil import DAQ_KEY, free_udp_ports, run_tool, start_node, stop_all

LSB_X = 10 / 32768 * 0.1524 / 14  # one ADC count of the piston LVDT, m
LSB_P = 10 / 32768 / 250 / 16e-3 * 300 * 6894.757  # one ADC count of a transducer, Pa


@pytest.fixture
def rig():
    emu = DeviceEmulator(port=0, bridge_port=1, position=0.05, seed=3, key=DAQ_KEY)
    drv = UdpDaqDriver("127.0.0.1", emu.port, 0, key=DAQ_KEY)
    drv.open()
    emu.bridge_addr = ("127.0.0.1", drv.local_port)
    emu.tick()  # warm up the numba kernels before the timed loop
    emu.start()
    try:
        yield emu, drv
    finally:
        emu.close()
        drv.close()


def read_n(drv, n, timeout=5.0):
    out, end = [], time.monotonic() + timeout
    while len(out) < n and time.monotonic() < end:
        s = drv.read_sample(0.1)
        if s is not None:
            out.append(s)
    return out


def test_calibrated_values_match_true_state(rig):
    emu, drv = rig
    samples = read_n(drv, 300)
    assert len(samples) == 300
    err = {"x_p": [], "x_v": [], "p1": [], "p2": []}
    for s in samples:
        truth = emu.true_state(s.seq)
        assert truth is not None
        y, _ = truth
        err["x_p"].append(s.x_p - y[2])
        err["x_v"].append(s.x_v - y[0])
        err["p1"].append(s.p1 - y[4])
        err["p2"].append(s.p2 - y[5])
        assert s.faults == ()
    # white noise + quantisation: std near the design values, mean near zero
    for key, sigma, lsb in (("x_p", NOISE_X_P, LSB_X), ("x_v", NOISE_X_V, 10 / 32768), ("p1", NOISE_P, LSB_P), ("p2", NOISE_P, LSB_P)):
        e = np.array(err[key])
        bound = np.hypot(sigma, lsb / np.sqrt(12))
        assert 0.7 * bound < e.std() < 1.3 * bound, key
        assert abs(e.mean()) < 4 * bound / np.sqrt(len(e)) + lsb / 2, key
        assert np.abs(e).max() < 5 * sigma + lsb, key
    assert np.mean([s.p_supply for s in samples]) == pytest.approx(emu.params["supply_pressure"], abs=3 * NOISE_P)
    seqs = [s.seq for s in samples]
    assert seqs == sorted(seqs) and drv.stats.rx_errors == 0 and drv.stats.refused() == 0


def test_command_reaches_valve_quantised_and_moves_piston(rig):
    emu, drv = rig
    read_n(drv, 10)
    x0 = read_n(drv, 1)[0].x_p
    applied = drv.write_command(1.234)
    assert abs(applied - 1.234) <= DAC_STEP / 2
    for _ in range(30):
        drv.write_command(1.234)
        read_n(drv, 10)
    st = query_status("127.0.0.1", emu.port)
    assert st["u_applied"] == pytest.approx(applied, abs=1e-12)
    assert read_n(drv, 1)[0].x_p > x0 + 1e-4  # positive u extends (about 1 mm/s here)
    drv.write_command(0.0)
    read_n(drv, 5)
    st = query_status("127.0.0.1", emu.port)
    assert st["u_applied"] == 0.0 and st["flags"] & proto.CMD_FLAG_NEUTRAL
    drv.write_command(25.0)  # clamped to +10 V
    read_n(drv, 5)
    assert query_status("127.0.0.1", emu.port)["u_applied"] == pytest.approx(10.0)
    drv.write_command(0.0)


def test_bad_and_foreign_datagrams_counted_not_fatal(rig):
    emu, drv = rig
    read_n(drv, 5)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.sendto(b"garbage", ("127.0.0.1", emu.port))  # bad command to the device
        # a foreign source sending a valid sensor datagram to the bridge
        s.sendto(proto.pack_sensor(1, 1, (0, 0, 0, 0, 0), auth=drv.auth), ("127.0.0.1", drv.local_port))
    finally:
        s.close()
    assert len(read_n(drv, 50)) == 50
    assert drv.stats.rx_foreign == 1
    assert query_status("127.0.0.1", emu.port)["rx_errors"] == 1


def test_device_watchdog_neutral_when_commands_stop():
    emu = DeviceEmulator(port=0, bridge_port=9, device_watchdog=0.05)
    drv = UdpDaqDriver("127.0.0.1", emu.port, 0)
    drv.open()
    try:
        drv.write_command(2.0)
        t0 = time.monotonic()
        emu.tick(t0)
        assert emu.u_applied == pytest.approx(2.0, abs=DAC_STEP) and not emu.watchdog_tripped
        emu.tick(t0 + 0.1)
        assert emu.watchdog_tripped and emu.history[-1][2] == 0.0
    finally:
        emu.close()
        drv.close()


def test_emulator_cli_bad_input_one_line():
    for args, word in ((["--rate", "0"], "rate"), (["--position", "1"], "position"), (["--port", "70000"], "port"),
                       (["--params", "/nonexistent.yaml"], "nonexistent")):
        r = run_tool("hydraulic_ros.drivers.emulator", args, timeout=30)
        assert r.returncode == 2, args
        lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
        assert word in lines[-1] and "Traceback" not in r.stderr, (args, r.stderr)
        assert len([ln for ln in lines if "error" in ln]) == 1


def test_emulator_cli_exits_cleanly_on_sigterm(tmp_path):
    dev, br = free_udp_ports(2)
    p = start_node("hydraulic_ros.drivers.emulator", ["--port", str(dev), "--bridge-port", str(br)], log_dir=tmp_path)
    try:
        assert p.wait_for_output("sending to", 20)
        time.sleep(0.3)
    finally:
        code = stop_all([p], signal.SIGTERM)["emulator"]
    assert code == 0 and "stopped after" in p.output() and "Traceback" not in p.output()
