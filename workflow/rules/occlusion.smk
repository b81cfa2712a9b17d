# Occlusion maps per video (fitted body and object against the masks; computed by the annotate job, or here for
# imported WildHOI annotations) and the mean maps of each category (train videos only).


if IMPORTED_ANNOTATIONS:

    rule occlusion:
        input:
            unpack(body_inputs),
            annotations=R("annotations/{category}/{video}.parquet"),
        output:
            R("occlusion/{category}/{video}.parquet"),
        log:
            R("logs/occlusion/{category}/{video}.log"),
        conda:
            "../envs/hoi.yaml"
        params:
            body=BODY,
        script:
            "../scripts/occlusion.py"


rule mean_occlusion:
    input:
        unpack(body_inputs),
        occlusion=lambda wc: [R(f"occlusion/{wc.category}/{v}.parquet") for v in train_videos(wc.category, wc.subset)],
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
        body=BODY,
    script:
        "../scripts/mean_occlusion.py"


rule occlusions:
    input:
        [R(f"occlusion/{c}.mean.npz") for c in CATEGORIES],
