# Annotations: interaction filter, body refit, object pose from part-labelled clicks, 2D HOI keypoints, 2.5D,
# and each video's occlusion maps from the fitted meshes. One job per category (annotate_<category>) writes one
# file per video: a job's set-up (torch, the body model, the category's detections) costs as much as a video,
# and everything downstream needs all of a category's videos. With data.source = wildhoi the annotations are
# converted from the release, one job per video.

if IMPORTED_ANNOTATIONS:

    rule import_wildhoi:
        output:
            R("annotations/{category}/{video}.parquet"),
        log:
            R("logs/import_wildhoi/{category}/{video}.log"),
        conda:
            "../envs/hoi.yaml"
        params:
            root=config["data"]["wildhoi_root"],
            split=lambda wc: video_split(wc.category, wc.video),
        script:
            "../scripts/import_wildhoi.py"

else:

    for _category in [c for c in CATEGORIES if has_detections(c)]:

        rule:
            name:
                f"annotate_{_category}"
            input:
                frames=frames_files(_category, videos(_category)),
                detections=detections_files(_category, videos(_category)),
                truth=truth_files(_category, videos(_category), "") if has_truth(_category, videos(_category)) else [],
            output:
                annotations=[R(f"annotations/{_category}/{v}.parquet") for v in videos(_category)],
                occlusion=[R(f"occlusion/{_category}/{v}.parquet") for v in videos(_category)],
                tracking=record("annotate", _category),
            log:
                R(f"logs/annotate/{_category}.log"),
            conda:
                "../envs/hoi.yaml"
            resources:
                mem_mb=4000,
                runtime=60,
            params:
                category=_category,
                videos=videos(_category),
                splits=[video_split(_category, v) for v in videos(_category)],
                settings=stage_settings("annotate", _category),
                body=BODY,
            script:
                "../scripts/annotate.py"


rule annotations:
    input:
        all_annotations(),
