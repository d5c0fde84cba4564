"""DAQ driver interface and its UDP implementation (protocol in ``protocol.py``).

A driver delivers calibrated samples (:class:`DaqSample`, SI units) and takes
valve commands in volts; how bytes move is its own business. ``UdpDaqDriver``
binds ``local_port`` on the local address, accepts sensor datagrams only from
``(device_host, device_port)`` and sends command datagrams there. With a ``key``
it speaks the authenticated protocol (version 2, ``auth.py``): a sensor datagram
is used only if its MAC verifies, its sequence number is new and its echo is one
of the driver's recent command numbers. Bad, foreign, forged, unsigned, replayed
and stale datagrams are counted in :attr:`DriverStats`, never raised, and never
returned as a sample.
"""
from __future__ import annotations

import math
import select
import socket
import time
from dataclasses import dataclass

from . import auth as au
from . import protocol as proto
from .calibration import Calibration, counts_to_volts, dac_to_volts, volts_to_dac


@dataclass(frozen=True)
class DaqSample:
    """One calibrated sensor sample (SI units, pressures gauge)."""

    seq: int
    device_time_ns: int
    receive_time: float  # time.monotonic() at reception
    x_p: float  # m
    x_v: float  # V (spool LVDT)
    p1: float  # Pa
    p2: float  # Pa
    p_supply: float  # Pa
    flags: int = 0
    faults: tuple[str, ...] = ()  # e.g. ("p1_loop",) for a loop current outside 3.6..21 mA
    counts: tuple[int, ...] = ()


@dataclass
class DriverStats:
    """Counters of a driver (datagrams unless named otherwise); the bridge publishes them."""

    received: int = 0  # sensor samples delivered
    rx_errors: int = 0  # datagrams refused by the protocol (magic, version, length, ranges)
    rx_foreign: int = 0  # datagrams from another address than the device
    lost: int = 0  # gaps in the sequence numbers
    out_of_order: int = 0  # older than the last accepted (dropped)
    sent: int = 0
    forged: int = 0  # MAC does not verify
    unsigned: int = 0  # no MAC (protocol version 1) on an authenticated link
    replayed: int = 0  # a sequence number seen before
    too_old: int = 0  # older than the replay window (replayed or reordered beyond it)
    unconfirmed: int = 0  # echo not one of our recent numbers (another session; the start-up round trip)
    last_error: str = ""
    last_refusal: str = ""  # the last authentication refusal, one line

    def refused(self) -> int:
        """Datagrams refused by the authentication (forged + unsigned + replayed + too old)."""
        return self.forged + self.unsigned + self.replayed + self.too_old


def calibrate(dgram: proto.SensorDatagram, cal: Calibration, receive_time: float) -> DaqSample:
    """Raw ADC counts -> SI sample.

    Parameters
    ----------
    dgram : SensorDatagram
        The decoded sensor datagram.
    cal : Calibration
        Channel calibrations.
    receive_time : float
        Monotonic receive time [s].

    Returns
    -------
    DaqSample
        x_p [m], x_v [V], p1, p2, p_supply [Pa gauge], loop faults.
    """
    v = [counts_to_volts(c) for c in dgram.counts]
    faults = tuple(name for name, t, ch in (("p1_loop", cal.p1, proto.CH_P1), ("p2_loop", cal.p2, proto.CH_P2),
                                            ("supply_loop", cal.supply, proto.CH_SUPPLY)) if t.fault(v[ch]))
    return DaqSample(
        seq=dgram.seq, device_time_ns=dgram.t_ns, receive_time=receive_time,
        x_p=cal.piston.to_si(v[proto.CH_PISTON_LVDT]), x_v=cal.spool.to_si(v[proto.CH_SPOOL_LVDT]),
        p1=cal.p1.to_si(v[proto.CH_P1]), p2=cal.p2.to_si(v[proto.CH_P2]), p_supply=cal.supply.to_si(v[proto.CH_SUPPLY]),
        flags=dgram.flags, faults=faults, counts=dgram.counts)


class DaqDriver:
    """Interface of a DAQ driver (the hardware bridge only talks to this)."""

    stats: DriverStats

    def open(self) -> None:
        """Open the link to the device."""
        raise NotImplementedError

    def close(self) -> None:
        """Close the link to the device."""
        raise NotImplementedError

    def read_sample(self, timeout: float) -> DaqSample | None:
        """Next calibrated sample, or None after ``timeout`` s without one."""
        raise NotImplementedError

    def write_command(self, volts: float, neutral: bool = False, estop: bool = False) -> float:
        """Send a valve command; returns the voltage the device will output."""
        raise NotImplementedError


