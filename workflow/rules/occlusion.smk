# Occlusion maps per video (fitted body and object against the masks; computed by the annotate job, or here for
# imported WildHOI annotations; occlusion/{category}/{split}/{video}.parquet) and the mean maps of each category
# (train videos only).


if IMPORTED_ANNOTATIONS:

    rule occlusion:
        input:
            unpack(body_inputs),
            train=R("annotations/{category}/train"),
            test=R("annotations/{category}/test"),
        output:
            train=directory(R("occlusion/{category}/train")),
            test=directory(R("occlusion/{category}/test")),
        log:
            R("logs/occlusion/{category}.log"),
        conda:
            "../envs/hoi.yaml"
        params:
            videos=lambda wc: videos(wc.category),
            splits=lambda wc: DATASET.splits(wc.category),
            body=BODY,
        script:
            "../scripts/occlusion.py"


rule mean_occlusion:
    input:
        unpack(body_inputs),
        occlusion=R("occlusion/{category}/train"),
    output:
        npz=R("{subset}occlusion/{category}.mean.npz"),
        png=report(
            R("{subset}occlusion/{category}.mean.png"),
            caption="../report/occlusion.rst",
            category="Mean occlusion",
            labels={"category": "{category}", "train videos": "{subset}"},
        ),
        tracking=record("mean_occlusion", "{subset}{category}"),
    log:
        R("logs/{subset}mean_occlusion/{category}.log"),
    conda:
        "../envs/hoi.yaml"
    resources:
        mem_mb=3000,
        runtime=20,
    params:
        videos=lambda wc: train_videos(wc.category, wc.subset),
        body=BODY,
    script:
        "../scripts/mean_occlusion.py"


rule occlusions:
    input:
        [R(f"occlusion/{c}.mean.npz") for c in CATEGORIES],
