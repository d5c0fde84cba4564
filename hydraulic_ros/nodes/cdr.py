"""Fast (de)serialisation of the 1 kHz loop's messages (CDR bytes, no message objects).

Measured on the 2-core machine: about half of a subscriber's busy time per
message went into converting it to Python (``*_convert_to_py``,
``Header.__init__`` ...), and building a Float64MultiArray cost 60 us against
3 us for its bytes. Subscriptions created with ``raw=True`` hand the callback
the serialized CDR bytes; the parsers below read the few fields the loop needs
with ``struct`` and fall back to rclpy's ``deserialize_message`` for any
encoding they do not know (big-endian). The writers patch a message serialized
once (:class:`SerializedTemplate`) or write the bytes directly
(:func:`serialize_float64_multiarray`); ``Publisher.publish(bytes)`` sends them
as they are. ``test_nodes_messages`` checks each against rclpy's serializer.

CDR layout reminders: a 4-byte encapsulation header (``00 01`` = little-endian
CDR), then the body, whose alignment is relative to byte 4; strings are a
uint32 length (including the NUL) and the bytes; sequences a uint32 count and
the elements, float64 elements 8-aligned.
"""
from __future__ import annotations

import struct as _struct

_CDR_LE = b"\x00\x01"
_U32 = _struct.Struct("<I")
_STAMP = _struct.Struct("<iI")
_STAMP_BE = _struct.Struct(">iI")
_D = _struct.Struct("<d")
_DD = _struct.Struct("<dd")

SENTINELS = tuple(1.2345678901234567e-300 * (i + 2) for i in range(8))
"""Distinct float64 values that cannot occur in real data, for :class:`SerializedTemplate` fields."""


def _cdr_string_end(b, o: int) -> int:
    """Offset just after the CDR string whose length word is at ``o`` (4-aligned)."""
    return o + 4 + _U32.unpack_from(b, o)[0]


def _align(o: int, n: int) -> int:
    """Align absolute offset ``o`` to ``n`` relative to the CDR body (which starts at byte 4)."""
    return 4 + ((o - 4 + n - 1) & ~(n - 1))


def _deserialize(b, msg_type):
    from rclpy.serialization import deserialize_message

    return deserialize_message(b, msg_type)


def parse_pressure_raw(b) -> tuple[int, int, float]:
    """``(sec, nanosec, pa)`` of a serialized sensor_msgs/FluidPressure (``raw=True`` subscription).

    Parameters
    ----------
    b : bytes
        The serialized message (CDR; other than little-endian it is deserialized by rclpy).

    Returns
    -------
    tuple
        (sec [s], nanosec [ns], pressure [Pa]).
    """
    if b[:2] != _CDR_LE:
        from sensor_msgs.msg import FluidPressure

        m = _deserialize(b, FluidPressure)
        return m.header.stamp.sec, m.header.stamp.nanosec, float(m.fluid_pressure)
    sec, ns = _STAMP.unpack_from(b, 4)
    o = _align(_cdr_string_end(b, 12), 8)
    return sec, ns, _DD.unpack_from(b, o)[0]


def parse_stamp_raw(b) -> tuple[int, int]:
    """``(sec, nanosec)`` of the header stamp of any serialized stamped message.

    Parameters
    ----------
    b : bytes
        The serialized message (CDR; other than little-endian it is deserialized by rclpy).

    Returns
    -------
    tuple of int
        (sec [s], nanosec [ns]).
    """
    if b[:2] != _CDR_LE:
        return _STAMP_BE.unpack_from(b, 4)
    return _STAMP.unpack_from(b, 4)


def parse_joint_state_raw(b):
    """``(sec, nanosec, names, position, velocity, effort)`` of a serialized sensor_msgs/JointState
    (tuples of str / float).

    Parameters
    ----------
    b : bytes
        The serialized message (CDR; other than little-endian it is deserialized by rclpy).

    Returns
    -------
    tuple
        (sec [s], nanosec [ns], names, position, velocity, effort); for this package's joints position
        is (x_p [m], x_v [V]).
    """
    if b[:2] != _CDR_LE:
        from sensor_msgs.msg import JointState

        m = _deserialize(b, JointState)
        return (m.header.stamp.sec, m.header.stamp.nanosec, tuple(m.name), tuple(m.position), tuple(m.velocity),
                tuple(m.effort))
    sec, ns = _STAMP.unpack_from(b, 4)
    o = _align(_cdr_string_end(b, 12), 4)
    n = _U32.unpack_from(b, o)[0]
    o += 4
    names = []
    for _ in range(n):
        o = _align(o, 4)
        L = _U32.unpack_from(b, o)[0]
        names.append(bytes(b[o + 4:o + 3 + L]).decode())
        o += 4 + L
    seqs = []
    for _ in range(3):
        o = _align(o, 4)
        n = _U32.unpack_from(b, o)[0]
        o += 4
        if n:
            o = _align(o, 8)
            seqs.append(_struct.unpack_from(f"<{n}d", b, o))
            o += 8 * n
        else:
            seqs.append(())
    return sec, ns, tuple(names), seqs[0], seqs[1], seqs[2]


