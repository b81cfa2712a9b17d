# KNN grouping of each category's train frames into other views of the same interaction (paper supplementary,
# Algorithm 1), with a gallery PNG; on the synthetic world also purity against the true archetypes.


rule knn:
    input:
        unpack(knn_inputs),
    output:
        table=R("knn/{category}.parquet"),
        gallery=R("knn/{category}.gallery.png"),
    params:
        settings=lambda wc: stage_settings("knn", wc.category),
        seed=config["seed"],
        frames_dir=lambda wc: R(f"frames/{wc.category}"),
        tracking=TRACKING,
    log:
        R("logs/knn/{category}.log"),
    threads: 2
    conda:
        "../envs/hoi.yaml"
    script:
        "../scripts/knn.py"


rule knns:
    input:
        [R(f"knn/{c}.parquet") for c in CATEGORIES],
