"""The channels a diagnosis judges and the balances (subsystems) they belong to: the one table.

A *balance* is a subsystem of the plant predicted from the measured signals of the others
(:mod:`.balances`); a *channel* is one residual series of a balance:

===========  ==========  =====  ===============================================================
balance      channel     unit   residual
===========  ==========  =====  ===============================================================
valve        ``x_v``     V      measured spool minus the valve model driven by the command
hydraulic    ``p1``      Pa     measured chamber-1 pressure minus the windowed hydraulic replay
hydraulic    ``p2``      Pa     the same for chamber 2
force        ``force``   N      force-balance equation error outside stick-slip bursts
===========  ==========  =====  ===============================================================
"""
from __future__ import annotations

SUBSYSTEMS = ("valve", "hydraulic", "force")
CHANNELS = ("x_v", "p1", "p2", "force")
SUBSYSTEM_CHANNELS = {"valve": ("x_v",), "hydraulic": ("p1", "p2"), "force": ("force",)}
CHANNEL_UNITS = {"x_v": "V", "p1": "Pa", "p2": "Pa", "force": "N"}
CHANNEL_WORDS = {"x_v": "spool x_v (valve balance)", "p1": "chamber pressure p1 (hydraulic balance)",
                 "p2": "chamber pressure p2 (hydraulic balance)", "force": "force balance"}
PRESSURE_CHANNELS = ("p1", "p2")


def channels_of(subsystems) -> tuple:
    """The channels of the balances ``subsystems``, in :data:`CHANNELS` order.

    Parameters
    ----------
    subsystems : iterable of str
        Balance names out of :data:`SUBSYSTEMS`.

    Returns
    -------
    tuple of str
        Channel names (``x_v``, ``p1``, ``p2``, ``force``) of those balances.
    """
    wanted = {c for s in subsystems for c in SUBSYSTEM_CHANNELS[s]}
    return tuple(c for c in CHANNELS if c in wanted)
