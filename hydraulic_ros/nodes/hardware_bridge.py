"""hardware_bridge: DAQ unit <-> ROS 2 graph (UDP protocol of ``drivers/protocol.py``), a lifecycle node.

Hardware semantics as ros2_control's hardware components (``ros2 lifecycle set
/hydraulic/hardware_bridge configure`` ..., or ``hydraulic-lifecycle`` where the
ros2 CLI is not installed):

* **unconfigured** (start): no transport, no sensor topics. The transport and
  calibration parameters may be changed here.
* **configure** reads the DAQ key (``auth_key_file``; a missing key, or a file
  readable by group or others, fails the transition with one line), opens the
  transport (binds ``local_port``; a failure is logged and the transition
  fails) and starts the reader thread.
* **inactive**: sensors publish (``joint_states``, the chamber and supply
  pressures, one stamp per sample); the valve is held at 0 V.
* **activate**: valve commands from ``valve_command`` pass through
  :class:`~hydraulic_ros.drivers.safety.BridgeSafety` (watchdog, NaN refusal,
  soft stroke limits), ramped in over ``ramp_in_time`` (0: at once).
* **deactivate**: 0 V, sensors go on. **cleanup** closes the transport;
  **shutdown** (or SIGINT/SIGTERM) sends 0 V and closes it.
* **e-stop** (``estop``, std_msgs/Bool true): latches, 0 V at once, and the
  bridge deactivates; ``activate`` is refused while latched. A **reset**
  (``estop_reset`` true) clears the latch and leaves the bridge inactive at 0 V
  until the next ``activate``; with ``reset_reactivates`` (needs
  ``ramp_in_time`` > 0) the reset re-activates it with the ramp-in. A reset
  works whatever the controller is commanding at that moment: it never moves
  the valve.

The DAQ link is authenticated (``drivers/auth.py``, ``docs/design/udp_protocol.md``):
forged, unsigned, replayed and too-old datagrams are refused, never published
and never reach the valve; they are counted on ``bridge_diagnostics``
(``topics.BRIDGE_DIAGNOSTICS_FIELDS``, 1 Hz) and logged at most once a second.
``allow_unauthenticated: true`` speaks protocol version 1 without a MAC, with a
warning at start.

The reader thread re-evaluates the safety state every sample, so a watchdog
trip reaches the valve within one sample period, and re-sends the current
output as a keep-alive (``keepalive_period``). Every safety event is logged once
per episode. ``initial_state`` (read-only; ``unconfigured``, ``inactive`` or
``active``) makes the bridge take those transitions itself at start-up (a
failure then ends the node with one line, exit 2).

    hardware_bridge --ros-args --params-file config/hardware_bridge.yaml
"""
from __future__ import annotations

import math
import threading
import time

from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from std_msgs.msg import Bool, Float64, Float64MultiArray

from .. import topics
from ..drivers.auth import default_key_path, load_key
from ..drivers.calibration import (PISTON_LVDT_GAIN, PISTON_LVDT_OFFSET, PRESSURE_FULL_SCALE, SHUNT_RESISTANCE,
                                   Calibration)
from ..drivers.protocol import SENSOR_FLAG_DEVICE_WATCHDOG
from ..drivers.safety import BridgeSafety, SafetyConfig
from ..drivers.transport import DaqDriver, UdpDaqDriver
from ..exceptions import AuthenticationError, NodeStartupError
from .cdr import serialize_float64_multiarray
from .messages import SensorSamplePublisher
from .param_table import Param, ParamTable
from .qos import COMMAND_QOS, ESTOP_QOS, STATUS_QOS
from .realtime import apply_realtime_from_env
from .spin import run_node

SAFETY_NAMES = ("watchdog_timeout", "sensor_timeout", "soft_limit_min", "soft_limit_max", "ramp_in_time")
CALIBRATION_NAMES = ("piston_lvdt_gain", "piston_lvdt_offset", "spool_lvdt_gain", "spool_lvdt_offset", "shunt_resistance",
                     "pressure_full_scale")
INITIAL_STATES = ("unconfigured", "inactive", "active")

