# Annotations: interaction filter, body refit, object pose from part-labelled clicks, 2D HOI keypoints, 2.5D,
# and each video's occlusion maps from the fitted meshes. One job per category writes one table per video into a
# folder per split, annotations/{category}/{split}/{video}.parquet (and occlusion/{category}/{split}/...): a job's
# set-up (torch, the body model) costs as much as a video, and everything downstream reads all of a category's
# videos of one split (the model-building jobs the train folder, the fits the test folder). With data.source =
# wildhoi the annotations are converted from the release instead, one job per category, with the contract's
# detections (the release pipeline's estimates) and truth (its test annotations).

if IMPORTED_ANNOTATIONS:

    rule import_wildhoi:
        output:
            train=directory(R("annotations/{category}/train")),
            test=directory(R("annotations/{category}/test")),
            detections_train=R("wildhoi/{category}/train.detections.parquet"),
            detections_test=R("wildhoi/{category}/test.detections.parquet"),
            truth_test=R("wildhoi/{category}/test.truth.parquet"),
        log:
            R("logs/import_wildhoi/{category}.log"),
        conda:
            "../envs/hoi.yaml"
        params:
            root=config["data"]["wildhoi_root"],
            videos=lambda wc: videos(wc.category),
            splits=lambda wc: DATASET.splits(wc.category),
        script:
            "../scripts/import_wildhoi.py"

else:

    rule annotate:
        input:
            unpack(INPUTS.annotate),
        output:
            train=directory(R("annotations/{category}/train")),
            test=directory(R("annotations/{category}/test")),
            occlusion_train=directory(R("occlusion/{category}/train")),
            occlusion_test=directory(R("occlusion/{category}/test")),
            tracking=record("annotate", "{category}"),
        log:
            R("logs/annotate/{category}.log"),
        conda:
            "../envs/hoi.yaml"
        resources:
            mem_mb=4000,
            runtime=60,
        params:
            videos=lambda wc: videos(wc.category),
            splits=lambda wc: DATASET.splits(wc.category),
            settings=lambda wc: SETTINGS.stage("annotate", wc.category) | DATASET.cameras(wc.category),
            body=BODY,
        script:
            "../scripts/annotate.py"


rule annotations:
    input:
        all_annotations(),
