# Annotations: interaction filter, body refit, object pose from part-labelled clicks, 2D HOI keypoints, 2.5D,
# and the video's occlusion maps from the fitted meshes (one job: both need the body model, whose set-up costs
# more than an occlusion map). With data.source = wildhoi the annotations are converted from the release.

if SOURCE == "wildhoi":

    rule import_wildhoi:
        output:
            R("annotations/{category}/{video}.parquet"),
        params:
            root=config["data"]["wildhoi_root"],
            split=lambda wc: video_split(wc.category, wc.video),
        log:
            R("logs/import_wildhoi/{category}/{video}.log"),
        conda:
            "../envs/hoi.yaml"
        script:
            "../scripts/import_wildhoi.py"

    ruleorder: import_wildhoi > annotate


rule annotate:
    input:
        frames=R("frames/{category}/{video}.parquet"),
        detections=R("world/{category}/detections.parquet"),
        truth=R("world/{category}/gt.parquet"),
    output:
        annotations=R("annotations/{category}/{video}.parquet"),
        occlusion=R("occlusion/{category}/{video}.parquet"),
    params:
        settings=lambda wc: stage_settings("annotate", wc.category),
        split=lambda wc: video_split(wc.category, wc.video),
        body=config["body"],
        tracking=TRACKING,
        record=record_path("annotate"),
    log:
        R("logs/annotate/{category}/{video}.log"),
    conda:
        "../envs/hoi.yaml"
    script:
        "../scripts/annotate.py"


rule annotations:
    input:
        [R(f"annotations/{c}/{v}.parquet") for c in CATEGORIES for v in videos(c)],
