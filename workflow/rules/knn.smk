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


def knn_gt_settings(category):
    """The knn settings of the ground-truth grouping (the 2d-gt flow supervision): mode gt, same k."""
    return {**stage_settings("knn", category), "mode": "gt"}


def _knn_gt_inputs(wc):
    if SOURCE != "synthetic":
        raise ValueError(f"knn/gt/{wc.category}.parquet needs the synthetic world's ground truth "
                         f"(data.source is {SOURCE!r})")
    return knn_inputs(wc)


# The ground-truth grouping (synthetic world only): same archetype, other videos, nearest true 3D layout.
rule knn_gt:
    input:
        unpack(_knn_gt_inputs),
    output:
        table=R("knn/gt/{category}.parquet"),
        gallery=R("knn/gt/{category}.gallery.png"),
    params:
        settings=lambda wc: knn_gt_settings(wc.category),
        method="gt",
        seed=config["seed"],
        frames_dir=lambda wc: R(f"frames/{wc.category}"),
        tracking=TRACKING,
    log:
        R("logs/knn/gt/{category}.log"),
    threads: 1
    conda:
        "../envs/hoi.yaml"
    script:
        "../scripts/knn.py"
