"""The annotate stage of the DAG: one job per category annotates each of its videos
(``annotations/{category}/{video}.parquet``) and computes each video's occlusion maps from the fitted meshes
(``occlusion/{category}/{video}.parquet``).

One job per category rather than per video: a job's set-up (torch, the body model, reading the category's
detections) costs as much as annotating a video, and the KNN, flow and fitting stages need every video of the
category anyway. The outputs stay one file per video. Videos are decoded by the frames stage, one job per video,
so a corrupt video fails there on its own; a video that fails here is named in the error.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from hoi.body import BodyModel

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class VideoFiles:
    """One video of an annotate job: its id, split, frames table, and the two tables the job writes."""

    video: str
    split: str
    frames: str | os.PathLike
    annotations: str | os.PathLike
    occlusion: str | os.PathLike


def annotate_category_files(
    category: str,
    videos: Sequence[VideoFiles],
    detections_path,
    settings: dict,
    body: BodyModel,
    truth_path=None,
    progress: Callable[[str, dict], None] | None = None,
) -> dict[str, dict]:
    """Annotate every video of a category and compute its occlusion maps (the detections read once).

    Args:
        videos: the category's videos, in order.
        detections_path: ``world/{category}/detections.parquet`` (simulated or real detector outputs).
        settings: the category's annotate settings.
        truth_path: the synthetic world's ``gt.parquet`` (adds 3D joint errors to the summaries), or None.
        progress: called as ``progress(video, summary)`` after each video.
    Returns:
        ``{video: summary}``, the annotation figures and ``occlusion_*`` figures of each video.
    Raises:
        RuntimeError: naming the category, the video and its frames table, from the first video that fails.
    """
    from hoi.annotate.pipeline import TRUTH_COLUMNS, annotate_video_files
    from hoi.io import read_table
    from hoi.occlusion.stage import video_occlusion
    from hoi.synth.world import DET_SCHEMA, GT_SCHEMA

    detections, _ = read_table(detections_path, DET_SCHEMA)
    truth = read_table(truth_path, GT_SCHEMA, columns=list(TRUTH_COLUMNS))[0] if truth_path is not None else None
    summaries: dict[str, dict] = {}
    for i, v in enumerate(videos):
        try:
            summary = annotate_video_files(
                category,
                v.video,
                v.frames,
                detections_path,
                v.split,
                v.annotations,
                settings,
                body,
                truth_path=truth_path,
                detections=detections,
                truth=truth,
            )
            occ = video_occlusion(category, v.annotations, v.occlusion, body)
        except Exception as e:
            raise RuntimeError(f"{category}/{v.video} ({v.frames}): annotation failed: {e}") from e
        summaries[v.video] = {**summary, **{f"occlusion_{k}": val for k, val in occ.items()}}
        log.info("%s: annotated %d of %d videos", category, i + 1, len(videos))
        if progress is not None:
            progress(v.video, summaries[v.video])
    return summaries