class SerializedTemplate:
    """A message serialized once, re-issued as CDR bytes with a new header stamp and new values of
    some float64 fields (``Publisher.publish(bytes)`` skips the Python-to-C conversion: ~8-10 us per
    message here, a quarter of the cost of a publish).

    ``msg`` holds the distinct sentinel values ``sentinels`` in the float64 fields to be replaced, in the
    order :meth:`pack` takes them; the rest of the message (names, frame_id) is fixed. ``stamped``: the
    message starts with a std_msgs/Header. Example::

        js = JointState(name=["piston", "spool"], position=[SENTINELS[0], SENTINELS[1]])
        tpl = SerializedTemplate(js, SENTINELS[:2])
        pub.publish(tpl.pack(sec, nanosec, x_p, x_v))
    """

    def __init__(self, msg, sentinels, stamped: bool = True):
        from rclpy.serialization import serialize_message

        self._buf = bytearray(serialize_message(msg))
        if self._buf[:2] != _CDR_LE:
            raise ValueError("SerializedTemplate needs little-endian CDR")
        self._offsets = []
        for v in sentinels:
            pat = _D.pack(v)
            o = self._buf.find(pat)
            if o < 0 or self._buf.find(pat, o + 1) >= 0:
                raise ValueError(f"sentinel {v!r} not found exactly once in the serialized {type(msg).__name__}")
            self._offsets.append(o)
        self.stamped = stamped

    def pack(self, *args) -> bytes:
        """``pack(sec, nanosec, v1, v2, ...)`` (stamped) or ``pack(v1, ...)``: the serialized message."""
        b = self._buf
        if self.stamped:
            _STAMP.pack_into(b, 4, args[0], args[1])
            args = args[2:]
        for o, v in zip(self._offsets, args):
            _D.pack_into(b, o, v)
        return bytes(b)


def serialize_float64_multiarray(values, label: str = "") -> bytes:
    """std_msgs/Float64MultiArray as CDR bytes, with one ``layout.dim`` (``label``, size = stride =
    len(values)) if ``label`` is given, else none; what rclpy's serialize_message gives except in the
    padding bytes (zeros here, left uninitialised there), without building the message objects
    (60 us per diagnostics message in the controller's loop, 3 us as bytes).

    Parameters
    ----------
    values : sequence of float
        The data (SI units, e.g. the controller's diagnostics).
    label : str, optional
        Label of the one layout dimension (e.g. ``stamp=SEC.NANOSEC``); empty: no dimension.

    Returns
    -------
    bytes
        The CDR message.
    """
    n = len(values)
    parts = [_CDR_LE, b"\x00\x00"]
    if label:
        lb = label.encode()
        parts.append(_U32.pack(1))
        parts.append(_U32.pack(len(lb) + 1) + lb + b"\x00")
        o = 4 + 4 + 4 + len(lb) + 1  # bytes written so far (encapsulation included)
        pad = (-(o - 4)) % 4
        parts.append(b"\x00" * pad + _struct.pack("<II", n, n))
        o += pad + 8
    else:
        parts.append(_U32.pack(0))
        o = 8
    parts.append(_struct.pack("<II", 0, n))  # data_offset, data length
    o += 8
    if n:
        parts.append(b"\x00" * ((-(o - 4)) % 8))
        parts.append(_struct.pack(f"<{n}d", *values))
    return b"".join(parts)


def parse_float64_multiarray_raw(b) -> tuple[str, tuple]:
    """``(label of layout.dim[0] or "", data)`` of a serialized std_msgs/Float64MultiArray.

    Parameters
    ----------
    b : bytes
        The serialized message (CDR; other than little-endian it is deserialized by rclpy).

    Returns
    -------
    tuple
        (label, data as floats).
    """
    if b[:2] != _CDR_LE:
        from std_msgs.msg import Float64MultiArray

        m = _deserialize(b, Float64MultiArray)
        return (m.layout.dim[0].label if m.layout.dim else ""), tuple(m.data)
    n_dim = _U32.unpack_from(b, 4)[0]
    o = 8
    label = ""
    for i in range(n_dim):
        o = _align(o, 4)
        L = _U32.unpack_from(b, o)[0]
        if i == 0:
            label = bytes(b[o + 4:o + 3 + L]).decode()
        o = _align(o + 4 + L, 4) + 8  # size, stride
    o = _align(o, 4) + 4  # data_offset
    n = _U32.unpack_from(b, o)[0]
    o += 4
    if not n:
        return label, ()
    o = _align(o, 8)
    return label, _struct.unpack_from(f"<{n}d", b, o)
