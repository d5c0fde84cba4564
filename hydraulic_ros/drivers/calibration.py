"""Sensor and actuator calibration of the rig (thesis chapter II), pure functions.

* ADC: 16-bit, +-10 V full scale (dSPACE 1104): ``V = counts * 10/32768``.
* Piston LVDT through the DTR-451 (thesis 2.4): -7..+7 V over the 0.1524 m
  stroke, ``x_p = gain*V + offset`` with gain 0.1524/14 m/V and offset
  0.0762 m, i.e. ``x_p = (V + 7)*0.1524/14``.
* Spool LVDT: the thesis uses the spool position in volts, ``x_v = gain*V + offset``
  with gain 1, offset 0.
* Pressure transducers, Omega PX215-300GI (table 2.4): 4-20 mA for 0-300 psi
  gauge, read as a voltage across a shunt (250 Ohm: 1-5 V);
  ``p = (V/R - 4 mA)/16 mA * 300 psi``, 1 psi = 6894.757 Pa.
* Valve DAC: 12 bit over +-10 V, 4096 codes, code 0 = -10 V, code 4095 = +10 V,
  step 20/4095 V. 0 V itself is not a code (nearest +-2.44 mV); the command
  datagram's NEUTRAL flag asks for an exact 0 V instead.

Each forward function has an inverse, used by the device emulator.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from .protocol import ADC_FULL_SCALE, DAC_MAX_CODE

PSI = 6894.757  # Pa
ADC_COUNTS_PER_VOLT = 32768.0 / ADC_FULL_SCALE
DAC_FULL_SCALE = 10.0  # V, +-
DAC_STEP = 2.0 * DAC_FULL_SCALE / DAC_MAX_CODE  # 20/4095 V
DEFAULT_STROKE = 0.1524
PISTON_LVDT_GAIN = DEFAULT_STROKE / 14.0  # m/V
PISTON_LVDT_OFFSET = 7.0 * DEFAULT_STROKE / 14.0  # m
PRESSURE_FULL_SCALE = 300.0 * PSI  # Pa, PX215-300GI
SHUNT_RESISTANCE = 250.0  # Ohm
LOOP_CURRENT_MIN = 4e-3  # A
LOOP_CURRENT_MAX = 20e-3  # A
# NAMUR NE43: a loop current outside 3.6..21 mA means a broken wire or a failed transducer
LOOP_FAULT_LOW = 3.6e-3
LOOP_FAULT_HIGH = 21e-3


# --- ADC / DAC -----------------------------------------------------------------
def counts_to_volts(counts: int) -> float:
    """ADC counts to the input voltage.

    Parameters
    ----------
    counts : int
        Signed 16-bit ADC reading [counts].

    Returns
    -------
    float
        Input voltage [V] (``ADC_FULL_SCALE`` at 32768 counts).
    """
    return float(counts) / ADC_COUNTS_PER_VOLT


def volts_to_counts(volts: float) -> int:
    """Inverse of :func:`counts_to_volts`, rounded and saturated like a real ADC.

    Parameters
    ----------
    volts : float
        Input voltage [V].

    Returns
    -------
    int
        ADC reading [counts], -32768 .. 32767 (0 for NaN).
    """
    if math.isnan(volts):
        return 0
    c = round(volts * ADC_COUNTS_PER_VOLT)
    return int(min(32767, max(-32768, c)))


def clamp_command(volts: float, limit: float = DAC_FULL_SCALE) -> float:
    """Saturate a valve command to +-limit V; NaN becomes 0 V.

    Parameters
    ----------
    volts : float
        Requested command [V].
    limit : float, optional
        Saturation [V].

    Returns
    -------
    float
        Command [V].
    """
    if math.isnan(volts):
        return 0.0
    return float(min(limit, max(-limit, volts)))


def volts_to_dac(volts: float) -> int:
    """Clamp to +-10 V and quantise to the nearest of the 4096 DAC codes.

    Parameters
    ----------
    volts : float
        Requested command [V].

    Returns
    -------
    int
        DAC code, 0 .. ``DAC_MAX_CODE``.
    """
    v = clamp_command(volts)
    return int(min(DAC_MAX_CODE, max(0, round((v + DAC_FULL_SCALE) / DAC_STEP))))


def dac_to_volts(code: int) -> float:
    """DAC code to the output voltage.

    Parameters
    ----------
    code : int
        DAC code, 0 .. ``DAC_MAX_CODE`` (4095).

    Returns
    -------
    float
        Output voltage [V]: -10 V at code 0, in steps of ``DAC_STEP`` (20/4095 V).
    """
    return -DAC_FULL_SCALE + int(code) * DAC_STEP


def quantise_command(volts: float) -> float:
    """The voltage the DAC actually produces for a requested command.

    Parameters
    ----------
    volts : float
        Requested command [V].

    Returns
    -------
    float
        Output voltage [V].
    """
    return dac_to_volts(volts_to_dac(volts))


# --- LVDT ----------------------------------------------------------------------
@dataclass(frozen=True)
class LinearCalibration:
    """``value = gain*V + offset`` (LVDTs)."""

    gain: float
    offset: float

    def to_si(self, volts: float) -> float:
        """Sensor voltage [V] to the measured value ``gain*V + offset`` [SI, e.g. m]."""
        return self.gain * volts + self.offset

    def to_volts(self, value: float) -> float:
        """Measured value [SI, e.g. m] to the sensor voltage [V] (inverse of :meth:`to_si`)."""
        return (value - self.offset) / self.gain


# --- 4-20 mA pressure transducer -------------------------------------------------
@dataclass(frozen=True)
class LoopTransducer:
    """4-20 mA transducer read across a shunt: V -> Pa gauge."""

    full_scale: float = PRESSURE_FULL_SCALE  # Pa at 20 mA
    shunt: float = SHUNT_RESISTANCE  # Ohm
    zero: float = 0.0  # Pa at 4 mA

    def current(self, volts: float) -> float:
        """Loop current [A] for the voltage across the shunt [V]."""
        return volts / self.shunt

    def to_si(self, volts: float) -> float:
        """Voltage across the shunt [V] to pressure [Pa gauge]: ``zero`` at 4 mA, ``full_scale`` at 20 mA."""
        i = volts / self.shunt
        return self.zero + (i - LOOP_CURRENT_MIN) / (LOOP_CURRENT_MAX - LOOP_CURRENT_MIN) * (self.full_scale - self.zero)

    def to_volts(self, pa: float) -> float:
        """Pressure [Pa gauge] to the voltage across the shunt [V] (inverse of :meth:`to_si`)."""
        i = LOOP_CURRENT_MIN + (pa - self.zero) / (self.full_scale - self.zero) * (LOOP_CURRENT_MAX - LOOP_CURRENT_MIN)
        return i * self.shunt

    def fault(self, volts: float) -> bool:
        """True when the loop current for ``volts`` [V] is outside 3.6 .. 21 mA (NAMUR NE43: broken wire or failed transducer)."""
        i = volts / self.shunt
        return not (LOOP_FAULT_LOW <= i <= LOOP_FAULT_HIGH)


@dataclass(frozen=True)
class Calibration:
    """All channel calibrations of the rig; defaults are the thesis rig's."""

    piston: LinearCalibration = LinearCalibration(PISTON_LVDT_GAIN, PISTON_LVDT_OFFSET)
    spool: LinearCalibration = LinearCalibration(1.0, 0.0)
    p1: LoopTransducer = LoopTransducer()
    p2: LoopTransducer = LoopTransducer()
    supply: LoopTransducer = LoopTransducer()

    @classmethod
    def from_values(cls, piston_lvdt_gain=PISTON_LVDT_GAIN, piston_lvdt_offset=PISTON_LVDT_OFFSET,
                    spool_lvdt_gain=1.0, spool_lvdt_offset=0.0, shunt_resistance=SHUNT_RESISTANCE,
                    pressure_full_scale=PRESSURE_FULL_SCALE) -> "Calibration":
        """Build from the flat parameter names the bridge declares; refuses zero gains."""
        for name, v in (("piston_lvdt_gain", piston_lvdt_gain), ("spool_lvdt_gain", spool_lvdt_gain)):
            if not math.isfinite(v) or v == 0.0:
                raise ValueError(f"{name} must be finite and non-zero, got {v}")
        if not (math.isfinite(shunt_resistance) and shunt_resistance > 0):
            raise ValueError(f"shunt_resistance must be > 0 Ohm, got {shunt_resistance}")
        if not (math.isfinite(pressure_full_scale) and pressure_full_scale > 0):
            raise ValueError(f"pressure_full_scale must be > 0 Pa, got {pressure_full_scale}")
        t = LoopTransducer(full_scale=float(pressure_full_scale), shunt=float(shunt_resistance))
        return cls(LinearCalibration(float(piston_lvdt_gain), float(piston_lvdt_offset)),
                   LinearCalibration(float(spool_lvdt_gain), float(spool_lvdt_offset)), t, t, replace(t))
