"""Decode one video at the configured sampling rate into frames/{category}/{video}.parquet."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.frames import extract_frames
from hoi.frames.video import video_in_folder
from hoi.joblog import pipeline_job

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc = snakemake.params, snakemake.wildcards
record = {"frames": p.settings, "video": wc.video}
with pipeline_job(snakemake, "frames", record, extra_tags={"video": wc.video}) as job:
    i = job.input
    video = i.video if hasattr(i, "video") else video_in_folder(i.videos, wc.video)  # a file, or a producer's folder
    summary = extract_frames(video, job.output[0], p.settings["sample_fps"], p.settings["jpeg_quality"])
    job.run.log_metrics({k: v for k, v in summary.to_dict().items() if isinstance(v, (int, float))})
