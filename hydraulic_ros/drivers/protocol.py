"""UDP datagram protocol between the hardware bridge and the DAQ / real-time I/O unit.

Byte layouts are in ``docs/design/udp_protocol.md``. All fields are little-endian.
Nothing here touches a socket or a clock: ``pack_*`` builds bytes, ``unpack_*``
checks magic, version, length and ranges and raises :class:`ProtocolError`
(one line) for anything else, so a receiver can count bad datagrams and go on.

* sensor datagram (device -> bridge), magic ``HYDS``: sequence, device time,
  status flags, N raw ADC counts (int16, +-10 V full scale, 16 bit).
* command datagram (bridge -> device), magic ``HYDC``: sequence, bridge time,
  flags, one 12-bit DAC code for the valve (+-10 V).
* status request/reply (emulator extension, for tests and diagnostics), magic
  ``HYDQ`` / ``HYDR``: the reply carries a UTF-8 JSON object.

Two versions: **2** (authenticated, the default of the bridge and the emulator) has a 64-bit
sequence number, an echo of the peer's newest sequence number and a trailing 16-byte MAC
(``pack_*``/``unpack_*`` with ``auth=``, an :class:`~.auth.Authenticator`); **1** (no MAC, 32-bit
sequence) only where a receiver is explicitly run unauthenticated. A version-1 datagram given to an
authenticated receiver is refused as *unsigned*.
"""
from __future__ import annotations

import json
import struct
from dataclasses import dataclass

from ..exceptions import AuthenticationError, ProtocolError  # noqa: F401 - re-exported

VERSION = 1  # unauthenticated layout
VERSION_AUTH = 2  # authenticated layout (drivers/auth.py)
SENSOR_MAGIC = b"HYDS"
COMMAND_MAGIC = b"HYDC"
STATUS_REQUEST_MAGIC = b"HYDQ"
STATUS_REPLY_MAGIC = b"HYDR"

# channel indices of the sensor datagram
CH_PISTON_LVDT = 0  # DTR-451 output, V (-7..+7 V over the stroke)
CH_SPOOL_LVDT = 1  # valve spool LVDT, V
CH_P1 = 2  # chamber-1 transducer, V across the shunt (4-20 mA)
CH_P2 = 3  # chamber-2 transducer
CH_SUPPLY = 4  # supply transducer
N_CHANNELS = 5
MAX_CHANNELS = 32

# sensor status flags (device -> bridge)
SENSOR_FLAG_DEVICE_WATCHDOG = 0x0001  # the device's own command watchdog has tripped
SENSOR_FLAG_ESTOP = 0x0002  # the device holds the valve at neutral because of an e-stop flag
SENSOR_FLAG_OVERRUN = 0x0004  # the device missed at least one sample period

# command flags (bridge -> device)
CMD_FLAG_NEUTRAL = 0x0001  # drive exactly 0 V (the DAC code is ignored)
CMD_FLAG_ESTOP = 0x0002  # the bridge's e-stop is latched (implies neutral)

ADC_BITS = 16
ADC_FULL_SCALE = 10.0  # V, +-
DAC_BITS = 12
DAC_CODES = 1 << DAC_BITS  # 4096
DAC_MAX_CODE = DAC_CODES - 1

_SENSOR_HEADER = struct.Struct("<4sBBHIQ")  # magic, version, n_channels, flags, seq, t_ns
_COMMAND = struct.Struct("<4sBxHIQH")  # magic, version, pad, flags, seq, t_ns, dac code
SENSOR_HEADER_SIZE = _SENSOR_HEADER.size  # 20
COMMAND_SIZE = _COMMAND.size  # 22
_SENSOR_HEADER_V2 = struct.Struct("<4sBBHQQQ")  # magic, version, n_channels, flags, seq, echo, t_ns
_COMMAND_V2 = struct.Struct("<4sBxHQQQH")  # magic, version, pad, flags, seq, echo, t_ns, dac code
SENSOR_HEADER_SIZE_V2 = _SENSOR_HEADER_V2.size  # 32
COMMAND_SIZE_V2 = _COMMAND_V2.size + 16  # 50 with the MAC
_U32 = 0xFFFFFFFF
_U64 = 0xFFFFFFFFFFFFFFFF


