"""Annotate every video of one category (filter, body refit, object pose from clicks, 2D HOI keypoints, 2.5D) and
compute each video's occlusion maps from the fitted meshes, into one folder per split."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.annotate.stage import annotate_category
from hoi.body import job_body_model
from hoi.joblog import pipeline_job

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p = snakemake.params
with pipeline_job(snakemake, "annotate", {"annotate": p.settings, "body": p.body}) as job:
    i, o, run = job.input, job.output, job.run
    summary = annotate_category(
        job.wildcards.category,
        p.videos,
        p.splits,
        i.frames,
        i.detections,
        list(getattr(i, "truth", [])) or None,  # where the dataset has it (3D joint errors)
        {split: o[split] for split in ("train", "test")},
        {split: o[f"occlusion_{split}"] for split in ("train", "test")},
        p.settings,
        job_body_model(snakemake),
        progress=lambda video, s: run.log_metrics({f"{video}.{k}": v for k, v in s.items()}),
    )
    run.log_metrics(summary)
