"""Reading a recording, whatever its form: a CSV file (:mod:`.csv_io`) or a rosbag2 folder of the
node graph's topics (:mod:`.rosbag_io`)."""
from __future__ import annotations

import logging
import os

from . import units
from .csv_io import MAX_INTERPOLATED_GAP, Recording, parse_recording_csv, regularise_sampling, validate_recording


def read_recording(path, min_duration_s: float = 0.0, *, stroke: float = units.DEFAULT_STROKE,
                   check_sampling: bool = True, check_units: bool = True, regularise: bool = False,
                   max_gap: int = MAX_INTERPOLATED_GAP) -> Recording:
    """Read and validate a recording: a CSV file or a rosbag2 directory.

    A directory (or a ``metadata.yaml`` inside one) is read as a rosbag2 of the
    node graph's topics (:func:`hydraulic_ros.recording.rosbag_io.read_rosbag`).
    With ``regularise`` the samples are put on a uniform grid first
    (:func:`regularise_sampling`: timestamp jitter, up to ``max_gap`` lost samples in a
    row interpolated, the longest piece between longer gaps kept; what was done is in
    ``Recording.sampling`` and ``Recording.warnings``).
    Raises :class:`RecordingError` (one line) on any problem.

    Parameters
    ----------
    path : str or os.PathLike
        CSV file or rosbag2 directory.
    min_duration_s : float, optional
        Shortest accepted duration [s].
    stroke : float, optional
        Cylinder stroke [m], for the position unit check.
    check_sampling, check_units : bool, optional
        Run the uniform-sampling and the unit checks.
    regularise : bool, optional
        Put the samples on a uniform grid first.
    max_gap : int, optional
        Longest run of lost samples interpolated [samples].

    Returns
    -------
    Recording
        The validated recording (SI units).
    """
    path = os.fspath(path)
    if os.path.isdir(path) or os.path.basename(path) == "metadata.yaml":
        from .rosbag_io import read_rosbag  # rosbags only where a bag is read

        bag = os.path.dirname(path) if os.path.basename(path) == "metadata.yaml" else path
        rec = read_rosbag(bag, min_duration_s=0.0 if regularise else min_duration_s, stroke=stroke,
                          check_sampling=check_sampling and not regularise, check_units=check_units)
    else:
        rec = parse_recording_csv(path)
        validate_recording(rec, 0.0 if regularise else min_duration_s, stroke=stroke,
                           check_sampling=check_sampling and not regularise, check_units=check_units)
    if regularise:
        rec = regularise_sampling(rec, max_gap=max_gap)
        validate_recording(rec, min_duration_s, stroke=stroke, check_sampling=check_sampling, check_units=False)
    for w in rec.warnings:  # one line each on stderr in the commands (cli.common.show_warnings)
        logging.getLogger("hydraulic_ros.recording").warning("%s", w)
    return rec

