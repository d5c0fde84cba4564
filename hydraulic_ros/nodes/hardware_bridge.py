"""hardware_bridge: DAQ unit <-> ROS 2 graph (UDP protocol of ``drivers/protocol.py``).

A reader thread takes calibrated samples from the driver and publishes, with
one stamp per sample, ``/hydraulic/joint_states`` and the chamber (and supply)
pressures. Valve commands from ``/hydraulic/valve_command`` go through
:class:`~hydraulic_ros.drivers.safety.BridgeSafety` (watchdog, NaN refusal,
soft stroke limits, latched e-stop) to the device; the reader thread also
re-evaluates the safety state every cycle, so a watchdog trip reaches the valve
within one sample period, and re-sends the current output as a keep-alive.
Every safety event is logged once per episode. On shutdown the valve gets 0 V.

    hardware_bridge --ros-args --params-file config/hardware_bridge.yaml
"""
from __future__ import annotations

import math
import threading
import time

from rclpy.node import Node
from std_msgs.msg import Bool, Float64

from .. import topics
from ..drivers.calibration import (PISTON_LVDT_GAIN, PISTON_LVDT_OFFSET, PRESSURE_FULL_SCALE, SHUNT_RESISTANCE,
                                   Calibration)
from ..drivers.protocol import SENSOR_FLAG_DEVICE_WATCHDOG
from ..drivers.safety import BridgeSafety, SafetyConfig
from ..drivers.transport import DaqDriver, UdpDaqDriver
from .common import (COMMAND_QOS, ESTOP_QOS, NodeStartupError, SensorSamplePublisher, apply_realtime_from_env,
                     declare_parameter, run_node)

SAFETY_PARAMS = ("watchdog_timeout", "sensor_timeout", "soft_limit_min", "soft_limit_max", "reset_threshold")


