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
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from hoi.annotate.pipeline import TRUTH_COLUMNS, PreparedVideo, finish_video_files, prepare_video_files, refit_prepared
from hoi.body import BodyModel
from hoi.occlusion.jobs import video_occlusion
from hoi.progress import Progress
from hoi.tables import detections as det_table
from hoi.tables import read_videos, video_tables
from hoi.tables import truth as truth_table

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class VideoFiles:
    """One video of an annotate job: its id and split, the tables it reads (frames, detections and optionally
    truth, which may be shared with other videos) and the two tables the job writes."""

    video: str
    split: str
    frames: str | os.PathLike
    detections: str | os.PathLike
    annotations: str | os.PathLike
    occlusion: str | os.PathLike
    truth: str | os.PathLike | None = None


#: kept frames whose body refits run as one batch (:func:`hoi.annotate.body_fit.refit_bodies`, bit for bit one
#: video at a time): a category of the default world (40 videos of 3 frames) is one batch
REFIT_BATCH_FRAMES = 256


def annotate_category_files(
    category: str,
    videos: Sequence[VideoFiles],
    settings: dict,
    body: BodyModel,
    progress: Callable[[str, dict], None] | None = None,
    refit_batch_frames: int = REFIT_BATCH_FRAMES,
) -> dict[str, dict]:
    """Annotate every video of a category and compute its occlusion maps (each shared table read once).

    Args:
        videos: the category's videos, in order (a video with ``truth`` adds 3D joint errors to its summary).
        settings: the category's annotate settings.
        progress: called as ``progress(video, summary)`` after each video.
        refit_batch_frames: the body refits of the pending videos run as one batch once they have this many kept
            frames (0: each video alone); the results are the same, bit for bit, only the time changes.
    Returns:
        ``{video: summary}``, the annotation figures and ``occlusion_*`` figures of each video.
    Raises:
        RuntimeError: naming the category, the video and its frames table, from the first video that fails (with
            the videos of a failed batch are refit one by one to find it).
    """

    summaries: dict[str, dict] = {}
    cache: dict = {}
    batch = int(refit_batch_frames)
    pending: list[tuple[VideoFiles, PreparedVideo, dict, dict | None]] = []
    bar = Progress(len(videos), f"annotate {category}", unit="video")

    def failed(v: VideoFiles, e: Exception) -> RuntimeError:
        return RuntimeError(f"{category}/{v.video} ({v.frames}): annotation failed: {e}")

    def flush() -> None:
        """Refit the pending videos' bodies (one batch, or one by one), then finish and write each."""
        try:
            fits = refit_prepared(body, [prep for _, prep, _, _ in pending], batched=batch > 0)
        except Exception as e:
            if len(pending) == 1:
                raise failed(pending[0][0], e) from e
            for v, prep, _, _ in pending:  # which video: each refit alone names it
                try:
                    refit_prepared(body, [prep])
                except Exception as alone:
                    raise failed(v, alone) from alone
            names = ", ".join(v.video for v, _, _, _ in pending)
            raise RuntimeError(f"{category}: the body refit of the batch of videos {names} failed: {e}") from e
        for (v, prep, det, truth), fit in zip(pending, fits):
            try:
                summary = finish_video_files(category, prep, det, fit, v.annotations, body, truth)
                occ = video_occlusion(category, v.annotations, v.occlusion, body)
            except Exception as e:
                raise failed(v, e) from e
            summaries[v.video] = {**summary, **{f"occlusion_{k}": val for k, val in occ.items()}}
            bar.update(1)
            if progress is not None:
                progress(v.video, summaries[v.video])
        pending.clear()

    for v in videos:
        try:
            det = read_videos({v.video: v.detections}, det_table.SCHEMA, det_table.VERSION, _cache=cache)[v.video]
            truth = (
                read_videos({v.video: v.truth}, truth_table.SCHEMA, None, list(TRUTH_COLUMNS), _cache=cache)[v.video]
                if v.truth is not None
                else None
            )
            prep, det_rows = prepare_video_files(
                category, v.video, v.frames, v.split, settings, body, det, where=str(v.detections)
            )
        except Exception as e:
            if pending:  # the videos prepared before it are still annotated and written
                flush()
            raise failed(v, e) from e
        pending.append((v, prep, det_rows, truth))
        if sum(len(p.idx) for _, p, _, _ in pending) >= batch:  # refit_batch_frames 0: each video alone
            flush()
    if pending:
        flush()
    bar.close()
    return summaries


def annotate_category(
    category: str,
    videos: Sequence[str],
    splits: Sequence[str],
    frames: Sequence,
    detections: Sequence,
    truth: Sequence | None,
    annotation_dirs: Mapping[str, str | os.PathLike],
    occlusion_dirs: Mapping[str, str | os.PathLike],
    settings: dict,
    body: BodyModel,
    progress: Callable[[str, dict], None] | None = None,
    refit_batch_frames: int = REFIT_BATCH_FRAMES,
) -> dict[str, float]:
    """The annotate job of a category: every video annotated into ``annotation_dirs[split]/{video}.parquet`` and its
    occlusion maps into ``occlusion_dirs[split]/{video}.parquet`` (:func:`annotate_category_files`); a split without
    videos is an empty folder.

    Args:
        videos, splits, frames, detections: per video, in order (shared tables repeat); truth: the same, or None
            where the dataset has no truth.
        refit_batch_frames: as :func:`annotate_category_files`'s (the same tables, only the time changes).
    Returns:
        the mean over the videos of each figure every video's summary has.
    """
    for folder in (*annotation_dirs.values(), *occlusion_dirs.values()):
        os.makedirs(folder, exist_ok=True)
    files = [
        VideoFiles(
            v,
            split,
            fr,
            det,
            video_tables(annotation_dirs[split], [v])[v],
            video_tables(occlusion_dirs[split], [v])[v],
            t,
        )
        for v, split, fr, det, t in zip(videos, splits, frames, detections, truth or [None] * len(videos), strict=True)
    ]
    summaries = annotate_category_files(category, files, settings, body, progress, refit_batch_frames)
    shared = set.intersection(*(set(s) for s in summaries.values())) if summaries else set()
    return {k: sum(s[k] for s in summaries.values()) / len(summaries) for k in shared}
