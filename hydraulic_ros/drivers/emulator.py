"""Device emulator: a stand-in DAQ unit that speaks ``protocol.py`` over UDP.

Backed by :class:`~hydraulic_ros.sim.integrator.PlantSimulator`, it runs at a
fixed wall-clock rate (default 1 kHz). Each tick it applies the latest command
datagram received (DAC code -> volts, or exactly 0 V with the NEUTRAL/ESTOP
flags), advances the plant by one period, adds seeded white sensor noise
(design page: LVDT 5e-6 m, pressures 2e3 Pa, spool 5e-3 V), converts the
values to raw ADC counts through the inverse calibration and sends one sensor
datagram to the bridge.

If the simulator cannot meet its tolerance (``IntegrationError``) the emulator
prints one line, drives 0 V and sends no sensor datagrams (the bridge's sensor
timeout then holds the valve at 0 V too); it tries one step with 0 V every
0.1 s and resumes sending once a step succeeds.

The device has its own command watchdog (``device_watchdog``, default 0.5 s,
0 disables): without any command datagram for that long it drives 0 V and sets
``SENSOR_FLAG_DEVICE_WATCHDOG``. It is a last line of defence, independent of
the bridge's (much shorter) watchdog.

A status request datagram (``HYDQ``) sent to the device port is answered with a
JSON status (last applied command, counters, true state): tests use it to see
what the valve really gets. It carries no command and is not authenticated.

The link is authenticated (protocol version 2, ``auth.py``) with the key of
``--key-file`` (default ``$HYDRAULIC_ROS_DAQ_KEY`` or
``~/.config/hydraulic_ros/daq.key``; ``--make-key`` creates one, mode 0600):
a command datagram moves the valve only if its MAC verifies, its sequence
number is new and it echoes one of the emulator's recent sensor numbers;
refusals are counted in the status (``refused``). ``--allow-unauthenticated``
speaks version 1 without a MAC, with a warning.

    device_emulator --make-key
    device_emulator --port 49152 --bridge-port 49153 --rate 1000 --position 0.05
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import socket
import sys
import threading
import time
from collections import deque

import numpy as np

from ..exceptions import AuthenticationError, IntegrationError
from . import auth as au
from . import protocol as proto
from .calibration import Calibration, dac_to_volts, volts_to_counts
from ..arguments import OneLineParser

NOISE_X_P = 5e-6  # m
NOISE_P = 2e3  # Pa
NOISE_X_V = 5e-3  # V
RETRY_PERIOD = 0.1  # s, between attempts to step a failed simulator (with 0 V)


class DeviceEmulator:
    """Emulated DAQ unit over UDP (module docstring). ``start()`` runs it in a thread, ``run()`` in
    the caller's.

    Parameters
    ----------
    params : PlantParameters, optional
        The emulated plant (default: the package configuration).
    port, bridge_host, bridge_port, host :
        Device UDP port to bind on ``host`` (0: any free one, see :attr:`port`) and where sensor
        datagrams go.
    rate : float
        Sample rate, Hz (1..20000).
    position : float
        Initial piston position, m.
    seed, noise :
        White sensor noise (LVDT 5e-6 m, pressures 2e3 Pa, spool 5e-3 V) and its seed.
    device_watchdog : float
        s without a command datagram before the device drives 0 V (0: off).
    key : bytes or None
        Shared DAQ key: authenticated protocol version 2; None: version 1 without a MAC.
    """

    def __init__(self, params=None, port: int = 0, bridge_host: str = "127.0.0.1", bridge_port: int = 49153,
                 rate: float = 1000.0, position: float = 0.05, calibration: Calibration | None = None,
                 seed: int = 1, noise: bool = True, device_watchdog: float = 0.5, host: str = "127.0.0.1",
                 history: int = 4096, key: bytes | None = None):
        from ..model.parameters import load_parameters
        from ..sim.integrator import PlantSimulator

        self.params = params if params is not None else load_parameters()
        if not (math.isfinite(rate) and 1.0 <= rate <= 20000.0):
            raise ValueError(f"rate must be within 1..20000 Hz, got {rate}")
        stroke = self.params["stroke"]
        if not (math.isfinite(position) and 0.0 <= position <= stroke):
            raise ValueError(f"position must be within 0..{stroke:g} m (the stroke), got {position}")
        self.sim = PlantSimulator(self.params, position=position)
        self.rate = float(rate)
        self.dt = 1.0 / self.rate
        self.cal = calibration or Calibration()
        self.rng = np.random.default_rng(seed)
        self.noise = bool(noise)
        self.device_watchdog = float(device_watchdog)
        self.bridge_addr = (bridge_host, int(bridge_port))
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind((host, int(port)))
        except OSError as exc:
            self.sock.close()
            raise OSError(f"cannot bind UDP port {port}: {exc.strerror}") from None
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.seq = 0
        self.samples_sent = 0
        self.u_applied = 0.0
        self.last_code: int | None = None
        self.last_flags = 0
        self.commands = 0
        self.rx_errors = 0
        self.overruns = 0
        self.watchdog_tripped = False
        self.failed = False  # the simulator could not meet its tolerance (IntegrationError): 0 V, no datagrams
        self._t_retry = 0.0
        self._t_last_cmd: float | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.lock = threading.Lock()
        self.history: deque = deque(maxlen=history)  # (seq, true state copy, u applied)
        self.set_key(key)
        self.refused = {k: 0 for k in (*au.REFUSALS, au.OUT_OF_ORDER)}  # authentication refusals by kind

    def set_key(self, key: bytes | None) -> None:
        """Authenticate the link with ``key`` (a new session: new sequence numbers); None: version 1."""
        self.auth = au.Authenticator(key) if key is not None else None
        self.guard = au.LinkGuard(au.initial_sequence()) if key is not None else None

    # --- one tick ---------------------------------------------------------------
    def _drain(self, now: float) -> None:
        while True:
            try:
                data, src = self.sock.recvfrom(2048)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # ICMP unreachable from a previous send: bridge not up yet
                continue
            if proto.is_status_request(data):
                try:
                    self.sock.sendto(proto.pack_status_reply(self.status()), src)
                except OSError:
                    pass
                continue
            try:
                c = proto.unpack_command(data, auth=self.auth)
                if self.guard is not None:
                    self.guard.accept(c.seq, c.echo)
            except AuthenticationError as exc:
                self.refused[exc.kind] = self.refused.get(exc.kind, 0) + 1
                continue
            except proto.ProtocolError:
                self.rx_errors += 1
                continue
            self.commands += 1
            self._t_last_cmd = now
            self.last_code, self.last_flags = c.dac_code, c.flags
            self.u_applied = 0.0 if c.flags & (proto.CMD_FLAG_NEUTRAL | proto.CMD_FLAG_ESTOP) else dac_to_volts(c.dac_code)

    def tick(self, now: float | None = None) -> None:
        """One device sample: serve pending commands and status requests, step the plant, send a sensor datagram.

        Parameters
        ----------
        now : float, optional
            Monotonic time [s] of the tick (None: ``time.monotonic()``); it drives the device watchdog.
            The valve gets 0 V while the watchdog is tripped or the simulator has failed (then no
            datagram is sent until it steps again).
        """
        now = time.monotonic() if now is None else now
        with self.lock:
            self._drain(now)
            self.watchdog_tripped = (self.device_watchdog > 0 and self._t_last_cmd is not None
                                     and now - self._t_last_cmd > self.device_watchdog)
            u = 0.0 if self.watchdog_tripped or self.failed else self.u_applied
            if self.failed and now < self._t_retry:
                return  # the simulator failed: valve at 0 V, no sensor datagram (nothing valid to send)
            try:
                y = self.sim.step(u, self.dt)
            except IntegrationError as exc:
                if not self.failed:
                    print(f"device_emulator: simulator failed at t = {getattr(exc, 't', math.nan):.6f} s ({exc}): "
                          "valve to 0 V, no sensor datagrams until it steps again", file=sys.stderr, flush=True)
                self.failed = True
                self.u_applied = 0.0
                self._t_retry = now + RETRY_PERIOD
                return
            if self.failed:
                self.failed = False
                print(f"device_emulator: simulator steps again at t = {self.sim.t:.6f} s", file=sys.stderr, flush=True)
            self.seq = self.guard.next_seq() if self.guard is not None else (self.seq + 1) & 0xFFFFFFFF
            self.history.append((self.seq, y.copy(), u))
            counts = self.counts_for(y)
            flags = (proto.SENSOR_FLAG_DEVICE_WATCHDOG if self.watchdog_tripped else 0) | \
                    (proto.SENSOR_FLAG_ESTOP if self.last_flags & proto.CMD_FLAG_ESTOP else 0)
            data = proto.pack_sensor(self.seq, int(self.sim.t * 1e9), counts, flags, auth=self.auth,
                                     echo=self.guard.echo if self.guard is not None else 0)
            self.samples_sent += 1
        try:
            self.sock.sendto(data, self.bridge_addr)
        except OSError:
            pass

    def counts_for(self, y) -> list[int]:
        """True state -> raw ADC counts (noise added when enabled)."""
        x_v, x_p, p1, p2 = float(y[0]), float(y[2]), float(y[4]), float(y[5])
        ps = float(self.params["supply_pressure"])
        if self.noise:
            n = self.rng.standard_normal(5)
            x_p += NOISE_X_P * n[0]
            x_v += NOISE_X_V * n[1]
            p1 += NOISE_P * n[2]
            p2 += NOISE_P * n[3]
            ps += NOISE_P * n[4]
        c = self.cal
        return [volts_to_counts(c.piston.to_volts(x_p)), volts_to_counts(c.spool.to_volts(x_v)),
                volts_to_counts(c.p1.to_volts(p1)), volts_to_counts(c.p2.to_volts(p2)),
                volts_to_counts(c.supply.to_volts(ps))]

    def status(self) -> dict:
        """Device status for a status request: counters, flags, and the true state
        (``x_v``, ``x_p`` [m], ``v_p`` [m/s], ``p1``, ``p2``, ``p_supply`` [Pa], ``t`` [s], ``u_applied`` [V]).
        """
        y = self.sim.state
        return {"seq": self.seq, "t": self.sim.t, "u_applied": self.u_applied, "dac_code": self.last_code,
                "flags": self.last_flags, "commands": self.commands, "rx_errors": self.rx_errors,
                "device_watchdog_tripped": self.watchdog_tripped, "overruns": self.overruns, "sim_failed": self.failed,
                "authenticated": self.auth is not None, "refused": dict(self.refused),
                "x_v": float(y[0]), "x_p": float(y[2]), "v_p": float(y[3]), "p1": float(y[4]), "p2": float(y[5]),
                "p_supply": float(self.params["supply_pressure"])}

    def true_state(self, seq: int):
        """``(state, u)`` of the sample ``seq`` (None when no longer in the history)."""
        with self.lock:
            for s, y, u in reversed(self.history):
                if s == seq:
                    return y, u
        return None

    # --- loop -------------------------------------------------------------------
    def run(self, duration: float | None = None) -> None:
        """Tick at ``rate`` on the wall clock until ``stop()`` or ``duration`` s."""
        t0 = time.monotonic()
        nxt = t0
        while not self._stop.is_set():
            now = time.monotonic()
            if duration is not None and now - t0 >= duration:
                break
            if now < nxt:
                time.sleep(min(nxt - now, 0.01))
                continue
            self.tick(now)
            nxt += self.dt
            if now - nxt > 0.02:  # more than 20 ms behind: count and resynchronise
                self.overruns += 1
                nxt = now + self.dt

    def start(self) -> "DeviceEmulator":
        """Run :meth:`run` in a daemon thread; returns the emulator."""
        self._thread = threading.Thread(target=self.run, name="device_emulator", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread started by :meth:`start` (waits up to 2 s)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None

    def close(self) -> None:
        """Stop and close the UDP socket."""
        self.stop()
        self.sock.close()


def query_status(host: str, port: int, timeout: float = 1.0) -> dict:
    """Ask a running emulator for its status (raises TimeoutError).

    Parameters
    ----------
    host : str
        Emulator address.
    port : int
        Its UDP port.
    timeout : float, optional
        Longest wait for the reply [s].

    Returns
    -------
    dict
        The status (SI units, :meth:`DeviceEmulator.status`).

    Raises
    ------
    TimeoutError
        Without a reply within ``timeout``.
    """
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.settimeout(timeout)
        s.sendto(proto.pack_status_request(), (host, int(port)))
        deadline = time.monotonic() + timeout
        while True:
            s.settimeout(max(1e-3, deadline - time.monotonic()))
            try:
                data, _ = s.recvfrom(65536)
            except socket.timeout:
                raise TimeoutError(f"no status reply from {host}:{port} within {timeout} s") from None
            try:
                return proto.unpack_status_reply(data)
            except proto.ProtocolError:
                continue
    finally:
        s.close()


def _port(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 1 <= v <= 65535:
        raise argparse.ArgumentTypeError(f"{v} outside 1..65535")
    return v


def _float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite")
    return v


def main(argv=None) -> int:
    """Command line of the emulated DAQ unit (``device_emulator``)."""
    ap = OneLineParser(prog="device_emulator", description="Emulated DAQ unit for the hardware bridge (UDP).")
    ap.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    ap.add_argument("--port", type=_port, default=49152, help="device UDP port: commands in, status requests (default 49152)")
    ap.add_argument("--bridge-host", default="127.0.0.1", help="where sensor datagrams go (default 127.0.0.1)")
    ap.add_argument("--bridge-port", type=_port, default=49153, help="bridge UDP port (default 49153)")
    ap.add_argument("--rate", type=_float, default=1000.0, help="sample rate, Hz, 1..20000 (default 1000)")
    ap.add_argument("--params", metavar="FILE", default=None, help="plant parameter file (default: package config)")
    ap.add_argument("--position", type=_float, default=0.05, help="initial piston position, m (default 0.05)")
    ap.add_argument("--duration", type=_float, default=None, help="stop after this many seconds (default: run until signalled)")
    ap.add_argument("--device-watchdog", type=_float, default=0.5, help="device's own command watchdog, s, 0 = off (default 0.5)")
    ap.add_argument("--seed", type=int, default=1, help="noise seed (default 1)")
    ap.add_argument("--no-noise", action="store_true", help="send noise-free samples")
    ap.add_argument("--key-file", default=None, help="shared DAQ key (hex, mode 0600; default "
                    "$HYDRAULIC_ROS_DAQ_KEY or ~/.config/hydraulic_ros/daq.key)")
    ap.add_argument("--make-key", nargs="?", const="", default=None, metavar="FILE",
                    help="create a new random key file (default path as --key-file; kept if it exists) and exit")
    ap.add_argument("--allow-unauthenticated", action="store_true",
                    help="speak protocol version 1 without a MAC (an isolated link only; warns)")
    a = ap.parse_args(argv)
    if a.make_key is not None:
        return _make_key(a.make_key or a.key_file)
    if a.duration is not None and a.duration <= 0:
        ap.error("--duration must be > 0 s")
    if a.device_watchdog < 0:
        ap.error("--device-watchdog must be >= 0 s")
    from ..model.parameters import ParameterError, load_parameters

    try:
        params = load_parameters(a.params)
        emu = DeviceEmulator(params, port=a.port, bridge_host=a.bridge_host, bridge_port=a.bridge_port, rate=a.rate,
                             position=a.position, seed=a.seed, noise=not a.no_noise,
                             device_watchdog=a.device_watchdog, host=a.host)
        key = None if a.allow_unauthenticated else au.load_key(a.key_file)
        emu.set_key(key)
    except (ParameterError, ValueError, OSError) as exc:
        print(f"device_emulator: error: {exc}", file=sys.stderr)
        return 2

    def _stop(signum, frame):  # noqa: ARG001
        emu._stop.set()

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    if key is None:
        print("device_emulator: warning: UNAUTHENTICATED link (--allow-unauthenticated): anyone who can send UDP "
              "to this port can move the valve", file=sys.stderr, flush=True)
    print(f"device_emulator: port {emu.port}, sending to {a.bridge_host}:{a.bridge_port} at {a.rate:g} Hz"
          f"{' (authenticated)' if key is not None else ''}", flush=True)
    try:
        emu.tick()  # compile/warm the kernels before the timed loop
        emu.run(a.duration)
    finally:
        emu.sock.close()
    print(f"device_emulator: stopped after {emu.samples_sent} samples, "
          f"{emu.commands} commands, {emu.rx_errors} bad datagrams, refused {emu.refused}, {emu.overruns} overruns",
          flush=True)
    return 0


def _make_key(path: str | None) -> int:
    """``--make-key``: a new key file, or keep a usable existing one; one line either way."""
    path = os.path.expanduser(path or au.default_key_path())
    try:
        if os.path.exists(path):
            au.load_key(path)
            print(f"device_emulator: key file {path} exists: kept")
            return 0
        print(f"device_emulator: wrote a new key to {au.generate_key_file(path)} (mode 0600); give the bridge the "
              "same file (parameter auth_key_file)")
        return 0
    except (AuthenticationError, OSError) as exc:
        print(f"device_emulator: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