class UdpDaqDriver(DaqDriver):
    """DAQ over UDP (loopback or a dedicated Ethernet link)."""

    def __init__(self, device_host: str = "127.0.0.1", device_port: int = 49152, local_port: int = 49153,
                 calibration: Calibration | None = None, local_host: str = "127.0.0.1", key: bytes | None = None):
        """``key``: the shared DAQ key (``auth.load_key``); None speaks protocol version 1 without
        authentication (the bridge allows that only with ``allow_unauthenticated``)."""
        self.device_host = device_host
        self.device_port = int(device_port)
        self.local_port = int(local_port)
        self.local_host = local_host
        self.calibration = calibration or Calibration()
        self.stats = DriverStats()
        self._sock: socket.socket | None = None
        self._device_addr: tuple[str, int] | None = None
        self._last_seq: int | None = None
        self._tx_seq = 0
        self.auth = au.Authenticator(key) if key is not None else None
        self.guard = au.LinkGuard(au.initial_sequence()) if key is not None else None

    def open(self) -> None:
        """Bind the local port; raises OSError with a one-line message if that fails."""
        try:
            addr = socket.getaddrinfo(self.device_host, self.device_port, socket.AF_INET, socket.SOCK_DGRAM)[0][4]
        except socket.gaierror as exc:
            raise OSError(f"device_host {self.device_host!r} does not resolve: {exc.strerror}") from None
        self._device_addr = (addr[0], int(addr[1]))
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.bind((self.local_host, self.local_port))
        except OSError as exc:
            s.close()
            raise OSError(f"cannot bind UDP local_port {self.local_port}: {exc.strerror}") from None
        s.setblocking(False)
        self._sock = s
        self.local_port = s.getsockname()[1]

    def close(self) -> None:
        """Close the UDP socket (no-op when closed)."""
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def read_sample(self, timeout: float) -> DaqSample | None:
        """Next calibrated sample from the device.

        Parameters
        ----------
        timeout : float
            Longest wait [s].

        Returns
        -------
        DaqSample or None
            The sample (SI units), or None after ``timeout`` without one. Foreign, malformed, refused
            and out-of-order datagrams are counted in ``stats`` and skipped.

        Raises
        ------
        RuntimeError
            If the driver is not open.
        """
        if self._sock is None:
            raise RuntimeError("driver is not open")
        deadline = time.monotonic() + max(0.0, timeout)
        while True:
            remaining = deadline - time.monotonic()
            try:
                data, src = self._sock.recvfrom(2048)
            except BlockingIOError:
                if remaining <= 0:
                    return None
                r, _, _ = select.select([self._sock], [], [], remaining)
                if not r:
                    return None
                continue
            except OSError:  # e.g. ICMP port unreachable from an earlier send, closed socket
                if remaining <= 0:
                    return None
                continue
            now = time.monotonic()
            if src != self._device_addr:
                self.stats.rx_foreign += 1
                continue
            try:
                d = proto.unpack_sensor(data, auth=self.auth)
            except proto.AuthenticationError as exc:
                self._refused(exc)
                continue
            except proto.ProtocolError as exc:
                self.stats.rx_errors += 1
                self.stats.last_error = str(exc)
                continue
            if self.guard is not None:
                prev = self.guard.peer_newest
                try:
                    self.guard.accept(d.seq, d.echo)
                except proto.AuthenticationError as exc:
                    self._refused(exc)
                    if exc.kind == au.UNCONFIRMED and self.stats.sent == 0:
                        self.write_command(0.0, neutral=True)  # the start-up round trip: 0 V, echoing the device
                    continue
                if prev is not None:
                    self.stats.lost += d.seq - prev - 1
                self.stats.received += 1
                return calibrate(d, self.calibration, now)
            if self._last_seq is not None:
                if not proto.seq_newer(d.seq, self._last_seq):
                    self.stats.out_of_order += 1
                    continue
                self.stats.lost += ((d.seq - self._last_seq) & 0xFFFFFFFF) - 1
            self._last_seq = d.seq
            self.stats.received += 1
            return calibrate(d, self.calibration, now)

    def _refused(self, exc) -> None:
        kind = getattr(exc, "kind", au.FORGED)
        setattr(self.stats, kind, getattr(self.stats, kind) + 1)
        if kind != au.OUT_OF_ORDER:
            self.stats.last_refusal = f"{kind}: {exc}"

    def write_command(self, volts: float, neutral: bool = False, estop: bool = False) -> float:
        """Send a valve command.

        Parameters
        ----------
        volts : float
            Command [V], clamped to +-10 V and quantised to a DAC code; non-finite: 0 V, neutral.
        neutral : bool, optional
            Ask the device for 0 V (neutral flag).
        estop : bool, optional
            Set the e-stop flag (implies neutral).

        Returns
        -------
        float
            The voltage the device will output [V] (0 V when neutral). A failed send is recorded in
            ``stats.last_error``.

        Raises
        ------
        RuntimeError
            If the driver is not open.
        """
        if self._sock is None:
            raise RuntimeError("driver is not open")
        if not math.isfinite(volts):
            volts, neutral = 0.0, True
        neutral = neutral or estop or volts == 0.0
        code = volts_to_dac(volts)
        flags = (proto.CMD_FLAG_NEUTRAL if neutral else 0) | (proto.CMD_FLAG_ESTOP if estop else 0)
        if self.guard is not None:
            data = proto.pack_command(self.guard.next_seq(), time.monotonic_ns(), code, flags, auth=self.auth,
                                      echo=self.guard.echo)
        else:
            self._tx_seq = (self._tx_seq + 1) & 0xFFFFFFFF
            data = proto.pack_command(self._tx_seq, time.monotonic_ns(), code, flags)
        try:
            self._sock.sendto(data, self._device_addr)
            self.stats.sent += 1
        except OSError as exc:
            self.stats.last_error = f"send failed: {exc.strerror}"
        return 0.0 if neutral else dac_to_volts(code)
