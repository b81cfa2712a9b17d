# The BEHAVE producer (data.source: behave): one job per object converts its sequences into the input contract.
# Its outputs are what common.smk's dataset points at: each Kinect view's frame list, the detections and truth
# tables per split, and the object's template file from the dataset's mesh (found by every job through
# $HOI_OBJECT_TEMPLATES). The BEHAVE root is read from the config (a place, not a param); the job reruns when
# the split file or the videos change.
if SOURCE == "behave":

    rule import_behave:
        input:
            unpack(body_inputs),
            split=str(Path(config["data"]["behave_root"]) / "split.json"),
        output:
            frame_lists=directory(R("behave/{category}/frames")),  # {video}.frames.csv per Kinect view
            detections_train=R("behave/{category}/train.detections.parquet"),
            detections_test=R("behave/{category}/test.detections.parquet"),
            truth_train=R("behave/{category}/train.truth.parquet"),
            truth_test=R("behave/{category}/test.truth.parquet"),
            template=R("behave/objects/{category}.npz"),
        log:
            R("logs/import_behave/{category}.log"),
        conda:
            "../envs/hoi.yaml"
        resources:
            mem_mb=4000,
            runtime=60,
        params:
            videos=lambda wc: videos(wc.category),
            splits=lambda wc: DATASET.splits(wc.category),
            body=BODY,
        script:
            "../scripts/import_behave.py"
