"""Command safety of the hardware bridge (pure logic; the caller passes the time).

:class:`BridgeSafety` turns the latest valve command into the voltage that may
reach the valve. In order of precedence, 0 V is sent when

1. the e-stop is latched (``estop()``; only ``reset()`` clears it, and only
   while the requested command is within ``reset_threshold`` of 0 V),
2. no sensor sample is known or the last one is older than ``sensor_timeout``
   (the soft limits cannot be enforced blind),
3. no command has arrived yet, or none within ``watchdog_timeout`` (watchdog),
4. the last command was NaN/inf (refused; it counts as a fresh 0 V command),
5. the piston is at or beyond a soft limit and the command drives further
   into that end (``u > 0`` extends towards ``soft_limit_max``, ``u < 0``
   retracts towards ``soft_limit_min``); commands away from the end pass.

``command()`` / ``update()`` return ``(volts, reason)`` with ``reason`` None
when the command passes. Each override is an *episode*: its start is queued
once as a log line (``pop_events()``), and so is its end.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

ESTOP = "estop"
SENSOR_STALE = "sensor_stale"
NO_COMMAND = "no_command"
WATCHDOG = "watchdog"
NAN_COMMAND = "nan_command"
SOFT_LIMIT_MAX = "soft_limit_max"
SOFT_LIMIT_MIN = "soft_limit_min"


@dataclass
class SafetyConfig:
    watchdog_timeout: float = 0.05  # s
    soft_limit_min: float = 0.002  # m, 2 mm above the bottom end
    soft_limit_max: float = 0.1504  # m, 2 mm below the top end of the 0.1524 m stroke
    sensor_timeout: float = 0.1  # s
    reset_threshold: float = 0.05  # V

    def check(self) -> None:
        """Raise ValueError (one line) for an unusable configuration."""
        for name in ("watchdog_timeout", "sensor_timeout"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0 s, got {v}")
        if not (math.isfinite(self.reset_threshold) and self.reset_threshold >= 0):
            raise ValueError(f"reset_threshold must be >= 0 V, got {self.reset_threshold}")
        if not (math.isfinite(self.soft_limit_min) and math.isfinite(self.soft_limit_max)
                and self.soft_limit_min < self.soft_limit_max):
            raise ValueError(f"soft_limit_min ({self.soft_limit_min}) must be below soft_limit_max ({self.soft_limit_max})")


class BridgeSafety:
    def __init__(self, config: SafetyConfig | None = None, **kwargs):
        self.config = config or SafetyConfig(**kwargs)
        self.config.check()
        self._u = 0.0  # last accepted (finite) command
        self._t_cmd: float | None = None
        self._nan = False
        self._x_p: float | None = None
        self._t_x: float | None = None
        self._estop = False
        self._reason: str | None = NO_COMMAND
        self._events: list[str] = []
        self.counts = {ESTOP: 0, WATCHDOG: 0, NAN_COMMAND: 0, SOFT_LIMIT_MAX: 0, SOFT_LIMIT_MIN: 0, SENSOR_STALE: 0}

    # --- inputs ---------------------------------------------------------------
    def command(self, u: float, now: float) -> tuple[float, str | None]:
        """A new valve command (V) arrived at ``now`` (s)."""
        u = float(u)
        self._t_cmd = now
        if math.isfinite(u):
            self._u, self._nan = u, False
        else:
            if not self._nan:
                self.counts[NAN_COMMAND] += 1
            self._u, self._nan = 0.0, True
        return self.update(now)

    def sensor(self, x_p: float, now: float) -> None:
        """A new piston position (m) was measured at ``now``."""
        if math.isfinite(x_p):
            self._x_p, self._t_x = float(x_p), now

    def estop(self, now: float) -> tuple[float, str | None]:
        self._estop = True
        return self.update(now)

    def reset(self, now: float) -> tuple[bool, str]:
        """Try to clear a latched e-stop; refused unless the request is ~0 V."""
        if not self._estop:
            return True, "e-stop was not latched"
        req = self.requested(now)
        if abs(req) > self.config.reset_threshold:
            return False, (f"e-stop reset refused: requested command {req:+.3f} V, "
                           f"must be within {self.config.reset_threshold:g} V of 0")
        self._estop = False
        self.update(now)
        return True, "e-stop reset"

    # --- state ----------------------------------------------------------------
    @property
    def estopped(self) -> bool:
        return self._estop

    @property
    def reason(self) -> str | None:
        """Why the output is currently overridden (None: command passes)."""
        return self._reason

    def requested(self, now: float) -> float:
        """The command the controller asks for now (0 V when stale or refused)."""
        if self._t_cmd is None or now - self._t_cmd > self.config.watchdog_timeout:
            return 0.0
        return self._u

    def pop_events(self) -> list[str]:
        ev, self._events = self._events, []
        return ev

    def update(self, now: float) -> tuple[float, str | None]:
        """Evaluate at ``now``: ``(volts_to_send, reason_or_None)``."""
        c = self.config
        reason = None
        if self._estop:
            reason = ESTOP
        elif self._t_x is None or now - self._t_x > c.sensor_timeout:
            reason = SENSOR_STALE
        elif self._t_cmd is None:
            reason = NO_COMMAND
        elif now - self._t_cmd > c.watchdog_timeout:
            reason = WATCHDOG
        elif self._nan:
            reason = NAN_COMMAND
        elif self._u > 0 and self._x_p >= c.soft_limit_max:
            reason = SOFT_LIMIT_MAX
        elif self._u < 0 and self._x_p <= c.soft_limit_min:
            reason = SOFT_LIMIT_MIN
        if reason != self._reason:
            self._transition(reason, now)
        return (0.0, reason) if reason is not None else (self._u, None)

    def _transition(self, reason: str | None, now: float) -> None:
        c = self.config
        old = self._reason
        self._reason = reason
        if reason in self.counts and reason != NAN_COMMAND:
            self.counts[reason] += 1
        text = {
            ESTOP: "e-stop latched: valve at 0 V until reset",
            SENSOR_STALE: f"no sensor sample within {c.sensor_timeout:g} s: valve at 0 V",
            WATCHDOG: f"watchdog: no valve command within {c.watchdog_timeout:g} s: valve at 0 V",
            NAN_COMMAND: "non-finite valve command refused: valve at 0 V",
            SOFT_LIMIT_MAX: (f"soft limit: x_p = {self._x_p:.4f} m >= {c.soft_limit_max:g} m and u = {self._u:+.3f} V "
                             "extends: valve at 0 V") if reason == SOFT_LIMIT_MAX else "",
            SOFT_LIMIT_MIN: (f"soft limit: x_p = {self._x_p:.4f} m <= {c.soft_limit_min:g} m and u = {self._u:+.3f} V "
                             "retracts: valve at 0 V") if reason == SOFT_LIMIT_MIN else "",
        }
        if reason is None:
            if old not in (None, NO_COMMAND):
                self._events.append(f"{old} cleared: commands pass again")
        elif reason != NO_COMMAND:
            self._events.append(text[reason])
