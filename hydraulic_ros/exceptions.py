"""Every error the package raises on purpose, in one module (after python-control's ``exceptions``).

Each carries a one-line message that names what is wrong (file, column, parameter, allowed
range); the command-line tools print it as ``PROG: error: MESSAGE`` and exit non-zero. The
modules that raise them re-export their own (``model.parameters.ParameterError`` is this
``ParameterError``), so either import works.
"""
from __future__ import annotations


class HydraulicRosError(Exception):
    """Base of the package's own errors; the message is one line."""


class ParameterError(HydraulicRosError, ValueError):
    """A parameter set or file that cannot be used (key, value, allowed range)."""


class GainError(HydraulicRosError, ValueError):
    """Controller gains that the controller refuses."""


class RecordingError(HydraulicRosError, ValueError):
    """A recording that cannot be used (file, column, row)."""


class IdentificationError(HydraulicRosError, ValueError):
    """Data that cannot serve an identification experiment."""


class ProtocolError(HydraulicRosError, ValueError):
    """A DAQ datagram that does not follow the protocol."""


class AuthenticationError(ProtocolError):
    """A DAQ datagram refused by the link's authentication (``drivers/auth.py``), or an unusable key
    file. ``kind``: ``forged``, ``unsigned``, ``replayed``, ``too_old``, ``out_of_order``,
    ``unconfirmed`` (the receivers' counters), or ``key`` for the key file."""

    def __init__(self, message: str, kind: str = "key"):
        super().__init__(message)
        self.kind = kind


class NodeStartupError(HydraulicRosError):
    """A node's configuration that it cannot start with."""


class CliError(HydraulicRosError):
    """Bad command-line input: printed as one line, exit code 2."""


class GraphError(HydraulicRosError, RuntimeError):
    """The node graph a command drives failed (a node died or stalled, a setpoint or a sample did not
    arrive, a node refused a request): printed as one line, exit code 1."""


class IntegrationError(HydraulicRosError, RuntimeError):
    """The simulator could not meet its error test even at its smallest substep and with its
    fallback methods. ``t`` is the simulated time [s] of the failing step, ``state`` the last
    accepted state ``(x_v, x_v', x_p, v_p, p1, p2, z)``; no result past ``t`` is returned."""

    def __init__(self, message: str, t: float = float("nan"), state=None):
        super().__init__(message)
        self.t = t
        self.state = state