PARAMS = ParamTable(
    # --- DAQ unit: read at configure ---
    Param("device_host", str, "127.0.0.1", "address of the DAQ unit", unconfigured_only=True),
    Param("device_port", int, 49152, "UDP port of the DAQ unit (commands)", low=1, high=65535, unconfigured_only=True),
    Param("local_host", str, "127.0.0.1", "local address to bind for sensor datagrams", unconfigured_only=True),
    Param("local_port", int, 49153, "local UDP port for sensor datagrams", low=1, high=65535, unconfigured_only=True),
    Param("publish_supply", bool, True, "publish the supply transducer (supply/pressure)", unconfigured_only=True),
    Param("auth_key_file", str, "", "shared DAQ key file (hex, mode 0600; drivers/auth.py); empty: "
          "$HYDRAULIC_ROS_DAQ_KEY or ~/.config/hydraulic_ros/daq.key", unconfigured_only=True),
    Param("allow_unauthenticated", bool, False, "speak the DAQ protocol version 1 without a MAC (an isolated link "
          "only: anyone who can send UDP to the bridge could fake sensor data); warns at start", unconfigured_only=True),
    Param("keepalive_period", float, 0.02, "re-send the current output at least this often", "s", low=1e-3, high=1.0),
    Param("initial_state", str, "unconfigured", "lifecycle state the bridge takes by itself at start-up",
          choices=INITIAL_STATES, read_only=True),
    # --- safety (drivers/safety.py) ---
    Param("watchdog_timeout", float, 0.05, "0 V when no valve command within this time", "s", low=1e-3, high=10.0,
          rebuild="safety"),
    Param("sensor_timeout", float, 0.1, "0 V when no sensor sample within this time", "s", low=1e-3, high=10.0,
          rebuild="safety"),
    Param("soft_limit_min", float, 0.002, "below this x_p retracting commands are zeroed", "m", low=-1.0, high=10.0,
          rebuild="safety"),
    Param("soft_limit_max", float, 0.1504, "above this x_p extending commands are zeroed", "m", low=-1.0, high=10.0,
          rebuild="safety"),
    Param("ramp_in_time", float, 0.0, "after each activation the command limit ramps from 0 to 10 V over this time "
          "(0: commands pass at once)", "s", low=0.0, high=60.0, rebuild="safety"),
    Param("reset_reactivates", bool, False, "an e-stop reset re-activates the bridge with the ramp-in (needs "
          "ramp_in_time > 0); false: it stays inactive until the next activate", rebuild="safety"),
    # --- calibration (thesis chapter II) ---
    Param("piston_lvdt_gain", float, PISTON_LVDT_GAIN, "piston LVDT gain (DTR-451: 0.1524 m / 14 V)", "m/V", low=-1.0,
          high=1.0, rebuild="calibration"),
    Param("piston_lvdt_offset", float, PISTON_LVDT_OFFSET, "piston position at 0 V", "m", low=-10.0, high=10.0,
          rebuild="calibration"),
    Param("spool_lvdt_gain", float, 1.0, "spool LVDT gain", "V/V", low=-100.0, high=100.0, rebuild="calibration"),
    Param("spool_lvdt_offset", float, 0.0, "spool position at 0 V", "V", low=-10.0, high=10.0, rebuild="calibration"),
    Param("shunt_resistance", float, SHUNT_RESISTANCE, "4-20 mA shunt resistor", "Ohm", low=1.0, high=500.0,
          rebuild="calibration"),
    Param("pressure_full_scale", float, PRESSURE_FULL_SCALE, "transducer pressure at 20 mA (PX215-300GI: 300 psi)", "Pa",
          low=1.0, high=1e9, rebuild="calibration"),
)


def build_safety(v) -> tuple[SafetyConfig, bool]:
    """Command safety of the bridge's parameters.

    Parameters
    ----------
    v : mapping
        Parameter values by name: ``SAFETY_NAMES`` (timeouts, ramp-in time [s], soft limits [m]) and
        ``reset_reactivates``.

    Returns
    -------
    tuple
        (:class:`~hydraulic_ros.drivers.safety.SafetyConfig`, whether a reset reactivates).

    Raises
    ------
    ValueError
        One line: an unusable configuration, or ``reset_reactivates`` without ``ramp_in_time`` > 0 s.
    """
    cfg = SafetyConfig(**{k: v[k] for k in SAFETY_NAMES}).check()
    if v["reset_reactivates"] and cfg.ramp_in_time <= 0:
        raise ValueError("reset_reactivates needs ramp_in_time > 0 s (a reset must never jump the valve to the "
                         "controller's command)")
    return cfg, bool(v["reset_reactivates"])


def build_calibration(v) -> Calibration:
    """Sensor calibration of the bridge's parameters.

    Parameters
    ----------
    v : mapping
        Parameter values by name: ``CALIBRATION_NAMES`` (LVDT gains [m/V] and offsets [m],
        ``shunt_resistance`` [Ohm], ``pressure_full_scale`` [Pa]).

    Returns
    -------
    Calibration
        The calibration of the DAQ channels.

    Raises
    ------
    ValueError
        One line: a shunt that puts 20 mA above the 10 V ADC range, or a zero gain.
    """
    if 20e-3 * v["shunt_resistance"] > 10.0:
        raise ValueError(f"parameter shunt_resistance: {v['shunt_resistance']:g} Ohm puts 20 mA above the 10 V ADC range; "
                         "allowed range 1..500 Ohm")
    return Calibration.from_values(**{k: v[k] for k in CALIBRATION_NAMES})


