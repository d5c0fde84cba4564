"""Protocol round trips and refusal of bad datagrams."""
import struct

import pytest

from hydraulic_ros.drivers import protocol as p


def test_sensor_round_trip_and_layout():
    counts = (-32768, 32767, 0, -1, 1234)
    data = p.pack_sensor(0xFFFFFFFF, 2**64 - 1, counts, flags=p.SENSOR_FLAG_DEVICE_WATCHDOG)
    assert len(data) == 30
    assert data[:4] == b"HYDS" and data[4] == 1 and data[5] == 5
    assert struct.unpack_from("<I", data, 8)[0] == 0xFFFFFFFF
    d = p.unpack_sensor(data)
    assert d.counts == counts and d.seq == 0xFFFFFFFF and d.t_ns == 2**64 - 1 and d.flags == 1


def test_command_round_trip():
    data = p.pack_command(7, 123456789, 4095, p.CMD_FLAG_ESTOP)
    assert len(data) == 22
    c = p.unpack_command(data)
    assert (c.seq, c.t_ns, c.dac_code, c.flags) == (7, 123456789, 4095, p.CMD_FLAG_ESTOP)


@pytest.mark.parametrize("mutate, text", [
    (lambda d: b"XXXX" + d[4:], "magic"),
    (lambda d: d[:4] + bytes([2]) + d[5:], "version"),
    (lambda d: d[:-1], "bytes"),
    (lambda d: d + b"\0\0", "bytes"),
    (lambda d: d[:10], "header"),
    (lambda d: d[:5] + bytes([0]) + d[6:], "channel count"),
])
def test_bad_sensor_datagrams_refused(mutate, text):
    good = p.pack_sensor(1, 2, (1, 2, 3, 4, 5))
    with pytest.raises(p.ProtocolError, match=text):
        p.unpack_sensor(mutate(good))


def test_too_few_channels_refused():
    with pytest.raises(p.ProtocolError, match="at least 5"):
        p.unpack_sensor(p.pack_sensor(1, 2, (1, 2, 3)))


def test_bad_command_datagrams_refused():
    good = p.pack_command(1, 2, 100)
    with pytest.raises(p.ProtocolError, match="magic"):
        p.unpack_command(b"HYDS" + good[4:])
    with pytest.raises(p.ProtocolError, match="bytes"):
        p.unpack_command(good + b"\0")
    with pytest.raises(p.ProtocolError, match="version"):
        p.unpack_command(good[:4] + b"\x09" + good[5:])
    bad_code = good[:20] + struct.pack("<H", 4096)
    with pytest.raises(p.ProtocolError, match="DAC code"):
        p.unpack_command(bad_code)
    with pytest.raises(p.ProtocolError):
        p.pack_command(1, 2, -1)
    with pytest.raises(p.ProtocolError):
        p.pack_sensor(1, 2, (40000,))


def test_sequence_wraparound():
    assert p.seq_newer(0, 0xFFFFFFFF)
    assert p.seq_newer(5, 4)
    assert not p.seq_newer(4, 5)
    assert not p.seq_newer(4, 4)


def test_status_reply_round_trip():
    assert p.is_status_request(p.pack_status_request())
    assert p.unpack_status_reply(p.pack_status_reply({"u_applied": 1.5}))["u_applied"] == 1.5
    with pytest.raises(p.ProtocolError):
        p.unpack_status_reply(b"HYDR\x01{not json")
