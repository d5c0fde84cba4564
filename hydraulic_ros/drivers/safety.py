"""Command safety of the hardware bridge (pure logic; the caller passes the time).

:class:`BridgeSafety` turns the latest valve command into the voltage that may
reach the valve, with the hardware semantics of ros2_control's lifecycle: a
command passes only while the bridge is *active*. In order of precedence, 0 V
is sent when

1. the e-stop is latched (``estop()``; ``reset()`` clears the latch and leaves
   the bridge inactive, so the valve stays at 0 V until the next
   ``activate()``),
2. the bridge is not active (unconfigured or inactive: sensors publish, the
   valve is held at 0 V),
3. no sensor sample is known or the last one is older than ``sensor_timeout``
   (the soft limits cannot be enforced blind),
4. no command has arrived yet, or none within ``watchdog_timeout`` (watchdog),
5. the last command was NaN/inf (refused; it counts as a fresh 0 V command),
6. the piston is at or beyond a soft limit and the command drives further
   into that end (``u > 0`` extends towards ``soft_limit_max``, ``u < 0``
   retracts towards ``soft_limit_min``); commands away from the end pass.

A command that passes is limited, for ``ramp_in_time`` after each activation,
to ``|u| <= 10 V * (t - t_activate) / ramp_in_time``: the valve ramps in from
0 V to the controller's command instead of jumping to it (0 s: no ramp).

Why the reset needs no "command near 0 V" condition any more: the old rule
(reset only while the controller asked for < 0.05 V) made a reset impossible
with a live controller (6 of 6 refused; only 17 % of a holding controller's
commands fall in that band). Now a reset never moves the valve: it stays at
0 V until an explicit activate, or ramps in.

``command()`` / ``update()`` return ``(volts, reason)`` with ``reason`` None
when the command passes. Each override is an *episode*: its start is queued
once as a log line (``pop_events()``), and so is its end.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

ESTOP = "estop"
INACTIVE = "inactive"
SENSOR_STALE = "sensor_stale"
NO_COMMAND = "no_command"
WATCHDOG = "watchdog"
NAN_COMMAND = "nan_command"
SOFT_LIMIT_MAX = "soft_limit_max"
SOFT_LIMIT_MIN = "soft_limit_min"
FULL_SCALE = 10.0  # V, the valve's command range (+-), the ramp's end


@dataclass
class SafetyConfig:
    """Limits of :class:`BridgeSafety`.

    Attributes
    ----------
    watchdog_timeout : float
        Longest time without a command before the valve gets 0 V [s].
    soft_limit_min, soft_limit_max : float
        Piston positions beyond which commands driving further into that end get 0 V [m].
    sensor_timeout : float
        Oldest sensor sample the soft limits may rely on [s].
    ramp_in_time : float
        Time over which commands ramp in after an activation [s] (0: at once).
    """

    watchdog_timeout: float = 0.05  # s
    soft_limit_min: float = 0.002  # m, 2 mm above the bottom end
    soft_limit_max: float = 0.1504  # m, 2 mm below the top end of the 0.1524 m stroke
    sensor_timeout: float = 0.1  # s
    ramp_in_time: float = 0.0  # s, after an activation commands ramp in over this time (0: at once)

    def check(self) -> "SafetyConfig":
        """Raise ValueError (one line) for an unusable configuration."""
        for name in ("watchdog_timeout", "sensor_timeout"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0 s, got {v}")
        if not (math.isfinite(self.ramp_in_time) and self.ramp_in_time >= 0):
            raise ValueError(f"ramp_in_time must be >= 0 s, got {self.ramp_in_time}")
        if not (math.isfinite(self.soft_limit_min) and math.isfinite(self.soft_limit_max)
                and self.soft_limit_min < self.soft_limit_max):
            raise ValueError(f"soft_limit_min ({self.soft_limit_min}) must be below soft_limit_max ({self.soft_limit_max})")
        return self


class BridgeSafety:
    """The command gate of the hardware bridge: the voltage [V] that may reach the valve.

    Parameters
    ----------
    config : SafetyConfig, optional
        Limits (None: a ``SafetyConfig`` of ``kwargs``), checked.
    active : bool, optional
        Start active (commands pass) rather than inactive.
    **kwargs
        ``SafetyConfig`` fields when ``config`` is None.

    Raises
    ------
    ValueError
        If the configuration is unusable (:meth:`SafetyConfig.check`).
    """

    def __init__(self, config: SafetyConfig | None = None, active: bool = False, **kwargs):
        self.config = (config or SafetyConfig(**kwargs)).check()
        self._u = 0.0  # last accepted (finite) command
        self._t_cmd: float | None = None
        self._nan = False
        self._x_p: float | None = None
        self._t_x: float | None = None
        self._estop = False
        self._active = bool(active)
        self._t_active = -math.inf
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

    def activate(self, now: float) -> tuple[bool, str]:
        """Let commands pass (ramped in over ``ramp_in_time``); refused while the e-stop is latched."""
        if self._estop:
            return False, "activate refused: the e-stop is latched (reset it first)"
        self._active, self._t_active = True, now
        self.update(now)
        return True, "active: commands pass" + (f" (ramped in over {self.config.ramp_in_time:g} s)"
                                                if self.config.ramp_in_time > 0 else "")

    def deactivate(self, now: float) -> tuple[float, str | None]:
        """Hold the valve at 0 V (sensors go on)."""
        self._active = False
        return self.update(now)

    def estop(self, now: float) -> tuple[float, str | None]:
        """Latch the e-stop: 0 V until :meth:`reset` and a new :meth:`activate`."""
        self._estop = True
        self._active = False
        return self.update(now)

    def reset(self, now: float) -> tuple[bool, str]:
        """Clear a latched e-stop; the valve stays at 0 V (inactive) until the next activate."""
        if not self._estop:
            return False, "e-stop reset: the e-stop was not latched"
        self._estop = False
        self.update(now)
        return True, "e-stop reset: valve held at 0 V until the next activate"

    # --- state ----------------------------------------------------------------
    @property
    def estopped(self) -> bool:
        """True while the e-stop is latched (the valve gets 0 V)."""
        return self._estop

    @property
    def active(self) -> bool:
        """True while the bridge is active (commands may pass)."""
        return self._active

    @property
    def reason(self) -> str | None:
        """Why the output is currently overridden (None: command passes)."""
        return self._reason

    def pop_events(self) -> list[str]:
        """The queued override start/end log lines since the last call (and clear them)."""
        ev, self._events = self._events, []
        return ev

    def ramp_limit(self, now: float) -> float:
        """The largest ``|u|`` (V) allowed at ``now`` by the ramp-in after the last activation."""
        T = self.config.ramp_in_time
        if T <= 0.0:
            return math.inf
        return FULL_SCALE * min(1.0, max(0.0, (now - self._t_active) / T))

    def update(self, now: float) -> tuple[float, str | None]:
        """Evaluate at ``now``: ``(volts_to_send, reason_or_None)``."""
        c = self.config
        reason = None
        if self._estop:
            reason = ESTOP
        elif not self._active:
            reason = INACTIVE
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
        if reason is not None:
            return 0.0, reason
        lim = self.ramp_limit(now)
        return min(lim, max(-lim, self._u)), None

    def _transition(self, reason: str | None, now: float) -> None:
        c = self.config
        old = self._reason
        self._reason = reason
        if reason in self.counts and reason != NAN_COMMAND:
            self.counts[reason] += 1
        text = {
            ESTOP: "e-stop latched: valve at 0 V until reset and activate",
            INACTIVE: "inactive: valve held at 0 V",
            SENSOR_STALE: f"no sensor sample within {c.sensor_timeout:g} s: valve at 0 V",
            WATCHDOG: f"watchdog: no valve command within {c.watchdog_timeout:g} s: valve at 0 V",
            NAN_COMMAND: "non-finite valve command refused: valve at 0 V",
            SOFT_LIMIT_MAX: (f"soft limit: x_p = {self._x_p:.4f} m >= {c.soft_limit_max:g} m and u = {self._u:+.3f} V "
                             "extends: valve at 0 V") if reason == SOFT_LIMIT_MAX else "",
            SOFT_LIMIT_MIN: (f"soft limit: x_p = {self._x_p:.4f} m <= {c.soft_limit_min:g} m and u = {self._u:+.3f} V "
                             "retracts: valve at 0 V") if reason == SOFT_LIMIT_MIN else "",
        }
        if reason is None:
            if old not in (None, NO_COMMAND, INACTIVE):
                self._events.append(f"{old} cleared: commands pass again")
        elif reason not in (NO_COMMAND, INACTIVE):
            self._events.append(text[reason])
