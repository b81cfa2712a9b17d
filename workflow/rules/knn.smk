# KNN grouping of each category's train frames into other views of the same interaction (paper supplementary,
# Algorithm 1), with a gallery PNG; on the synthetic world also purity against the true archetypes.


rule knn:
    input:
        unpack(knn_inputs),
    output:
        table=R("{subset}knn/{category}.parquet"),
        gallery=R("{subset}knn/{category}.gallery.png"),
    params:
        settings=lambda wc: stage_settings("knn", wc.category),
        seed=config["seed"],
        frames_dir=lambda wc: R(f"frames/{wc.category}"),
        tracking=job_tracking("knn"),
    log:
        R("logs/{subset}knn/{category}.log"),
    threads: 1  # a few seconds; more threads (snakemake --set-threads knn=N) would hold back the other jobs
    priority: 10  # on the path to the flow and the fits: start it as soon as a category's annotations are done
    conda:
        "../envs/hoi.yaml"
    script:
        "../scripts/knn.py"


rule knns:
    input:
        [R(f"knn/{c}.parquet") for c in CATEGORIES],



# The ground-truth grouping (synthetic world only; the 2d-gt flow supervision): the knn settings in mode gt, i.e.
# each frame's neighbours are the frames of the same archetype in other videos, nearest by true 3D layout.
if SOURCE == "synthetic":

    rule knn_gt:
        input:
            unpack(knn_inputs),
        output:
            table=R("knn/gt/{category}.parquet"),
            gallery=R("knn/gt/{category}.gallery.png"),
        params:
            settings=lambda wc: {**stage_settings("knn", wc.category), "mode": "gt"},
            method="gt",
            seed=config["seed"],
            frames_dir=lambda wc: R(f"frames/{wc.category}"),
            tracking=job_tracking("knn_gt"),
        log:
            R("logs/knn/gt/{category}.log"),
        threads: 1
        conda:
            "../envs/hoi.yaml"
        script:
            "../scripts/knn.py"
