"""Which source frames a sampling rate keeps (the frames stage's sampling rule).

Rule: the kept frames are the source frames nearest in time to ``0, 1/sample_fps, 2/sample_fps, ...``.
Source frame ``i`` is at time ``i / source_fps``, so target ``k`` maps to frame
``floor(k * source_fps / sample_fps + 1/2)`` (nearest; an exact tie goes to the later frame). Targets whose
frame would lie past the last decoded frame are dropped. When ``sample_fps >= source_fps`` every frame is kept
(no frame is ever repeated). Example: a 10 fps source sampled at 3 fps keeps frames 0, 3, 7, 10, 13, 17, ...;
at 4 fps (targets 0, 2.5, 5, 7.5 frames) it keeps 0, 3, 5, 8, 10, 13, ...
"""

from __future__ import annotations

import math

import numpy as np


def check_rates(source_fps: float, sample_fps: float) -> None:
    """Raise ``ValueError`` unless both rates are finite and positive."""
    for name, value in (("source_fps", source_fps), ("sample_fps", sample_fps)):
        if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a finite positive number, got {value!r}")


def keeps_every_frame(source_fps: float, sample_fps: float) -> bool:
    """True when ``sample_fps`` is at least the source rate (every frame is kept)."""
    return sample_fps >= source_fps


def target_frame(k: int, source_fps: float, sample_fps: float) -> int:
    """The source frame nearest to time ``k / sample_fps`` (ties to the later frame).

    Assumes ``sample_fps < source_fps`` (otherwise every frame is kept, see :func:`keeps_every_frame`).
    """
    return int(math.floor(k * (source_fps / sample_fps) + 0.5))


def sample_frame_ids(n_frames: int, source_fps: float, sample_fps: float) -> np.ndarray:
    """Frame ids (int64, increasing, unique) kept from a video of ``n_frames`` frames; see the module docstring."""
    check_rates(source_fps, sample_fps)
    if n_frames <= 0:
        return np.zeros(0, dtype=np.int64)
    if keeps_every_frame(source_fps, sample_fps):
        return np.arange(n_frames, dtype=np.int64)
    ids = []
    k = 0
    while (i := target_frame(k, source_fps, sample_fps)) < n_frames:
        ids.append(i)
        k += 1
    return np.asarray(ids, dtype=np.int64)
