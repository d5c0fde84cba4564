"""Bode (frequency-response) CSV files (design: docs/guide/recordings.md, "Bode data").

Columns ``f_hz`` (Hz), ``amplitude_ratio`` (output over input amplitude) and
``phase_deg`` (output minus input, negative for lag); one row per frequency,
frequencies strictly increasing. Lines starting with ``#`` are comments and
other columns are ignored. The thesis' tables A.1 (valve) and A.2 (piston,
LVDT volts over valve volts, docs/design/errata.md) ship as package data, see
:func:`thesis_table_path`.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from .csv_io import RecordingError, parse_table

BODE_COLUMNS = ("f_hz", "amplitude_ratio", "phase_deg")
_DATA_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data")
THESIS_TABLES = {
    "A1": "thesis_table_A1_valve.csv",
    "A2": "thesis_table_A2_piston.csv",
}


@dataclass
class BodeData:
    """Frequency response: ``f_hz``, ``amplitude_ratio``, ``phase_deg`` arrays and the ``source`` path."""

    f_hz: np.ndarray
    amplitude_ratio: np.ndarray
    phase_deg: np.ndarray
    source: str = field(default="")

    def __post_init__(self):
        self.f_hz = np.asarray(self.f_hz, dtype=float).reshape(-1)
        self.amplitude_ratio = np.asarray(self.amplitude_ratio, dtype=float).reshape(-1)
        self.phase_deg = np.asarray(self.phase_deg, dtype=float).reshape(-1)
        if not (self.f_hz.size == self.amplitude_ratio.size == self.phase_deg.size):
            raise RecordingError(f"Bode data {self.source or '(in memory)'}: columns differ in length")

    @property
    def n(self) -> int:
        """Number of frequency points."""
        return int(self.f_hz.size)

    @property
    def omega(self) -> np.ndarray:
        """Angular frequency, rad/s."""
        return 2.0 * np.pi * self.f_hz

    @property
    def gain_db(self) -> np.ndarray:
        """``20 log10(amplitude_ratio)``."""
        return 20.0 * np.log10(self.amplitude_ratio)

    @property
    def response(self) -> np.ndarray:
        """Complex frequency response ``amplitude_ratio * exp(j phase)``."""
        return self.amplitude_ratio * np.exp(1j * np.deg2rad(self.phase_deg))


def read_bode(path) -> BodeData:
    """Read and validate a Bode CSV; :class:`RecordingError` with a one-line message on any problem.

    Parameters
    ----------
    path : str or os.PathLike
        CSV file with the columns ``BODE_COLUMNS`` (frequency [Hz], amplitude ratio, phase [deg]).

    Returns
    -------
    BodeData
        The validated data.

    Raises
    ------
    RecordingError
        One line naming the file, column and row.
    """
    path = os.fspath(path)
    data, header_line = parse_table(path, BODE_COLUMNS, (), what="Bode")
    f, a, ph = data["f_hz"], data["amplitude_ratio"], data["phase_deg"]
    # data rows may be interleaved with comments; messages give the data row number
    for name, v in data.items():
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            raise RecordingError(f"{'NaN' if np.isnan(v[bad[0]]) else 'infinite value'} in column '{name}', "
                                 f"row {bad[0] + 1} of {path}")
    for name, v in (("f_hz", f), ("amplitude_ratio", a)):
        bad = np.flatnonzero(v <= 0.0)
        if bad.size:
            raise RecordingError(f"non-positive {name} {v[bad[0]]:g} in row {bad[0] + 1} of {path} (must be > 0)")
    if f.size > 1:
        bad = np.flatnonzero(np.diff(f) <= 0.0)
        if bad.size:
            i = int(bad[0]) + 1
            raise RecordingError(f"frequencies not increasing in {path} at row {i + 1}: "
                                 f"f_hz = {f[i]:g} after {f[i - 1]:g}")
    return BodeData(f, a, ph, source=path)


def thesis_table_path(table: str) -> str:
    """Path of the packaged thesis table ``"A1"`` (valve) or ``"A2"`` (piston); ``"A.1"`` also accepted.

    Parameters
    ----------
    table : str
        ``"A1"``/``"A.1"`` (valve) or ``"A2"``/``"A.2"`` (piston).

    Returns
    -------
    str
        Path of the packaged CSV.

    Raises
    ------
    ValueError
        For any other table name.
    """
    key = str(table).upper().replace(".", "").replace(" ", "")
    if key.startswith("TABLE"):
        key = key[5:]
    if key not in THESIS_TABLES:
        raise ValueError(f"unknown thesis table {table!r}: expected 'A1' or 'A2'")
    return os.path.join(_DATA_DIR, THESIS_TABLES[key])


def read_thesis_table(table: str) -> BodeData:
    """:func:`read_bode` of :func:`thesis_table_path`.

    Parameters
    ----------
    table : str
        ``"A1"`` (valve) or ``"A2"`` (piston).

    Returns
    -------
    BodeData
        Frequency [Hz], amplitude ratio, phase [deg].
    """
    return read_bode(thesis_table_path(table))
