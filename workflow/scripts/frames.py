"""Decode one video at the configured sampling rate into frames/{category}/{video}.parquet."""

from hoi.frames import extract_frames
from hoi.frames.video import video_in_folder
from hoi.joblog import job_logging
from hoi.tracking import recorded_run

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
EXPERIMENT = snakemake.config["tracking"]["experiment"]  # where the record is imported: not a param (no reruns)
p, wc = snakemake.params, snakemake.wildcards
with (
    job_logging(snakemake.log[0]),
    recorded_run(
        snakemake.output.tracking,
        EXPERIMENT,
        "frames",
        {"frames": p.settings, "video": wc.video},
        category=wc.category,
        extra_tags={"video": wc.video},
    ) as run,
):
    i = snakemake.input
    video = i.video if hasattr(i, "video") else video_in_folder(i.videos, wc.video)  # a file, or a producer's folder
    summary = extract_frames(video, snakemake.output[0], p.settings["sample_fps"], p.settings["jpeg_quality"])
    run.log_metrics({k: v for k, v in summary.to_dict().items() if isinstance(v, (int, float))})
