"""Reading the metrics stage's per-frame errors, ``metrics/<method>/<category>.frames.csv`` (:mod:`hoi.metrics.stage`),
for the tables built on them: the headline readers keep the ordinary test frames, the unseen-interaction probe's
table the probe's (its frames flagged :data:`UNSEEN`; a frames.csv written before the flag existed has none)."""

from __future__ import annotations

import os
from collections.abc import Sequence

import pandas as pd

__all__ = ["KEEP", "UNSEEN", "read_per_frame"]

#: the frames.csv column that flags the probe's frames: the frame's true archetype is one no train video shows
UNSEEN = "unseen_interaction"
#: which frames :func:`read_per_frame` keeps: the headline's, the probe's, or both
KEEP = ("seen", "unseen", "all")


def read_per_frame(
    path: str | os.PathLike, columns: Sequence[str] = ("translation_cm",), keep: str = "seen"
) -> pd.DataFrame:
    """A frames.csv's ``video, frame_id``, ``columns`` and :data:`UNSEEN` (bool; all False where the file has no
    such column), the rows ``keep`` says: ``seen`` (the headline's frames: the default), ``unseen`` or ``all``.

    Raises:
        ValueError: an unknown ``keep``, or a file without ``video``, ``frame_id`` or one of ``columns`` (named).
    """
    if keep not in KEEP:
        raise ValueError(f"keep must be one of {KEEP}, got {keep!r}")
    wanted = ["video", "frame_id", *columns]
    t = pd.read_csv(path, usecols=lambda c: c in {*wanted, UNSEEN}, dtype={"video": str})
    missing = [c for c in wanted if c not in t.columns]
    if missing:
        raise ValueError(f"{path}: missing columns {missing} (the metrics stage's frames.csv)")
    flag = t[UNSEEN] if UNSEEN in t.columns else pd.Series(False, index=t.index)
    t[UNSEEN] = flag.map(_truth).astype(bool)
    if keep != "all":
        t = t[~t[UNSEEN] if keep == "seen" else t[UNSEEN]]
    return t[[*wanted, UNSEEN]].reset_index(drop=True)


def _truth(x) -> bool:
    """A flag as pandas read it: a bool, or the strings True / False (a column that also holds blanks)."""
    if isinstance(x, str):
        if x.strip().lower() in ("true", "1"):
            return True
        if x.strip().lower() in ("false", "0", ""):
            return False
        raise ValueError(f"{UNSEEN}: not a flag: {x!r}")
    return bool(x) if x == x else False  # NaN (a blank cell): not flagged
