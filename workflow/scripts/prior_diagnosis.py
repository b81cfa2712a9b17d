"""The direct measures of a category's flows on its test frames' truth (NLL of the true items, landscape) and on
their own train frames' truth (landscape)."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.fit.diagnosis import category_prior_diagnosis
from hoi.joblog import pipeline_job
from hoi.tables import by_video, video_tables
from hoi.tracking import scalar_metrics

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc, i, o = snakemake.params, snakemake.wildcards, snakemake.input, snakemake.output
record = {"metrics": {"prior_diagnosis": p.settings}, "inputs": {"flows": p.flows}, "seed": p.seed}
with pipeline_job(snakemake, "prior_diagnosis", record, extra_tags={"diagnostic": "reads test truth"}) as job:
    import torch

    torch.set_num_threads(snakemake.threads)
    s = p.settings
    out = category_prior_diagnosis(
        wc.category,
        dict(zip(p.flows, i.flows)),
        list(video_tables(i.annotations, p.videos).values()),
        by_video(p.videos, i.detections),
        by_video(p.videos, i.frames),
        by_video(p.videos, i.truth),
        o.json,
        o.png,
        offsets_cm=tuple(s["offsets_cm"]),
        virtual_cameras=s["virtual_cameras"],
        reduction=s["reduction"],
        camera_steps=s["camera_steps"],
        lr=s["lr"],
        seed=p.seed,
        train={
            "annotations": list(video_tables(i.train_annotations, p.train_videos).values()),
            "detections": by_video(p.train_videos, i.train_detections),
            "frames": by_video(p.train_videos, i.train_frames),
            "truth": by_video(p.train_videos, i.train_truth),
        }
        if hasattr(i, "train_truth")
        else None,
    )
    job.run.log_metrics(scalar_metrics({"flows": out["flows"]}))
    job.log.info("%s: %s", wc.category, out["flows"])
