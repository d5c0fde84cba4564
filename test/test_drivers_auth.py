"""The authenticated DAQ link (drivers/auth.py, protocol version 2): the key file, the MAC, the replay
window, freshness, and forged / unsigned / replayed / too-old datagrams sent from this host to a running
emulator and driver (in process, over UDP): refused, counted, never used."""
import os
import socket
import time

import pytest

from hydraulic_ros.drivers import auth as au
from hydraulic_ros.drivers import protocol as proto
from hydraulic_ros.drivers.emulator import DeviceEmulator
from hydraulic_ros.drivers.transport import UdpDaqDriver
from hydraulic_ros.exceptions import AuthenticationError
from rosutil import DAQ_KEY

EVIL = au.Authenticator(bytes(range(32)))  # right layout, wrong key


def test_key_file_modes_and_contents(tmp_path):
    path = au.generate_key_file(str(tmp_path / "k" / "daq.key"))
    assert os.stat(path).st_mode & 0o777 == 0o600 and len(au.load_key(path)) == 32
    with pytest.raises(AuthenticationError, match="exists already"):
        au.generate_key_file(path)
    os.chmod(path, 0o640)
    with pytest.raises(AuthenticationError, match="accessible by group or others .mode 0640.: chmod 600"):
        au.load_key(path)
    os.chmod(path, 0o604)
    with pytest.raises(AuthenticationError, match="group or others"):
        au.load_key(path)
    bad = tmp_path / "bad.key"
    for text, why in (("not hex\n", "hexadecimal"), ("00ff\n", "2 bytes")):
        bad.write_text(text)
        os.chmod(bad, 0o600)
        with pytest.raises(AuthenticationError, match=why):
            au.load_key(str(bad))
    with pytest.raises(AuthenticationError, match="No such file"):
        au.load_key(str(tmp_path / "missing.key"))


def test_mac_detects_every_altered_byte():
    a = au.Authenticator(DAQ_KEY)
    good = proto.pack_sensor(2**40, 7, (1, 2, 3, 4, 5), auth=a, echo=9)
    assert len(good) == proto.SENSOR_HEADER_SIZE_V2 + 10 + au.TAG_SIZE == 58
    d = proto.unpack_sensor(good, auth=a)
    assert (d.seq, d.echo, d.t_ns, d.counts) == (2**40, 9, 7, (1, 2, 3, 4, 5))
    for i in range(len(good)):
        bad = good[:i] + bytes([good[i] ^ 0x01]) + good[i + 1:]
        with pytest.raises(proto.ProtocolError):
            proto.unpack_sensor(bad, auth=a)
    with pytest.raises(AuthenticationError) as e:
        proto.unpack_sensor(proto.pack_sensor(2**40, 7, (1, 2, 3, 4, 5), auth=EVIL), auth=a)
    assert e.value.kind == au.FORGED
    with pytest.raises(AuthenticationError) as e:
        proto.unpack_sensor(proto.pack_sensor(1, 7, (1, 2, 3, 4, 5)), auth=a)  # version 1: no MAC
    assert e.value.kind == au.UNSIGNED
    cmd = proto.pack_command(5, 6, 4095, auth=a, echo=4)
    assert len(cmd) == proto.COMMAND_SIZE_V2 and proto.unpack_command(cmd, auth=a).dac_code == 4095
    with pytest.raises(AuthenticationError):
        proto.unpack_command(proto.pack_command(5, 6, 4095, auth=EVIL), auth=a)


def kind_of(guard, seq, echo):
    try:
        guard.accept(seq, echo)
        return "ok"
    except AuthenticationError as exc:
        return exc.kind


