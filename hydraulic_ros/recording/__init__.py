"""Recording layer: CSV and rosbag2 recordings, Bode data (design: docs/guide/recordings.md).

``read_recording(path)`` reads a recording CSV or a rosbag2 folder of the node
graph's topics into a validated :class:`Recording`; ``read_bode(path)`` reads a
frequency-response CSV; the thesis' tables A.1/A.2 are at ``thesis_table_path``.
"""
from .csv_io import (ALL_COLUMNS, OPTIONAL_COLUMNS, REQUIRED_COLUMNS, Recording, RecordingError,
                     regularise_sampling, validate_recording, write_recording_csv)
from .reader import read_recording
from .bode import BodeData, read_bode, read_thesis_table, thesis_table_path
from .units import position_unit_problem, pressure_unit_problem, voltage_unit_problem


def read_rosbag(bag_dir, *args, **kwargs):
    """See :func:`hydraulic_ros.recording.rosbag_io.read_rosbag` (imports rosbags lazily)."""
    from .rosbag_io import read_rosbag as _read

    return _read(bag_dir, *args, **kwargs)


def write_rosbag(rec, bag_dir):
    """See :func:`hydraulic_ros.recording.rosbag_io.write_rosbag` (imports rosbags lazily)."""
    from .rosbag_io import write_rosbag as _write

    return _write(rec, bag_dir)


__all__ = [
    "ALL_COLUMNS", "OPTIONAL_COLUMNS", "REQUIRED_COLUMNS", "Recording", "RecordingError",
    "read_recording", "regularise_sampling", "validate_recording", "write_recording_csv", "read_rosbag", "write_rosbag",
    "BodeData", "read_bode", "read_thesis_table", "thesis_table_path",
    "position_unit_problem", "pressure_unit_problem", "voltage_unit_problem",
]
