"""The thesis' proportional controller (section 5.4, figures 5.11-5.12) as the baseline.

The thesis used "a proportional controller of gain 10" on its LVDT signals
(volts of the piston LVDT per volt of valve command). With the DTR-451 scale
of 14 V over the 0.1524 m stroke that is 10 * 14/0.1524 = 918.6 V/m in SI,
which is also what reproduces the thesis' piston gain K = 0.2 1/s
(K = 0.2 LVDT-V/s per valve V; see docs/design/errata.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .sliding_mode import CC_KIND, CC_KP, KIND_PROPORTIONAL, N_CC, GainError

LVDT_VOLTS_PER_METRE = 14.0 / 0.1524
THESIS_PROPORTIONAL_GAIN = 10.0 * LVDT_VOLTS_PER_METRE  # V/m


@dataclass(frozen=True)
class ProportionalGains:
    """u = gain (x_d - x_p) with ``gain`` in V/m."""

    gain: float = THESIS_PROPORTIONAL_GAIN

    def to_array(self) -> np.ndarray:
        """Gains as the controller configuration array of the numba law.

        Returns
        -------
        numpy.ndarray
            ``N_CC`` values: the kind and ``gain`` [V/m] in their slots.

        Raises
        ------
        GainError
            If ``gain`` is not a finite number > 0 V/m.
        """
        if not (math.isfinite(self.gain) and self.gain > 0):
            raise GainError(f"proportional gain = {self.gain!r} must be > 0 V/m")
        c = np.zeros(N_CC)
        c[CC_KIND] = KIND_PROPORTIONAL
        c[CC_KP] = self.gain
        return c
