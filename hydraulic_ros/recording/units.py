"""Plausibility checks for the units of a recording (design: docs/guide/recordings.md).

A recording is in SI units: pressures in Pa gauge (1e4..2e6 Pa on this rig,
supply 1.38e6 Pa), positions in m (stroke 0.1524 m, docs/design/plant_model.md), spool
position and command in V (+-10 V). Each function returns a one-line problem
description, or ``None`` when the values look right. They only catch units
that are plainly wrong (bar/psi/MPa for Pa, mm for m, raw counts for V).
"""
from __future__ import annotations

import numpy as np

DEFAULT_STROKE = 0.1524  # m, thesis table 2.1
PRESSURE_PA_FLOOR = 2000.0  # below this peak, a pressurised rig is not in Pa
PRESSURE_MIN_LEVEL = 0.05  # a bar/psi/MPa reading of a pressurised rig exceeds this
VOLT_LIMIT = 12.0  # V, valve signals are +-10 V


def _peak(values) -> float:
    v = np.asarray(values, dtype=float)
    return float(np.max(np.abs(v))) if v.size else 0.0


def pressure_unit_problem(name: str, values, other=None) -> str | None:
    """``"p1 looks like bar or psi, expected Pa ..."`` or None.

    Flags a channel when the peak magnitude over this channel and ``other``
    (the other chamber, if given) stays below ~2000 yet above 0.05: a
    pressurised rig in bar (~14), psi (~200) or MPa (~1.4). An unpressurised
    rig in Pa reads ~0 (exactly, in simulation) or exceeds 2000 through sensor
    noise (2e3 Pa std, docs/design/plant_model.md), so it is not flagged.

    Parameters
    ----------
    name : str
        Channel name.
    values : array_like
        The channel [expected Pa].
    other : array_like, optional
        The other chamber's channel [expected Pa].

    Returns
    -------
    str or None
        The problem, or None.
    """
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return None
    both = v if other is None else np.concatenate([v, np.asarray(other, dtype=float)])
    peak = _peak(both)
    if PRESSURE_MIN_LEVEL <= peak < PRESSURE_PA_FLOOR:
        return (f"{name} looks like bar or psi, expected Pa (max |{name}| = {_peak(v):.6g}; "
                f"gauge Pa on this rig is 1e4..2e6; bar x 1e5, psi x 6894.76, MPa x 1e6)")
    return None


def position_unit_problem(name: str, values, stroke: float = DEFAULT_STROKE) -> str | None:
    """``"x_p looks like millimetres, expected metres ..."`` or None.

    Flags positions beyond 3 strokes (or beyond 2 m): a 0.1524 m stroke in mm
    reads up to ~152.

    Parameters
    ----------
    name : str
        Channel name.
    values : array_like
        The channel [expected m].
    stroke : float, optional
        Cylinder stroke [m].

    Returns
    -------
    str or None
        The problem, or None.
    """
    peak = _peak(values)
    if peak > min(2.0, 3.0 * stroke):
        return (f"{name} looks like millimetres, expected metres (max |{name}| = {peak:.6g}; "
                f"stroke is {stroke:g} m)")
    return None


def voltage_unit_problem(name: str, values, limit: float = VOLT_LIMIT) -> str | None:
    """``"x_v reaches 250 V, way outside +-12 V ..."`` or None (valve signals are +-10 V).

    Parameters
    ----------
    name : str
        Channel name.
    values : array_like
        The channel [expected V].
    limit : float, optional
        Largest plausible magnitude [V].

    Returns
    -------
    str or None
        The problem, or None.
    """
    peak = _peak(values)
    if peak > limit:
        return (f"{name} reaches {peak:.6g} V, way outside +-{limit:g} V "
                f"(expected the valve signal in volts, not mV or counts)")
    return None
