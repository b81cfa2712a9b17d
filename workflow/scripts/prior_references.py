"""The prior diagnosis's reference rungs of one category (diagnostics that read the test frames' truth)."""

from hoi.warmstart import hand_over

hand_over(globals())  # runs this job in the run's warm interpreter, if one serves (hoi.warmstart)

from hoi.body import job_body_model
from hoi.fit.references import category_reference_rungs
from hoi.joblog import pipeline_job
from hoi.objects import load_template
from hoi.tables import by_video, video_tables
from hoi.tracking import scalar_metrics

snakemake = globals()["snakemake"]  # noqa: F821 - injected by Snakemake
p, wc, i, o = snakemake.params, snakemake.wildcards, snakemake.input, snakemake.output
record = {
    "flow": p.flow_settings,
    "fit": {"methods": p.fit_settings},
    "metrics": {"prior_diagnosis": p.landscape},
    "body": p.body,
    "seed": p.seed,
}
with pipeline_job(snakemake, "prior_references", record, extra_tags={"diagnostic": "reads test truth"}) as job:
    import torch

    torch.set_num_threads(snakemake.threads)
    body = job_body_model(snakemake)
    split = lambda prefix, vids: {  # noqa: E731
        "annotations": list(video_tables(getattr(i, f"{prefix}_annotations"), vids).values()),
        "detections": by_video(vids, getattr(i, f"{prefix}_detections")),
        "frames": by_video(vids, getattr(i, f"{prefix}_frames")),
        "truth": by_video(vids, getattr(i, f"{prefix}_truth", [])),
    }
    out = category_reference_rungs(
        wc.category,
        i.flow,
        p.flow_settings,
        p.fit_settings,
        split("test", p.test_videos),
        split("train", p.train_videos),
        body,
        load_template(wc.category),
        i.mean,
        o.json,
        offsets_cm=tuple(p.landscape["offsets_cm"]),
        camera_steps=p.landscape["camera_steps"],
        camera_lr=p.landscape["lr"],
        seed=p.seed,
        num_threads=snakemake.threads,
    )
    rungs = {k: out[k] for k in ("perfect_density", "insample_flow", "landscape")}
    job.run.log_metrics(scalar_metrics(rungs))
    job.log.info("%s: %s", wc.category, rungs)