class HardwareBridge(Node):
    PROGRAM = "hardware_bridge"

    def __init__(self, driver: DaqDriver | None = None, **node_kwargs):
        super().__init__("hardware_bridge", **node_kwargs)
        self.driver = None
        self._stop = threading.Event()
        self._thread = None
        dp = lambda *a, **k: declare_parameter(self, *a, **k)  # noqa: E731
        host = dp("device_host", "127.0.0.1", "address of the DAQ unit", read_only=True)
        port = dp("device_port", 49152, "UDP port of the DAQ unit (commands)", low=1, high=65535, read_only=True)
        local_host = dp("local_host", "127.0.0.1", "local address to bind for sensor datagrams", read_only=True)
        local_port = dp("local_port", 49153, "local UDP port for sensor datagrams", low=1, high=65535, read_only=True)
        cfg = SafetyConfig(
            watchdog_timeout=dp("watchdog_timeout", 0.05, "0 V when no valve command within this time", low=1e-3, high=10.0, unit="s"),
            sensor_timeout=dp("sensor_timeout", 0.1, "0 V when no sensor sample within this time", low=1e-3, high=10.0, unit="s"),
            soft_limit_min=dp("soft_limit_min", 0.002, "below this x_p retracting commands are zeroed", low=-1.0, high=10.0, unit="m"),
            soft_limit_max=dp("soft_limit_max", 0.1504, "above this x_p extending commands are zeroed", low=-1.0, high=10.0, unit="m"),
            reset_threshold=dp("reset_threshold", 0.05, "e-stop reset only while |command| is below this", low=0.0, high=10.0, unit="V"),
        )
        keepalive = dp("keepalive_period", 0.02, "re-send the current output at least this often", low=1e-3, high=1.0, unit="s", read_only=True)
        cal = dict(
            piston_lvdt_gain=dp("piston_lvdt_gain", PISTON_LVDT_GAIN, "piston LVDT gain (DTR-451: 0.1524 m / 14 V)", low=-1.0, high=1.0, unit="m/V", read_only=True),
            piston_lvdt_offset=dp("piston_lvdt_offset", PISTON_LVDT_OFFSET, "piston position at 0 V", low=-10.0, high=10.0, unit="m", read_only=True),
            spool_lvdt_gain=dp("spool_lvdt_gain", 1.0, "spool LVDT gain", low=-100.0, high=100.0, unit="V/V", read_only=True),
            spool_lvdt_offset=dp("spool_lvdt_offset", 0.0, "spool position at 0 V", low=-10.0, high=10.0, unit="V", read_only=True),
            shunt_resistance=dp("shunt_resistance", SHUNT_RESISTANCE, "4-20 mA shunt resistor", low=1.0, high=500.0, unit="Ohm", read_only=True),
            pressure_full_scale=dp("pressure_full_scale", PRESSURE_FULL_SCALE, "transducer pressure at 20 mA (PX215-300GI: 300 psi)", low=1.0, high=1e9, unit="Pa", read_only=True),
        )
        self.publish_supply = dp("publish_supply", True, "publish the supply transducer", read_only=True)
        try:
            cfg.check()
            self.safety = BridgeSafety(cfg)
            self.calibration = Calibration.from_values(**cal)
        except ValueError as exc:
            raise NodeStartupError(str(exc)) from None
        if 20e-3 * cal["shunt_resistance"] > 10.0:
            raise NodeStartupError(f"parameter shunt_resistance: {cal['shunt_resistance']:g} Ohm puts 20 mA above the "
                                   "10 V ADC range; allowed range 1..500 Ohm")
        self.keepalive = keepalive
        self._lock = threading.Lock()
        self._last_sent: tuple[float, bool] | None = None
        self._t_sent = -math.inf
        self._faults: tuple[str, ...] = ()
        self._device_wd = False
        self._rx_errors_logged = 0
        self.samples = 0

        self.driver = driver or UdpDaqDriver(host, port, local_port, self.calibration, local_host=local_host)
        try:
            self.driver.open()
        except OSError as exc:
            raise NodeStartupError(str(exc)) from None

        self.sensors = SensorSamplePublisher(self, self.publish_supply)
        self.create_subscription(Float64, topics.VALVE_COMMAND, self._on_command, COMMAND_QOS)
        self.create_subscription(Bool, topics.ESTOP, self._on_estop, ESTOP_QOS)
        self.create_subscription(Bool, topics.ESTOP_RESET, self._on_estop_reset, ESTOP_QOS)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        self._thread = threading.Thread(target=self._reader, name="daq_reader", daemon=True)
        self._thread.start()
        self.get_logger().info(f"bridge to DAQ {host}:{port}, listening on {local_host}:{local_port}, "
                               f"watchdog {cfg.watchdog_timeout:g} s, soft limits {cfg.soft_limit_min:g}..{cfg.soft_limit_max:g} m")

    # --- parameters -------------------------------------------------------------------
    def _validate_parameters(self, params):
        from rcl_interfaces.msg import SetParametersResult

        values = {k: getattr(self.safety.config, k) for k in SAFETY_PARAMS}
        for p in params:
            if p.name in values:
                values[p.name] = p.value
        try:
            SafetyConfig(**values).check()
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params):
        with self._lock:
            for p in params:
                if p.name in SAFETY_PARAMS:
                    setattr(self.safety.config, p.name, float(p.value))
                    self.get_logger().info(f"{p.name} set to {p.value:g}")

    # --- command path -----------------------------------------------------------------
    def _send(self, volts: float, reason, now: float, force: bool = False) -> None:
        """Caller holds the lock."""
        key = (volts, self.safety.estopped)
        if force or key != self._last_sent or now - self._t_sent >= self.keepalive:
            self.driver.write_command(volts, neutral=reason is not None, estop=self.safety.estopped)
            self._last_sent, self._t_sent = key, now
        for ev in self.safety.pop_events():
            self.get_logger().warning(ev)

    def _on_command(self, msg: Float64) -> None:
        now = time.monotonic()
        with self._lock:
            volts, reason = self.safety.command(msg.data, now)
            self._send(volts, reason, now)

    def _on_estop(self, msg: Bool) -> None:
        if not msg.data:
            return
        now = time.monotonic()
        with self._lock:
            volts, reason = self.safety.estop(now)
            self._send(volts, reason, now, force=True)

    def _on_estop_reset(self, msg: Bool) -> None:
        if not msg.data:
            return
        now = time.monotonic()
        with self._lock:
            was = self.safety.estopped
            ok, text = self.safety.reset(now)
            volts, reason = self.safety.update(now)
            self._send(volts, reason, now, force=True)
        if was and ok:
            self.get_logger().info(text)
        elif was:  # rclpy refuses two severities from one call site
            self.get_logger().warning(text)

    # --- sensor path ------------------------------------------------------------------
    def _reader(self) -> None:
        t_stats = time.monotonic()
        while not self._stop.is_set():
            try:
                s = self.driver.read_sample(timeout=0.005)
            except Exception as exc:  # noqa: BLE001 - keep the valve safe whatever the driver does
                self.get_logger().error(f"driver read failed: {exc}")
                time.sleep(0.01)
                s = None
            now = time.monotonic()
            if s is not None:
                try:
                    self._publish(s)
                except Exception:  # noqa: BLE001 - context shut down by a signal: stop quietly
                    if not self.context.ok():
                        break
                    raise
            with self._lock:
                if s is not None:
                    self.safety.sensor(s.x_p, now)
                volts, reason = self.safety.update(now)
                self._send(volts, reason, now)
            if s is not None:
                self._check_sample(s)
            if now - t_stats > 1.0:
                t_stats = now
                st = self.driver.stats
                if st.rx_errors > self._rx_errors_logged:
                    self.get_logger().warning(f"{st.rx_errors - self._rx_errors_logged} bad datagrams refused "
                                           f"(last: {st.last_error})")
                    self._rx_errors_logged = st.rx_errors

    def _publish(self, s) -> None:
        t_ns = self.get_clock().now().nanoseconds
        self.sensors.publish(t_ns // 1_000_000_000, t_ns % 1_000_000_000, s.x_p, s.x_v, s.p1, s.p2, s.p_supply)
        self.samples += 1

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
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        if self.driver is not None:
            try:
                for _ in range(3):
                    self.driver.write_command(0.0, neutral=True, estop=getattr(self, "safety", None) is not None and self.safety.estopped)
                self.driver.close()
            except Exception:  # noqa: BLE001
                pass
            self.driver = None
        return super().destroy_node()


def main(args=None):
    apply_realtime_from_env()
    return run_node(HardwareBridge, args)


if __name__ == "__main__":
    import sys

    sys.exit(main())