def test_replay_window_and_echo_freshness():
    g = au.LinkGuard(start=1000, window=64, echo_window=100)
    mine = [g.next_seq() for _ in range(3)]  # 1001..1003 sent
    assert kind_of(g, 50, 0) == au.UNCONFIRMED  # first datagram: the peer has not seen ours yet
    assert g.echo == 50  # ... but our next datagram echoes it (the start-up round trip)
    assert kind_of(g, 51, mine[-1]) == "ok"
    assert kind_of(g, 51, mine[-1]) == au.REPLAYED
    assert kind_of(g, 60, mine[0]) == "ok"
    assert kind_of(g, 55, mine[0]) == au.OUT_OF_ORDER  # never seen, inside the window: late, dropped
    assert kind_of(g, 55, mine[0]) == au.REPLAYED  # ... and now seen
    assert kind_of(g, 60 - 64, mine[0]) == au.TOO_OLD
    assert kind_of(g, 61, 999) == au.UNCONFIRMED  # an echo from before this session (a restarted device)
    assert kind_of(g, 62, 2000) == au.UNCONFIRMED  # an echo of a number we never sent
    for _ in range(150):
        g.next_seq()
    assert kind_of(g, 63, mine[-1]) == au.UNCONFIRMED  # older than our last 100: stale
    assert kind_of(g, 10**15, g.next_seq()) == "ok"  # far ahead (a new session of the peer): taken


@pytest.fixture
def link():
    """An authenticated emulator and driver over UDP on this host; the driver has done its start-up
    round trip (its samples are confirmed)."""
    emu = DeviceEmulator(port=0, bridge_port=1, noise=False, device_watchdog=0.0, key=DAQ_KEY)
    drv = UdpDaqDriver("127.0.0.1", emu.port, 0, key=DAQ_KEY)
    drv.open()
    emu.bridge_addr = ("127.0.0.1", drv.local_port)
    try:
        emu.tick()  # device sends (unconfirmed: no echo yet); the driver answers with 0 V, echoing it
        assert drv.read_sample(0.5) is None and drv.stats.unconfirmed == 1 and drv.stats.sent == 1
        emu.tick()  # the device takes the command and echoes it: confirmed
        assert drv.read_sample(1.0) is not None
        yield emu, drv
    finally:
        emu.close()
        drv.close()


def test_forged_unsigned_replayed_sensor_datagrams_never_become_samples(link):
    emu, drv = link
    marker = (-32000, 0, 0, 0, 0)  # no genuine sample has it: x_p would read -0.03 m
    newest = drv.guard.peer_newest
    echo = drv.guard._tx  # the driver's newest command number: a fresh echo
    attacks = {
        "forged": proto.pack_sensor(newest + 1, 0, marker, auth=EVIL, echo=echo),
        "unsigned": proto.pack_sensor(1, 0, marker),
        "replayed": proto.pack_sensor(newest, 0, marker, auth=drv.auth, echo=echo),
        "too_old": proto.pack_sensor(newest - 1000, 0, marker, auth=drv.auth, echo=echo),
    }
    for data in attacks.values():  # from the device's own address (the source check passes)
        emu.sock.sendto(data, emu.bridge_addr)
    emu.tick()  # and one genuine sample behind them
    got = []
    while (s := drv.read_sample(0.2)) is not None:
        got.append(s)
    assert [s.counts[0] for s in got] != [] and all(s.counts != marker for s in got)
    assert all(getattr(drv.stats, k) == 1 for k in attacks), drv.stats
    assert drv.stats.refused() == 4 and "too_old" in drv.stats.last_refusal


def test_forged_and_replayed_commands_never_reach_the_valve(link):
    emu, drv = link
    drv.write_command(2.0)
    emu.tick()
    assert emu.u_applied == pytest.approx(2.0, abs=5e-3)
    good_echo, newest = emu.guard._tx, emu.guard.peer_newest
    plus10 = 4095
    attacks = [proto.pack_command(newest + 1, 0, plus10, auth=EVIL, echo=good_echo),  # forged
               proto.pack_command(1, 0, plus10),  # unsigned
               proto.pack_command(newest, 0, plus10, auth=drv.auth, echo=good_echo),  # replayed
               proto.pack_command(newest - 500, 0, plus10, auth=drv.auth, echo=good_echo),  # too old
               proto.pack_command(newest + 2, 0, plus10, auth=drv.auth, echo=1)]  # another session's echo
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for data in attacks:
            s.sendto(data, ("127.0.0.1", emu.port))
        time.sleep(0.05)  # loopback delivery before the tick drains the socket (a race here only hides attacks)
    finally:
        s.close()
    emu.tick()
    assert emu.u_applied == pytest.approx(2.0, abs=5e-3)  # unchanged: none of them moved the valve
    assert {k: emu.refused[k] for k in au.REFUSALS} == {"forged": 1, "unsigned": 1, "replayed": 1, "too_old": 1,
                                                         "unconfirmed": 1}