class HardwareBridge(LifecycleNode):
    """The DAQ unit <-> ROS 2 graph bridge, a lifecycle node with ros2_control's hardware semantics.

    Publishes ``joint_states`` (piston x_p m, spool x_v V), ``chamber_1/pressure``,
    ``chamber_2/pressure``, ``supply/pressure`` (Pa gauge; one stamp per sample, configured only) and
    ``bridge_diagnostics`` (the DAQ link's counters, 1 Hz); subscribes to ``valve_command`` (V),
    ``estop`` and ``estop_reset`` (std_msgs/Bool).

    Parameters
    ----------
    driver : DaqDriver, optional
        A driver to use instead of the UDP one (tests).
    **node_kwargs
        Passed to :class:`rclpy.lifecycle.LifecycleNode` (``context``, ``parameter_overrides``, ...).

    Notes
    -----
    ROS parameters: :data:`PARAMS` (DAQ address and ports, the key file and ``allow_unauthenticated``
    read at configure; watchdog, sensor timeout, soft limits in m, ramp-in in s; the calibration).
    Lifecycle: unconfigured (no transport) -> configure (key, transport, reader thread; sensors
    publish, 0 V) -> activate (commands pass through
    :class:`~hydraulic_ros.drivers.safety.BridgeSafety`) -> deactivate (0 V) -> cleanup / shutdown
    (0 V, transport closed). SIGINT/SIGTERM send 0 V three times before the process exits.
    """

    PROGRAM = "hardware_bridge"

    def __init__(self, driver: DaqDriver | None = None, **node_kwargs):
        node_kwargs.setdefault("namespace", topics.DEFAULT_NAMESPACE)
        super().__init__("hardware_bridge", **node_kwargs)
        self.driver = None
        self._injected_driver = driver
        self._stop = threading.Event()
        self._thread = None
        self._lock = threading.Lock()
        self.sensors = None
        self.params_binding = b = PARAMS.bind(self, {"safety": build_safety, "calibration": build_calibration},
                                              self._apply, writable=self._writable)
        cfg, _ = b.built["safety"]
        self.safety = BridgeSafety(cfg)
        self.calibration = b.built["calibration"]
        self._last_sent: tuple[float, bool] | None = None
        self._t_sent = -math.inf
        self._faults: tuple[str, ...] = ()
        self._device_wd = False
        self._rx_errors_logged = 0
        self._refusals_logged = 0
        self.samples = 0
        self.pub_link = self.create_publisher(Float64MultiArray, topics.BRIDGE_DIAGNOSTICS, STATUS_QOS)
        self.create_subscription(Float64, topics.VALVE_COMMAND, self._on_command, COMMAND_QOS)
        self.create_subscription(Bool, topics.ESTOP, self._on_estop, ESTOP_QOS)
        self.create_subscription(Bool, topics.ESTOP_RESET, self._on_estop_reset, ESTOP_QOS)
        v = b.values
        self.get_logger().info(f"hardware bridge (unconfigured) for DAQ {v['device_host']}:{v['device_port']}, "
                               f"watchdog {cfg.watchdog_timeout:g} s, soft limits {cfg.soft_limit_min:g}.."
                               f"{cfg.soft_limit_max:g} m")
        initial = v["initial_state"]
        for label, trigger in (("inactive", self.trigger_configure), ("active", self.trigger_activate)):
            if INITIAL_STATES.index(initial) >= INITIAL_STATES.index(label):
                if trigger() != TransitionCallbackReturn.SUCCESS:
                    self.destroy_node()
                    raise NodeStartupError(f"initial_state {initial}: {self._failure or 'transition failed'}")

    _failure = ""  # why the last transition failed (start-up error line)

    # --- parameters (PARAMS) ----------------------------------------------------------
    def lifecycle_state(self) -> str:
        """Current lifecycle state label (``"unconfigured"``, ``"inactive"``, ``"active"``, ...)."""
        return self._state_machine.current_state[1]

    def _writable(self, entry) -> str | None:
        if entry.unconfigured_only and self.lifecycle_state() != "unconfigured":
            return f"read at configure: set it while unconfigured (now {self.lifecycle_state()}; cleanup first)"
        return None

    def _apply(self, changes, built) -> None:
        with self._lock:
            if "safety" in built:
                self.safety.config = built["safety"][0]
            if "calibration" in built:
                self.calibration = built["calibration"]
                if self.driver is not None:
                    self.driver.calibration = self.calibration

    @property
    def value(self):
        """Current parameter values by name (SI units, as the parameter table)."""
        return self.params_binding.values

    # --- lifecycle --------------------------------------------------------------------
    def on_configure(self, state) -> TransitionCallbackReturn:
        """Lifecycle configure: load the DAQ key, open the driver, start the reader; sensors publish,
        the valve stays at 0 V. Returns SUCCESS, or FAILURE (logged) when the key or the port fails.
        """
        v = self.value
        key = None
        if not v["allow_unauthenticated"] and self._injected_driver is None:
            try:
                key = load_key(v["auth_key_file"] or None)
            except AuthenticationError as exc:
                self._failure = str(exc)
                self.get_logger().error(f"configure failed: {exc}")
                return TransitionCallbackReturn.FAILURE
        elif v["allow_unauthenticated"]:
            self.get_logger().warning("DAQ link UNAUTHENTICATED (allow_unauthenticated): protocol version 1 without a "
                                      "MAC; anyone who can send UDP to local_port can fake sensor data")
        drv = self._injected_driver or UdpDaqDriver(v["device_host"], v["device_port"], v["local_port"],
                                                    self.calibration, local_host=v["local_host"], key=key)
        try:
            drv.open()
        except OSError as exc:
            self._failure = str(exc)
            self.get_logger().error(f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        drv.calibration = self.calibration
        self.driver = drv
        self.sensors = SensorSamplePublisher(self, v["publish_supply"])
        self._stop.clear()
        self._thread = threading.Thread(target=self._reader, name="daq_reader", daemon=True)
        self._thread.start()
        auth = f"authenticated, key {v['auth_key_file'] or default_key_path()}" if key is not None else "unauthenticated"
        self.get_logger().info(f"configured: DAQ {v['device_host']}:{v['device_port']}, listening on "
                               f"{v['local_host']}:{v['local_port']} ({auth}); inactive: sensors publish, valve at 0 V")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        """Lifecycle activate: commands [V] pass the safety gate from now on. Returns SUCCESS, or FAILURE
        when the safety refuses (e.g. latched e-stop, stale sensors).
        """
        now = time.monotonic()
        with self._lock:
            ok, text = self.safety.activate(now)
            if ok:
                self._send(*self.safety.update(now), now, force=True)
        if not ok:
            self._failure = text
            self.get_logger().warning(text)
            return TransitionCallbackReturn.FAILURE
        self.get_logger().info(text)
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        """Lifecycle deactivate: the valve is held at 0 V, sensors keep publishing. Returns SUCCESS."""
        now = time.monotonic()
        with self._lock:
            self._send(*self.safety.deactivate(now), now, force=True)
        self.get_logger().info("inactive: valve held at 0 V, sensors publish")
        return TransitionCallbackReturn.SUCCESS

    def _close_transport(self) -> None:
        """Stop the reader, 0 V (three times: UDP), close the transport, remove the sensor publishers."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
        with self._lock:
            self.safety.deactivate(time.monotonic())
            if self.driver is not None:
                try:
                    for _ in range(3):
                        self.driver.write_command(0.0, neutral=True, estop=self.safety.estopped)
                    self.driver.close()
                except Exception:  # noqa: BLE001 - the valve must get 0 V whatever the driver does
                    pass
                self.driver = None
            self._last_sent = None
        if self.sensors is not None:
            for p in self.sensors.publishers():
                try:
                    self.destroy_publisher(p)
                except Exception:  # noqa: BLE001 - context already gone
                    pass
            self.sensors = None

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        """Lifecycle cleanup: close the transport (back to unconfigured). Returns SUCCESS."""
        self._close_transport()
        self.get_logger().info("unconfigured: transport closed")
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        """Lifecycle shutdown: close the transport. Returns SUCCESS."""
        self._close_transport()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state) -> TransitionCallbackReturn:
        """Lifecycle error: valve at 0 V, transport closed (unconfigured). Returns SUCCESS."""
        self._close_transport()
        self.get_logger().error("error: valve at 0 V, transport closed (unconfigured)")
        return TransitionCallbackReturn.SUCCESS

    # --- command path -----------------------------------------------------------------
    def _send(self, volts: float, reason, now: float, force: bool = False) -> None:
        """Caller holds the lock."""
        if self.driver is not None:
            key = (volts, self.safety.estopped)
            if force or key != self._last_sent or now - self._t_sent >= self.value["keepalive_period"]:
                self.driver.write_command(volts, neutral=reason is not None, estop=self.safety.estopped)
                self._last_sent, self._t_sent = key, now
        for ev in self.safety.pop_events():
            self.get_logger().warning(ev)

    def _on_command(self, msg: Float64) -> None:
        now = time.monotonic()
        with self._lock:
            self._send(*self.safety.command(msg.data, now), now)

    def _on_estop(self, msg: Bool) -> None:
        if not msg.data:
            return
        now = time.monotonic()
        with self._lock:
            self._send(*self.safety.estop(now), now, force=True)
        if self.lifecycle_state() == "active":
            self.trigger_deactivate()

    def _on_estop_reset(self, msg: Bool) -> None:
        if not msg.data:
            return
        now = time.monotonic()
        with self._lock:
            ok, text = self.safety.reset(now)
            self._send(*self.safety.update(now), now, force=True)
        if not ok:
            self.get_logger().info(text)
            return
        reactivate = self.params_binding.built["safety"][1]
        self.get_logger().warning(text if not reactivate else "e-stop reset: re-activating with the ramp-in")
        if reactivate and self.lifecycle_state() == "inactive":
            self.trigger_activate()

    # --- sensor path ------------------------------------------------------------------
    def _reader(self) -> None:
        t_stats = time.monotonic()
        drv, sensors = self.driver, self.sensors
        while not self._stop.is_set():
            try:
                s = drv.read_sample(timeout=0.005)
            except Exception as exc:  # noqa: BLE001 - keep the valve safe whatever the driver does
                self.get_logger().error(f"driver read failed: {exc}", throttle_duration_sec=1.0)
                time.sleep(0.01)
                s = None
            now = time.monotonic()
            if s is not None:
                try:
                    t_ns = self.get_clock().now().nanoseconds
                    sensors.publish(t_ns // 1_000_000_000, t_ns % 1_000_000_000, s.x_p, s.x_v, s.p1, s.p2, s.p_supply)
                    self.samples += 1
                except Exception:  # noqa: BLE001 - context shut down by a signal: stop quietly
                    if not self.context.ok():
                        break
                    raise
            with self._lock:
                if self._stop.is_set():
                    break
                if s is not None:
                    self.safety.sensor(s.x_p, now)
                self._send(*self.safety.update(now), now)
            if s is not None:
                self._check_sample(s)
            if now - t_stats > 1.0:
                t_stats = now
                self._link_report(drv)

    def _link_report(self, drv) -> None:
        """Once a second: the link's counters on ``bridge_diagnostics``, and one log line per kind of
        refusal that grew (throttled by construction)."""
        st = drv.stats
        if st.rx_errors > self._rx_errors_logged:
            self.get_logger().warning(f"{st.rx_errors - self._rx_errors_logged} bad datagrams refused "
                                      f"(last: {st.last_error})")
            self._rx_errors_logged = st.rx_errors
        if st.refused() > self._refusals_logged:
            self.get_logger().warning(f"{st.refused() - self._refusals_logged} datagrams refused by the link's "
                                      f"authentication (forged {st.forged}, unsigned {st.unsigned}, replayed "
                                      f"{st.replayed}, too old {st.too_old} in all; last: {st.last_refusal})")
            self._refusals_logged = st.refused()
        values = [float(getattr(st, f)) for f in topics.BRIDGE_DIAGNOSTICS_FIELDS[:-1]]
        values.append(1.0 if getattr(drv, "auth", None) is not None else 0.0)
        try:
            self.pub_link.publish(serialize_float64_multiarray(values))
        except Exception:  # noqa: BLE001 - context shut down by a signal
            pass

    def _check_sample(self, s) -> None:
        if s.faults != self._faults:
            if s.faults:
                self.get_logger().warning(f"sensor fault (loop current outside 3.6..21 mA): {', '.join(s.faults)}")
            else:
                self.get_logger().info("sensor faults cleared")
            self._faults = s.faults
        wd = bool(s.flags & SENSOR_FLAG_DEVICE_WATCHDOG)
        if wd != self._device_wd:
            self._device_wd = wd
            if wd:
                self.get_logger().warning("device reports its own command watchdog tripped")

    # --- shutdown ---------------------------------------------------------------------
    def destroy_node(self):
        """Close the transport, then destroy the node; returns what rclpy's ``destroy_node`` returns."""
        self._close_transport()
        return super().destroy_node()


def main(args=None):
    """Entry point of the ``hardware_bridge`` node; returns the exit code (2: cannot start)."""
    apply_realtime_from_env()
    return run_node(HardwareBridge, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())
