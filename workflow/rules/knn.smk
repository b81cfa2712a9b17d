# KNN grouping of each category's train frames into other views of the same interaction (paper supplementary,
# Algorithm 1), with a gallery PNG; on the synthetic world also purity against the true archetypes.


rule knn:
    input:
        unpack(INPUTS.knn),
    output:
        table=R("{subset}knn/{category}.parquet"),
        gallery=report(
            R("{subset}knn/{category}.gallery.png"),
            caption="../report/knn.rst",
            category="KNN",
            labels={"category": "{category}", "train videos": "{subset}"},
        ),
        tracking=record("knn", "{subset}{category}"),
    log:
        R("logs/{subset}knn/{category}.log"),
    priority: 10  # on the path to the flow and the fits: start it as soon as a category's annotations are done
    conda:
        "../envs/hoi.yaml"
    threads: 1  # a few seconds; more threads (snakemake --set-threads knn=N) would hold back the other jobs
    resources:
        mem_mb=2000,
        runtime=15,
    params:
        settings=lambda wc: SETTINGS.knn(wc.category).settings,
        seed=config["seed"],
        videos=lambda wc: train_videos(wc.category, wc.subset),
    script:
        "../scripts/knn.py"


rule knns:
    input:
        [R(f"knn/{c}.parquet") for c in CATEGORIES],


# Groupings of the oracles (where the dataset has the train videos' truth: the synthetic world),
# knn/{knn_variant}/{category}.parquet: the knn settings with a variant's overrides (hoi.settings.knn.VARIANTS:
# gt for the 2d-gt flow supervision, oracle for the prior diagnosis).


rule knn_variant:
    input:
        unpack(INPUTS.knn),
    output:
        table=R("knn/{knn_variant}/{category}.parquet"),
        gallery=R("knn/{knn_variant}/{category}.gallery.png"),
        tracking=record("knn_variant", "{knn_variant}/{category}"),
    log:
        R("logs/knn/{knn_variant}/{category}.log"),
    wildcard_constraints:
        knn_variant="|".join(hoi.settings.knn.VARIANTS),
    conda:
        "../envs/hoi.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=15,
    params:
        settings=lambda wc: SETTINGS.knn(wc.category, wc.knn_variant).settings,
        method=lambda wc: wc.knn_variant,
        seed=config["seed"],
        videos=lambda wc: train_videos(wc.category),
    script:
        "../scripts/knn.py"
