"""A simulated voter for the human evaluation (:mod:`hoi.review.pairwise`) on the synthetic world. **A simulation,
not a person**: its votes restate the metrics and are no evidence of what people prefer (the tally says so).

It looks at a task's two images and votes for the one whose object is placed better: the reconstruction with the
lower object translation error (``translation_cm``, the object's position relative to the body against the truth),
and a draw when the two errors are within ``margin_cm`` of each other. A person sees the two reconstructions; the
simulated voter's stand-in for that perception is the truth-based per-frame errors of the metrics stage,
``metrics/{method}/{category}.frames.csv``, which is where it sees the truth. Which reconstruction an image shows it
learns from the round's key, as a person sees it in the image; it votes ``left``, ``right`` or ``draw`` as a person
does, and the tally undoes the shuffle.

Its answers are a Label Studio JSON export of the round (the tasks of ``tasks.json``, each with ``overlap``
annotations by the voters ``simulated voter 1`` .. ``N``), so the tally reads one format whoever voted. The
``overlap`` voters are copies of one rule: they always agree.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path

import pandas as pd

from hoi.io.atomic import write_json
from hoi.review.pairwise import DRAW, LEFT, RIGHT, VOTE, read_key
from hoi.review.tasks import choice_item, task_key

__all__ = ["simulated_export", "vote"]

#: the per-frame error the voter compares (a column of the metrics' frames.csv)
ERROR = "translation_cm"


def vote(left_cm: float, right_cm: float, margin_cm: float) -> str:
    """``left`` or ``right``, the side with the lower error, or ``draw`` when ``|left - right| <= margin_cm``."""
    if abs(left_cm - right_cm) <= margin_cm:
        return DRAW
    return LEFT if left_cm < right_cm else RIGHT


def _errors(path: str | os.PathLike) -> dict[tuple[str, int], float]:
    # every frame of the table, an unseen-interaction probe frame's too: the voter answers the tasks the round has,
    # and the round leaves the probe's videos out (hoi.metrics.human_eval_round, exclude_videos)
    try:
        table = pd.read_csv(path, dtype={"video": str})
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as e:
        raise ValueError(f"{path}: not a readable per-frame metrics table ({e})") from None
    missing = [c for c in ("video", "frame_id", ERROR) if c not in table.columns]
    if missing:
        raise ValueError(f"{path}: missing columns {missing} (the metrics stage's frames.csv)")
    return {(str(v), int(f)): float(e) for v, f, e in zip(table["video"], table["frame_id"], table[ERROR])}


def simulated_export(
    round_dir: str | os.PathLike,
    key_path: str | os.PathLike,
    frames_csv: Mapping[str, str | os.PathLike],
    margin_cm: float,
    overlap: int,
    out: str | os.PathLike,
) -> dict:
    """Vote on every task of a round as ``overlap`` simulated voters (module docstring) and write the votes as a
    Label Studio JSON export to ``out``.

    Args:
        round_dir: the round's folder (its ``tasks.json``).
        key_path: the round's key.
        frames_csv: ``{method: metrics/{method}/{category}.frames.csv}`` of the round's two methods.

    Returns:
        counts of the votes (one voter's) for the log.

    Raises:
        ValueError, naming the file: a task not in the key, a frame of the round with no row in a frames.csv.
    """
    key = read_key(key_path)
    if sorted(frames_csv) != sorted(key["methods"]):
        raise ValueError(f"frames.csv of {sorted(frames_csv)}, but the round {key_path} compares {key['methods']}")
    errors = {m: _errors(p) for m, p in frames_csv.items()}
    by_key = {t["key"]: t for t in key["tasks"]}
    tasks_file = Path(round_dir) / "tasks.json"
    tasks = json.loads(tasks_file.read_text(encoding="utf-8"))
    export, counts = [], {LEFT: 0, RIGHT: 0, DRAW: 0}
    for n, task in enumerate(tasks, start=1):
        k = task_key(task)
        if k not in by_key:
            raise ValueError(f"{tasks_file}: task {k!r} is not in the key {key_path}")
        entry = by_key[k]
        frame = (str(entry["video"]), int(entry["frame_id"]))
        seen = {}
        for side in (LEFT, RIGHT):
            method = entry[side]
            if frame not in errors[method]:
                raise ValueError(f"{frames_csv[method]}: no row for video {frame[0]!r} frame {frame[1]}")
            seen[side] = errors[method][frame]
        choice = vote(seen[LEFT], seen[RIGHT], margin_cm)
        counts[choice] += 1
        annotations = [
            {
                "id": n * 1000 + j,
                "completed_by": f"simulated voter {j}",
                "result": [choice_item(choice, VOTE, LEFT)],
                "was_cancelled": False,
            }
            for j in range(1, int(overlap) + 1)
        ]
        export.append({"id": n, "data": dict(task["data"]), "annotations": annotations})
    write_json(out, export)
    return counts