@dataclass(frozen=True)
class SensorDatagram:
    """One sensor datagram: ``seq`` (uint32 in version 1, uint64 in 2), device time ``t_ns`` (ns),
    raw ADC ``counts``, status ``flags``; ``echo``: the newest command sequence number the device
    accepted (version 2; 0 in version 1)."""

    seq: int
    t_ns: int
    counts: tuple[int, ...]
    flags: int = 0
    echo: int = 0


@dataclass(frozen=True)
class CommandDatagram:
    """One command datagram: ``seq``, bridge time ``t_ns`` (ns), valve ``dac_code`` (0..4095),
    ``flags``; ``echo``: the newest sensor sequence number the bridge accepted (version 2)."""

    seq: int
    t_ns: int
    dac_code: int
    flags: int = 0
    echo: int = 0


def _check_header(seq: int, t_ns: int, flags: int, seq_max: int = _U32) -> None:
    if not 0 <= seq <= seq_max:
        raise ProtocolError(f"sequence {seq} outside uint{32 if seq_max == _U32 else 64}")
    if not 0 <= t_ns <= _U64:
        raise ProtocolError(f"timestamp {t_ns} outside uint64")
    if not 0 <= flags <= 0xFFFF:
        raise ProtocolError(f"flags {flags} outside uint16")


def pack_sensor(seq: int, t_ns: int, counts, flags: int = 0, auth=None, echo: int = 0) -> bytes:
    """The sensor datagram's bytes: version 1, or with ``auth`` (an :class:`~.auth.Authenticator`)
    version 2 with ``echo`` and the MAC.

    Parameters
    ----------
    seq : int
        Sequence number (uint32; uint64 with ``auth``).
    t_ns : int
        Device time [ns].
    counts : iterable of int
        ADC readings [counts], one per channel.
    flags : int, optional
        ``SENSOR_FLAG_*`` bits.
    auth : Authenticator, optional
        Signs the datagram (version 2).
    echo : int, optional
        The peer's newest sequence number (version 2).

    Returns
    -------
    bytes
        The datagram.

    Raises
    ------
    ProtocolError
        If a field is out of range.
    """
    counts = tuple(int(c) for c in counts)
    _check_header(seq, t_ns, flags, _U32 if auth is None else _U64)
    if not 1 <= len(counts) <= MAX_CHANNELS:
        raise ProtocolError(f"channel count {len(counts)} outside 1..{MAX_CHANNELS}")
    for c in counts:
        if not -32768 <= c <= 32767:
            raise ProtocolError(f"ADC count {c} outside int16")
    payload = struct.pack(f"<{len(counts)}h", *counts)
    if auth is not None:
        return auth.sign(_SENSOR_HEADER_V2.pack(SENSOR_MAGIC, VERSION_AUTH, len(counts), flags, seq, int(echo) & _U64,
                                                t_ns) + payload)
    return _SENSOR_HEADER.pack(SENSOR_MAGIC, VERSION, len(counts), flags, seq, t_ns) + payload


def _refuse_mixed(data: bytes, auth, what: str) -> None:
    """A version-1 datagram at an authenticated receiver is unsigned; a version-2 one at an
    unauthenticated receiver cannot be read."""
    version = data[4] if len(data) > 4 else None
    if auth is not None and version != VERSION_AUTH:
        raise AuthenticationError(f"unsigned {what} datagram (version {version}); the link is authenticated",
                                  kind="unsigned")
    if auth is None and version == VERSION_AUTH:
        raise ProtocolError(f"protocol version {VERSION_AUTH} (authenticated) {what} datagram, expected {VERSION}: "
                            "the receiver runs unauthenticated")


