"""Where the recordings the project did not make are (``../shared/recordings``, see its README).

Looked up in this order: ``$HYDRAULIC_ROS_SHARED_RECORDINGS``; ``../shared/recordings`` beside the
repository (the team's shared folder, which may hold more cases than the copy); the copy in
``test/data/shared_recordings`` (taken 2026-12-15, structural/ and the updated truth files on
2026-12-21, so that a clean clone elsewhere still runs the proofs). Never a skip: a missing folder is
a test error.
"""
from __future__ import annotations

import os
from pathlib import Path

HERE = Path(__file__).resolve().parent


def shared_recordings() -> Path:
    env = os.environ.get("HYDRAULIC_ROS_SHARED_RECORDINGS")
    candidates = ([Path(env)] if env else []) + [HERE.parent.parent / "shared" / "recordings",
                                                 HERE / "data" / "shared_recordings"]
    for c in candidates:
        if all((c / sub).is_dir() for sub in ("independent", "friction-steps", "structural")):
            return c
    raise FileNotFoundError("shared recordings not found; looked in " + ", ".join(map(str, candidates)))