def unpack_sensor(data: bytes, min_channels: int = N_CHANNELS, auth=None) -> SensorDatagram:
    """Parse and check a sensor datagram (``auth``: verify its MAC first, version 2 only). Raises
    ProtocolError, or AuthenticationError for a forged or unsigned one.

    Parameters
    ----------
    data : bytes
        The received datagram.
    min_channels : int, optional
        Fewest channels accepted.
    auth : Authenticator, optional
        Verifies the MAC (None: version 1 only).

    Returns
    -------
    SensorDatagram
        Sequence, device time [ns], counts, flags, echo.
    """
    if len(data) >= 5 and data[:4] == SENSOR_MAGIC:
        _refuse_mixed(data, auth, "sensor")
    if auth is not None:
        if data[:4] != SENSOR_MAGIC:
            raise ProtocolError(f"bad magic {data[:4]!r}, expected {SENSOR_MAGIC!r}")
        body = auth.verify(data)
        if len(body) < SENSOR_HEADER_SIZE_V2:
            raise ProtocolError(f"sensor datagram of {len(data)} bytes, shorter than the version-2 header")
        _, _, n, flags, seq, echo, t_ns = _SENSOR_HEADER_V2.unpack_from(body)
        if not min_channels <= n <= MAX_CHANNELS or len(body) != SENSOR_HEADER_SIZE_V2 + 2 * n:
            raise ProtocolError(f"sensor datagram of {len(data)} bytes with {n} channels")
        counts = struct.unpack_from(f"<{n}h", body, SENSOR_HEADER_SIZE_V2)
        return SensorDatagram(seq=seq, t_ns=t_ns, counts=tuple(counts), flags=flags, echo=echo)
    if len(data) < SENSOR_HEADER_SIZE:
        raise ProtocolError(f"sensor datagram of {len(data)} bytes, shorter than the {SENSOR_HEADER_SIZE}-byte header")
    magic, version, n, flags, seq, t_ns = _SENSOR_HEADER.unpack_from(data)
    if magic != SENSOR_MAGIC:
        raise ProtocolError(f"bad magic {magic!r}, expected {SENSOR_MAGIC!r}")
    if version != VERSION:
        raise ProtocolError(f"protocol version {version}, expected {VERSION}")
    if not 1 <= n <= MAX_CHANNELS:
        raise ProtocolError(f"channel count {n} outside 1..{MAX_CHANNELS}")
    expected = SENSOR_HEADER_SIZE + 2 * n
    if len(data) != expected:
        raise ProtocolError(f"sensor datagram of {len(data)} bytes, expected {expected} for {n} channels")
    if n < min_channels:
        raise ProtocolError(f"sensor datagram has {n} channels, need at least {min_channels}")
    counts = struct.unpack_from(f"<{n}h", data, SENSOR_HEADER_SIZE)
    return SensorDatagram(seq=seq, t_ns=t_ns, counts=tuple(counts), flags=flags)


def pack_command(seq: int, t_ns: int, dac_code: int, flags: int = 0, auth=None, echo: int = 0) -> bytes:
    """The command datagram's bytes: version 1, or with ``auth`` version 2 with ``echo`` and the MAC.

    Parameters
    ----------
    seq : int
        Sequence number (uint32; uint64 with ``auth``).
    t_ns : int
        Sender time [ns].
    dac_code : int
        DAC code, 0 .. ``DAC_MAX_CODE`` (:func:`~.calibration.volts_to_dac`).
    flags : int, optional
        ``CMD_FLAG_*`` bits.
    auth : Authenticator, optional
        Signs the datagram (version 2).
    echo : int, optional
        The peer's newest sequence number (version 2).

    Returns
    -------
    bytes
        The datagram.

    Raises
    ------
    ProtocolError
        If a field is out of range.
    """
    _check_header(seq, t_ns, flags, _U32 if auth is None else _U64)
    if not 0 <= int(dac_code) <= DAC_MAX_CODE:
        raise ProtocolError(f"DAC code {dac_code} outside 0..{DAC_MAX_CODE}")
    if auth is not None:
        return auth.sign(_COMMAND_V2.pack(COMMAND_MAGIC, VERSION_AUTH, flags, seq, int(echo) & _U64, t_ns,
                                          int(dac_code)))
    return _COMMAND.pack(COMMAND_MAGIC, VERSION, flags, seq, t_ns, int(dac_code))


def unpack_command(data: bytes, auth=None) -> CommandDatagram:
    """Parse and check a command datagram (``auth``: verify its MAC first, version 2 only).

    Parameters
    ----------
    data : bytes
        The received datagram.
    auth : Authenticator, optional
        Verifies the MAC (None: version 1 only).

    Returns
    -------
    CommandDatagram
        Sequence, time [ns], DAC code, flags, echo.

    Raises
    ------
    ProtocolError
        For a malformed datagram.
    AuthenticationError
        For a forged or unsigned one.
    """
    if len(data) >= 5 and data[:4] == COMMAND_MAGIC:
        _refuse_mixed(data, auth, "command")
    if auth is not None:
        if data[:4] != COMMAND_MAGIC:
            raise ProtocolError(f"bad magic {data[:4]!r}, expected {COMMAND_MAGIC!r}")
        if len(data) != COMMAND_SIZE_V2:
            raise ProtocolError(f"command datagram of {len(data)} bytes, expected {COMMAND_SIZE_V2}")
        body = auth.verify(data)
        _, _, flags, seq, echo, t_ns, code = _COMMAND_V2.unpack(body)
        if code > DAC_MAX_CODE:
            raise ProtocolError(f"DAC code {code} outside 0..{DAC_MAX_CODE}")
        return CommandDatagram(seq=seq, t_ns=t_ns, dac_code=code, flags=flags, echo=echo)
    if len(data) != COMMAND_SIZE:
        raise ProtocolError(f"command datagram of {len(data)} bytes, expected {COMMAND_SIZE}")
    magic, version, flags, seq, t_ns, code = _COMMAND.unpack(data)
    if magic != COMMAND_MAGIC:
        raise ProtocolError(f"bad magic {magic!r}, expected {COMMAND_MAGIC!r}")
    if version != VERSION:
        raise ProtocolError(f"protocol version {version}, expected {VERSION}")
    if code > DAC_MAX_CODE:
        raise ProtocolError(f"DAC code {code} outside 0..{DAC_MAX_CODE}")
    return CommandDatagram(seq=seq, t_ns=t_ns, dac_code=code, flags=flags)


def pack_status_request() -> bytes:
    """Status request datagram (magic and protocol version, 5 bytes)."""
    return STATUS_REQUEST_MAGIC + bytes([VERSION])


def is_status_request(data: bytes) -> bool:
    """True when ``data`` is a status request of this protocol version."""
    return len(data) == 5 and data[:4] == STATUS_REQUEST_MAGIC and data[4] == VERSION


def pack_status_reply(status: dict) -> bytes:
    """Status reply datagram: magic, version, the status as JSON.

    Parameters
    ----------
    status : dict
        JSON-able status (SI units, as :meth:`~hydraulic_ros.drivers.emulator.DeviceEmulator.status`).

    Returns
    -------
    bytes
        The datagram.
    """
    return STATUS_REPLY_MAGIC + bytes([VERSION]) + json.dumps(status).encode("utf-8")


def unpack_status_reply(data: bytes) -> dict:
    """Decode a status reply datagram.

    Parameters
    ----------
    data : bytes
        The received datagram.

    Returns
    -------
    dict
        The status (SI units).

    Raises
    ------
    ProtocolError
        If it is not a status reply, has another protocol version, or its body is not a JSON object.
    """
    if len(data) < 5 or data[:4] != STATUS_REPLY_MAGIC:
        raise ProtocolError("not a status reply")
    if data[4] != VERSION:
        raise ProtocolError(f"protocol version {data[4]}, expected {VERSION}")
    try:
        out = json.loads(data[5:].decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise ProtocolError(f"status reply is not JSON: {exc}") from None
    if not isinstance(out, dict):
        raise ProtocolError("status reply is not a JSON object")
    return out


def seq_newer(a: int, b: int) -> bool:
    """True when uint32 sequence ``a`` comes after ``b`` (wrap-around aware)."""
    d = (a - b) & _U32
    return 0 < d < 0x80000000
